"""Reproduce the paper: the ensembles of a budget, the reduced data, the figures, the claims.

See ``docs/reproduction.md``.
"""

from __future__ import annotations

import importlib

#: Public name -> defining module.
_LAZY = {
    "Budget": "forcetopo.reproduce.plan",
    "BUDGETS": "forcetopo.reproduce.plan",
    "budget_by_name": "forcetopo.reproduce.plan",
    "plan_ensembles": "forcetopo.reproduce.plan",
    "PlannedEnsemble": "forcetopo.reproduce.plan",
    "ReproductionRun": "forcetopo.reproduce.run",
    "run_reproduction_ensembles": "forcetopo.reproduce.run",
}

__all__ = list(_LAZY)


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'forcetopo.reproduce' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
