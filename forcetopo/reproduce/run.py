"""``reproduce``: run every ensemble of a budget on one pool, then reduce and draw.

Resumable: the ensembles are ordinary ensemble directories (:mod:`forcetopo.ensemble`), so a
second call skips finished realizations, resumes interrupted ones from their checkpoints and
refuses an output directory made with another budget's parameters.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .plan import Budget, PlannedEnsemble, plan_ensembles

__all__ = ["ReproductionRun", "run_reproduction_ensembles"]


@dataclass
class ReproductionRun:
    """What :func:`run_reproduction_ensembles` did.

    Attributes
    ----------
    budget : Budget
    out : Path
    plan : list of PlannedEnsemble
    results : list
        One EnsembleResult or SweepResult per planned entry.
    wall_seconds : float
        Wall time of this call [s].
    """

    budget: Budget
    out: Path
    plan: list[PlannedEnsemble]
    results: list[Any] = field(default_factory=list)
    wall_seconds: float = 0.0

    @property
    def complete(self) -> bool:
        return bool(self.results) and all(r.complete for r in self.results)

    @property
    def interrupted(self) -> str:
        return next((r.interrupted for r in self.results if r.interrupted), "")


def run_reproduction_ensembles(budget: Budget, out: str | Path, *, seed: int = 0,
                               workers: int | None = None, client: Any = None,
                               progress: bool | None = True) -> ReproductionRun:
    """Run (or continue) every ensemble of ``budget`` under ``out`` on one pool or cluster.

    Parameters
    ----------
    budget : Budget
    out : str or Path
        Reproduction directory (layout in :mod:`forcetopo.reproduce.plan`).
    seed : int
        Root seed of every ensemble (so the sweeps and their base system share seeds).
    workers, client, progress
        As for :func:`forcetopo.ensemble.run_ensemble`.
    """
    from ..ensemble.run import EnsembleRequest, run_ensembles

    out = Path(out)
    plan = plan_ensembles(budget, out)
    requests = [EnsembleRequest(p.out, p.configs(), p.realizations, sweep_key=p.sweep_key)
                for p in plan]
    t0 = time.perf_counter()
    results = run_ensembles(requests, seed=seed, workers=workers, client=client,
                            progress=progress)
    return ReproductionRun(budget, out, plan, results, time.perf_counter() - t0)
