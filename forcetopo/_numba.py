"""The one place that sets Numba's JIT options for forcetopo.

Every kernel is compiled with ``cache=True`` (compiled code is stored next to the source in
``__pycache__``; set ``NUMBA_CACHE_DIR`` to move it) and without ``fastmath``: DEM runs must be
bit-reproducible so that a resumed run equals an uninterrupted one.

Numba's cache checks only the source of the file that defines a kernel: a kernel compiled
before an edit of a function it calls from another file (inlined or not) is loaded again
with the old callee compiled into it, so the same checkout gives different bits depending on
when each cache was written. The kernels decorated here are stamped with the sources of that
file *and* of every module of the same package it imports at module level, transitively
(:func:`kernel_sources`), so such an edit recompiles them.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import re
import sys
from pathlib import Path

import numba
from numba.core import caching

__all__ = ["jit", "jit_inline", "jit_parallel", "kernel_sources"]

#: Attribute set on the Python functions compiled by the decorators of this module.
_MARK = "_forcetopo_kernel"


def _module_file(name: str) -> Path | None:
    """The source file of the module ``name`` of a package being imported, found from the
    package's directory without importing anything (None: no such Python source file)."""
    top, _, rest = name.partition(".")
    package = getattr(sys.modules.get(top), "__file__", None)
    if package is None or Path(package).name != "__init__.py":
        return None
    base = Path(package).resolve().parent.joinpath(*rest.split(".")) if rest else \
        Path(package).resolve().parent
    for path in (base.with_suffix(".py") if rest else None, base / "__init__.py"):
        if path is not None and path.is_file():
            return path
    return None


def _module_imports(path: Path, module: str) -> frozenset[str]:
    """:func:`_parsed_imports` of the file as it is now."""
    st = path.stat()
    return _parsed_imports(path, module, st.st_mtime_ns, st.st_size)


#: Unindented import statements (those of the module's own scope; a compiled function reads
#: its module's globals, which imports inside functions do not bind).
_FROM_IMPORT = re.compile(r"^from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)",
                          re.MULTILINE)
_IMPORT = re.compile(r"^import[ \t]+([^\n]*)", re.MULTILINE)


@functools.lru_cache(maxsize=None)
def _parsed_imports(path: Path, module: str, mtime_ns: int, size: int) -> frozenset[str]:
    """Names of the modules (and of the submodules named in ``from M import x``) imported
    by the unindented import statements of the source ``path`` of module ``module``."""
    text = path.read_text(encoding="utf-8", errors="replace")
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names: set[str] = set()
    for match in _IMPORT.finditer(text):
        for part in match.group(1).split("#", 1)[0].split(","):
            name = part.split(" as ")[0].strip()
            if name:
                names.add(name)
    for match in _FROM_IMPORT.finditer(text):
        base, listed = match.group(1), match.group(2)
        level = len(base) - len(base.lstrip("."))
        try:
            target = importlib.util.resolve_name(base, package) if level else base
        except (ImportError, ValueError):
            continue
        listed = "\n".join(line.split("#", 1)[0] for line in listed.strip("()").splitlines())
        subs = {f"{target}.{part.split(' as ')[0].strip()}" for part in listed.split(",")
                if part.strip() and part.strip() != "*"}
        modules = {n for n in subs if _module_file(n) is not None}
        names.update(modules)
        if modules != subs or not subs:  # names bound by the module itself
            names.add(target)
    return frozenset(names)


def kernel_sources(path: str | Path, module: str) -> list[Path]:
    """Source files a kernel of ``module`` (defined in ``path``) may compile in: ``path``
    and the modules of the same top-level package that its unindented import statements
    name, transitively, sorted.

    Parameters
    ----------
    path : str or Path
        The source file of the module.
    module : str
        Its dotted name (``func.__module__``).

    Returns
    -------
    list of Path
    """
    return list(_kernel_sources(Path(path).resolve(), module))


