"""Lazy public names of a package: resolved on first use, so that importing the package loads
neither NumPy, Numba, h5py, matplotlib nor Dask."""

from __future__ import annotations

import importlib
from typing import Any, Callable, Mapping


def lazy_names(package: str, names: Mapping[str, str],
               namespace: dict[str, Any]) -> tuple[Callable[[str], Any], Callable[[], list]]:
    """The module ``__getattr__`` and ``__dir__`` of a package whose public names are lazy.

    Parameters
    ----------
    package : str
        The package's ``__name__`` (named in the AttributeError of an unknown name).
    names : mapping of str to str
        Public name -> the module defining it.
    namespace : dict
        The package's ``globals()``: a resolved name is stored there, so it is looked up once.

    Examples
    --------
    In a package's ``__init__.py``::

        _LAZY = {"betti_curve": "forcetopo.homology.curves"}
        __getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
    """
    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__
