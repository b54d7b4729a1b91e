"""Every ``>>>`` example in the package runs as written (numpydoc ``Examples`` sections).

The modules are found by reading the sources, so a new example is run without being listed
here. The examples run from the repository's root, as README's commands do, so that they can
read the committed reproduction (``data/reproduction``) and the sample photo; an example that
writes files writes them into a temporary directory. One that needs a run of minutes or files
that are not in the repository says ``# doctest: +SKIP``.
"""

import doctest
import importlib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "forcetopo"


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
def test_examples_run_as_written(name, monkeypatch):
    monkeypatch.chdir(ROOT)
    module = importlib.import_module(name)
    result = doctest.testmod(module, extraglobs={"np": np}, report=False,
                             optionflags=doctest.ELLIPSIS)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} fail"