@functools.lru_cache(maxsize=None)
def _kernel_sources(path: Path, module: str) -> tuple[Path, ...]:
    top = module.partition(".")[0]
    seen = {path: module}
    todo = [(path, module)]
    while todo:
        file, name = todo.pop()
        for imported in _module_imports(file, name):
            if imported.partition(".")[0] != top:
                continue
            dep = _module_file(imported)
            if dep is not None and dep not in seen:
                seen[dep] = imported
                todo.append((dep, imported))
    return tuple(sorted(seen))


@functools.lru_cache(maxsize=None)
def _file_hash(path: Path, mtime_ns: int, size: int) -> bytes:
    """SHA-256 of a file's bytes (memoized on its modification time and size)."""
    return hashlib.sha256(path.read_bytes()).digest()


#: Numba's locator base and list (private names, present since long before the supported
#: 0.59): without them the kernels keep Numba's own stamp (their file alone).
_LOCATOR_BASE = getattr(caching, "_CacheLocator", object)
_LOCATOR_CLASSES = getattr(getattr(caching, "CacheImpl", None), "_locator_classes", None)


class _KernelCacheLocator(_LOCATOR_BASE):
    """The locator Numba would use for a kernel of this package (in-tree ``__pycache__``,
    ``NUMBA_CACHE_DIR``, ...), with the source stamp of :func:`kernel_sources`."""

    def __init__(self, inner, py_func, py_file):
        self._inner = inner
        self._py_func = py_func
        self._py_file = py_file

    def ensure_cache_path(self):
        self._inner.ensure_cache_path()

    def get_cache_path(self):
        return self._inner.get_cache_path()

    def get_disambiguator(self):
        return self._inner.get_disambiguator()

    def get_source_stamp(self):
        digest = hashlib.sha256()
        for file in kernel_sources(self._py_file, self._py_func.__module__):
            st = file.stat()
            digest.update(file.name.encode())
            digest.update(_file_hash(file, st.st_mtime_ns, st.st_size))
        return ("forcetopo-kernel-sources", self._inner.get_source_stamp(), digest.digest())

    @classmethod
    def from_function(cls, py_func, py_file):
        if not getattr(py_func, _MARK, False):
            return None
        for other in _NUMBA_LOCATORS:
            inner = other.from_function(py_func, py_file)
            if inner is not None:
                return cls(inner, py_func, py_file)
        return None


_NUMBA_LOCATORS = [c for c in (_LOCATOR_CLASSES or ()) if c is not _KernelCacheLocator]
if (_LOCATOR_BASE is not object and _LOCATOR_CLASSES is not None
        and _KernelCacheLocator not in _LOCATOR_CLASSES):
    _LOCATOR_CLASSES.insert(0, _KernelCacheLocator)


def _decorator(**options):
    """A decorator compiling with ``cache=True``, no fastmath, ``nogil`` and ``options``,
    the function marked for :class:`_KernelCacheLocator`."""
    compile_ = numba.njit(cache=True, fastmath=False, nogil=True, **options)

    def decorate(func):
        setattr(func, _MARK, True)
        return compile_(func)

    return decorate


#: Serial kernel decorator (no fastmath, cached).
jit = _decorator()

#: A small kernel that Numba inlines into its callers' code (``inline="always"``) before
#: they are typed and optimized, so that flags passed as constants prune its branches and
#: the loops that call it stay vector loops. Inlining changes no result: without fastmath
#: no operation is reordered or fused, inlined or not. Give such functions numbers, not
#: arrays: a call that passes arrays counts their references (atomic operations) even when
#: inlined, which in a per-value function costs more than its work. An edit of an inlined
#: function recompiles the kernels of the files that import its module (module docstring).
jit_inline = _decorator(inline="always")


def jit_parallel(func):
    """Decorate a kernel that may use ``numba.prange`` (only where results do not depend on
    the thread count)."""
    return _decorator(parallel=True)(func)
