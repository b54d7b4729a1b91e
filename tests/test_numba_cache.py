"""Numba's cache and the sources a kernel compiles in (forcetopo._numba): a kernel that calls
a kernel of another file of its package is compiled again when that file changes (Numba
alone checks only the caller's file, and would load the old callee's code)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from forcetopo._numba import kernel_sources

ROOT = Path(__file__).resolve().parents[1]

CALLER = """from forcetopo._numba import jit
from .callee import g


@jit
def f(x):
    return 2.0 * g(x)
"""

CALLEE = """from forcetopo._numba import jit


@jit
def g(x):
    return x + {add}
"""

RUN = """import sys
from kernpkg.caller import f
print(f(1.0), sum(f.stats.cache_hits.values()), sum(f.stats.cache_misses.values()))
"""


def _package(tmp_path, add):
    pkg = tmp_path / "kernpkg"
    pkg.mkdir(exist_ok=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "caller.py").write_text(CALLER)
    (pkg / "callee.py").write_text(CALLEE.format(add=add))
    return pkg


def _run(tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)]))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", RUN], env=env, capture_output=True,
                         text=True, check=True, cwd=tmp_path).stdout.split()
    return float(out[0]), int(out[1]), int(out[2])


def test_kernel_sources_follow_module_level_imports_in_the_package(tmp_path):
    pkg = _package(tmp_path, "1.0")
    sys.path.insert(0, str(tmp_path))
    try:
        import kernpkg  # noqa: F401  (the package must be importing for its files to resolve)
        files = kernel_sources(pkg / "caller.py", "kernpkg.caller")
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("kernpkg", None)
    assert files == sorted([(pkg / "caller.py").resolve(), (pkg / "callee.py").resolve()])


def test_edited_callee_in_another_file_recompiles_the_caller(tmp_path):
    _package(tmp_path, "1.0")
    assert _run(tmp_path) == (4.0, 0, 1)     # compiled, cached
    assert _run(tmp_path) == (4.0, 1, 0)     # loaded from the cache
    _package(tmp_path, "2.0")                # only the callee's file changes
    value, hits, misses = _run(tmp_path)
    assert value == 6.0 and misses == 1      # Numba's own stamp alone would give 4.0
