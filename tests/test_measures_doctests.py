"""The Examples sections of forcetopo.measures run as written."""

import doctest
import importlib

import pytest

MODULES = ["contacts", "forces", "network", "percolation", "rdf", "transitions"]


@pytest.mark.parametrize("name", MODULES)
def test_examples(name):
    module = importlib.import_module(f"forcetopo.measures.{name}")
    result = doctest.testmod(module, extraglobs={"np": importlib.import_module("numpy")})
    assert result.attempted > 0 and result.failed == 0


def test_import_is_light():
    """The contract: importing forcetopo.measures loads NumPy (and SciPy) only."""
    import subprocess
    import sys

    code = ("import sys, forcetopo.measures; "
            "print(sorted(m for m in ('numba', 'h5py', 'matplotlib', 'dask', 'cv2', 'skimage')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=str(__import__("pathlib").Path(__file__).parents[1]))
    assert out.stdout.strip() == "[]"
