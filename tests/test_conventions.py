"""Project-wide conventions that code review alone would miss."""

import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "forcetopo"


def _sources():
    return sorted(p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts)


def test_numba_flags_only_in_numba_module():
    """fastmath/parallel/cache are decided in forcetopo/_numba.py only (bit-exact resume)."""
    pattern = re.compile(r"\b(njit|numba\.jit|@jit)\s*\(|fastmath\s*=|parallel\s*=\s*True")
    offenders = []
    for path in _sources():
        if path.name == "_numba.py":
            continue
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            if pattern.search(line.split("#", 1)[0]):
                offenders.append(f"{path.relative_to(PACKAGE)}:{lineno}: {line.strip()}")
    assert offenders == []


def test_gpl_and_test_only_libraries_not_imported_by_package():
    """cripser is GPL (benchmarks only). Of GUDHI the package uses only hera (BSD), in
    homology/distances.py; gudhi.bottleneck (CGAL, GPL) and the rest (test references) never."""
    cripser = re.compile(r"^\s*(import|from)\s+cripser\b", re.MULTILINE)
    gudhi = re.compile(r"^\s*(import|from)\s+gudhi\b.*$", re.MULTILINE)
    offenders = [str(p.relative_to(PACKAGE)) for p in _sources() if cripser.search(p.read_text())]
    for path in _sources():
        for line in gudhi.finditer(path.read_text()):
            text = line.group(0).strip()
            if (path.relative_to(PACKAGE).as_posix() != "homology/distances.py"
                    or text != "from gudhi import hera"):
                offenders.append(f"{path.relative_to(PACKAGE)}: {text}")
    bottleneck = re.compile(r"gudhi\.bottleneck_distance\s*\(|^\s*from gudhi import .*bottleneck"
                            r"|^\s*import gudhi\.bottleneck", re.MULTILINE)
    offenders += [str(p.relative_to(PACKAGE)) for p in _sources()
                  if bottleneck.search(p.read_text())]
    assert offenders == []


def test_no_pickle_loading():
    pattern = re.compile(r"allow_pickle\s*=\s*True|pickle\.load|\bdill\b")
    offenders = [str(p.relative_to(PACKAGE)) for p in _sources() if pattern.search(p.read_text())]
    assert offenders == []
