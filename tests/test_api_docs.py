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
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(out / "doctrees"), str(ROOT / "docs" / "api"), str(out / "html")],
        capture_output=True, text=True, cwd=str(ROOT))
    return proc, out / "html"


def test_builds_without_warnings(built):
    proc, _ = built
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert proc.stderr.strip() == ""


def test_documents_every_public_callable(built):
    from sphinx.util.inventory import InventoryFile

    import forcetopo

    proc, html = built
    assert proc.returncode == 0, proc.stderr[-4000:]
    with open(html / "objects.inv", "rb") as f:
        inventory = InventoryFile.load(f, "", lambda base, uri: uri)
    documented = {name.rsplit(".", 1)[-1] for entries in inventory.values() for name in entries}
    public = [name for name in forcetopo._LAZY
              if inspect.isclass(getattr(forcetopo, name))
              or inspect.isfunction(getattr(forcetopo, name))]
    assert len(public) > 100
    missing = sorted(set(public) - documented)
    assert not missing, f"not in docs/api: {missing}"
