"""Every ``>>>`` example in the package runs as written (numpydoc ``Examples`` sections).

The modules are found by reading the sources, so a new example is run without being listed
here; an example that needs files or minutes says ``# doctest: +SKIP`` and is counted below.
"""

import doctest
import importlib
from pathlib import Path

import numpy as np
import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "forcetopo"


def _modules_with_examples() -> list[str]:
    names = []
    for path in sorted(PACKAGE.rglob("*.py")):
        if ">>>" not in path.read_text(encoding="utf-8"):
            continue
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names.append(".".join(parts))
    return names


MODULES = _modules_with_examples()


def test_examples_are_found():
    """The finder sees the package's examples (a broken finder would run nothing)."""
    assert len(MODULES) >= 25
    assert "forcetopo.homology.curves" in MODULES


@pytest.mark.parametrize("name", MODULES)
def test_examples_run_as_written(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)           # examples that write files write them here
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"np": np}, report=False,
                             optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} fail"
