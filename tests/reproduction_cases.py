"""A tiny reproduction shared by the figures, reproduce and compare tests.

``TINY_BUDGET`` runs every ensemble of the plan (4 systems, the mu and rp sweeps, the size
check) at a few dozen disks, so every figure has its data in seconds. Use the session fixture
``tiny_reproduction`` (from ``conftest.py``): it is built once per test session.
"""

from pathlib import Path

from forcetopo.reproduce.plan import Budget

TINY_BUDGET = Budget("tiny", n=60, vc=2e-3, realizations=2, sweep_realizations=2,
                     size_n=120, size_realizations=2,
                     description="test fixture: every ensemble of the plan at a few dozen disks")


def build_tiny_reproduction(out: Path) -> Path:
    """Run ``TINY_BUDGET`` into ``out`` and return it."""
    from forcetopo.reproduce.run import run_reproduction_ensembles

    run = run_reproduction_ensembles(TINY_BUDGET, out, progress=False)
    assert run.complete, [getattr(r, "failed", None) for r in run.results]
    return Path(out)
