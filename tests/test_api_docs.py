"""The API reference (docs/api, Sphinx + numpydoc) builds from the docstrings without a
warning, and documents every public class and function importable from ``forcetopo``."""

import inspect
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

pytest.importorskip("sphinx", reason="the API reference needs Sphinx (pip install -e '.[docs]')")
pytest.importorskip("numpydoc", reason="the API reference needs numpydoc (pip install -e '.[docs]')")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("api")
    # the dummy builder reads and resolves everything html would (every warning is raised
    # there) but writes no pages: a quarter less CPU
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "dummy",
         "-d", str(out / "doctrees"), str(ROOT / "docs" / "api"), str(out / "dummy")],
        capture_output=True, text=True, cwd=str(ROOT))
    return proc, out / "doctrees"


def test_builds_without_warnings(built):
    proc, _ = built
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert proc.stderr.strip() == ""


def test_documents_every_public_callable(built):
    import pickle

    import forcetopo

    proc, doctrees = built
    assert proc.returncode == 0, proc.stderr[-4000:]
    with open(doctrees / "environment.pickle", "rb") as f:
        objects = pickle.load(f).domaindata["py"]["objects"]   # full name -> entry
    documented = {name.rsplit(".", 1)[-1] for name in objects}
    public = [name for name in forcetopo._LAZY
              if inspect.isclass(getattr(forcetopo, name))
              or inspect.isfunction(getattr(forcetopo, name))]
    assert len(public) > 100
    missing = sorted(set(public) - documented)
    assert not missing, f"not in docs/api: {missing}"
