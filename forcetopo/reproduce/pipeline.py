"""The whole reproduction in one call: ensembles → ρ_c uncertainties → export → figures → claims.

:func:`reproduce` is what ``forcetopo reproduce`` runs; :func:`redraw` is
``forcetopo reproduce --from-data``: figures and claims from an exported data directory,
without running anything. Both report through a ``say`` callback (one line per step) and
return a :class:`ReproduceOutcome`. Figures are always drawn from the *exported* data, so
the committed ``data/reproduction/<budget>/`` provably redraws them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..errors import InputError
from .plan import Budget

__all__ = ["ReproduceOutcome", "reproduce", "redraw", "draw_from_data", "check_paths",
           "default_data_dir"]


@dataclass
class ReproduceOutcome:
    """What :func:`reproduce` or :func:`redraw` did.

    Attributes
    ----------
    budget : Budget or None
    out : Path or None
        The reproduction (run) directory; None for :func:`redraw`.
    data_dir : Path or None
        The exported data directory.
    figures_dir : Path or None
    run : ReproductionRun or None
        The ensembles' results (None for :func:`redraw`).
    interrupted : str
        Signal name if the ensembles were interrupted (nothing after them was done).
    failed : int
        Realizations that failed for good (the summaries use the others).
    rho_c_csv : Path or None
    exported : list of Path
        Files of the export.
    export_bytes : int
    figures : list of Path
        Figure files written.
    figures_skipped : dict of str to str
        Figure name (or ``"all"``) -> why it was not drawn.
    claims : list of Claim
    wall_seconds : float
    """

    budget: Budget | None = None
    out: Path | None = None
    data_dir: Path | None = None
    figures_dir: Path | None = None
    run: Any = None
    interrupted: str = ""
    failed: int = 0
    rho_c_csv: Path | None = None
    exported: list[Path] = field(default_factory=list)
    export_bytes: int = 0
    figures: list[Path] = field(default_factory=list)
    figures_skipped: dict[str, str] = field(default_factory=dict)
    claims: list[Any] = field(default_factory=list)
    wall_seconds: float = 0.0


def _quiet(message: str) -> None:
    pass


def draw_from_data(data_dir: str | Path, figures_dir: str | Path, outcome: ReproduceOutcome,
                   *, say: Callable[[str], None] = _quiet) -> None:
    """Draw every figure from ``data_dir`` into ``figures_dir``, recording the files and skips
    in ``outcome``; a figures package that is not importable is one skip (``"all"``)."""
    try:
        from ..figures.draw import draw_figures
    except ImportError as exc:
        outcome.figures_skipped["all"] = f"forcetopo.figures.draw is not importable ({exc})"
        say(f"figures skipped: {outcome.figures_skipped['all']}")
        return
    result = draw_figures([Path(data_dir)], Path(figures_dir))
    outcome.figures = list(result.files)
    outcome.figures_skipped.update(result.skipped)
    outcome.figures_skipped.update(getattr(result, "failed", {}) or {})
    for name, reason in outcome.figures_skipped.items():
        say(f"figure {name} skipped: {reason}")


def default_data_dir(budget: Budget) -> Path:
    """``data/reproduction/<budget name>`` (relative to the current directory)."""
    return Path("data/reproduction") / budget.name


def check_paths(out: str | Path, data_dir: str | Path) -> None:
    """InputError if the export directory lies inside the reproduction directory (the
    figures and claims read every ``summary.h5`` under a directory: they would see both)."""
    out, data_dir = Path(out).resolve(), Path(data_dir).resolve()
    if data_dir == out or out in data_dir.parents:
        raise InputError(f"--data-out {str(data_dir)!r} lies inside --out {str(out)!r}; "
                         "choose a directory outside it (the figures read every summary.h5 "
                         "under it)")


def reproduce(budget: Budget, out: str | Path, *, data_out: str | Path | None = None,
              figures_out: str | Path | None = None, workers: int | None = None,
              client: Any = None, seed: int = 0, figures: bool = True,
              resamples: int | None = None, progress: bool | None = True,
              command: str | None = None,
              say: Callable[[str], None] = _quiet) -> ReproduceOutcome:
    """Run (or continue) a reproduction at ``budget`` and produce its data, figures and claims.

    Parameters
    ----------
    budget : Budget
    out : str or Path
        Reproduction directory (ensembles; resumable: a rerun continues).
    data_out : str or Path, optional
        Export directory; default ``data/reproduction/<budget>`` (relative to the current
        directory).
    figures_out : str or Path, optional
        Figures directory; default ``<out>/figures``.
    workers, client, seed, progress
        As for :func:`forcetopo.reproduce.run_reproduction_ensembles`.
    figures : bool
        Draw the figures (default True).
    resamples : int, optional
        Bootstrap resamples of ρ_c (default 400).
    command : str, optional
        The command line, recorded in ``reproduction.json``.
    say : callable
        Receives one line per step.

    Returns
    -------
    ReproduceOutcome
        ``interrupted`` set (and nothing after the ensembles done) if a signal stopped them.
    """
    from .export import export_reproduction
    from .run import run_reproduction_ensembles
    from .uncertainty import DEFAULT_RESAMPLES, reproduction_rho_c, write_rho_c_csv

    t0 = time.perf_counter()
    out = Path(out)
    data_dir = Path(data_out) if data_out is not None else default_data_dir(budget)
    figures_dir = Path(figures_out) if figures_out is not None else out / "figures"
    check_paths(out, data_dir)
    outcome = ReproduceOutcome(budget=budget, out=out, data_dir=data_dir,
                               figures_dir=figures_dir if figures else None)
    say(f"ensembles -> {out}")
    run = run_reproduction_ensembles(budget, out, seed=seed, workers=workers, client=client,
                                     progress=progress)
    outcome.run = run
    outcome.interrupted = run.interrupted
    outcome.failed = sum(_failures(r) for r in run.results)
    if run.interrupted:
        outcome.wall_seconds = time.perf_counter() - t0
        return outcome
    if outcome.failed:
        say(f"{outcome.failed} realization(s) failed for good; the summaries use the others")
    n = DEFAULT_RESAMPLES if resamples is None else resamples
    say(f"rho_c bootstrap ({n} resamples per ensemble) -> {out / 'rho_c.csv'}")
    rows = reproduction_rho_c(out, resamples=n, seed=seed)
    outcome.rho_c_csv = write_rho_c_csv(rows, out / "rho_c.csv")
    say(f"export -> {data_dir}")
    exported = export_reproduction(out, data_dir, budget=budget, command=command,
                                   wall_seconds=run.wall_seconds, seed=seed)
    outcome.exported = exported.files
    outcome.export_bytes = exported.total_bytes
    outcome.claims = exported.claims
    if figures:
        say(f"figures (from {data_dir}) -> {figures_dir}")
        draw_from_data(data_dir, figures_dir, outcome, say=say)
    outcome.wall_seconds = time.perf_counter() - t0
    return outcome


def _failures(result: Any) -> int:
    failed = getattr(result, "failed", {}) or {}
    members = getattr(result, "members", None)
    if members is not None:
        return sum(len(m.failed) for m in members)
    return len(failed)


def redraw(data_dir: str | Path, *, figures_out: str | Path | None = None,
           figures: bool = True, say: Callable[[str], None] = _quiet) -> ReproduceOutcome:
    """Figures and claims from an exported data directory (nothing is run).

    Parameters
    ----------
    data_dir : str or Path
        E.g. ``data/reproduction/machine`` (or any reproduction directory).
    figures_out : str or Path, optional
        Figures directory; required when ``figures`` is True.
    figures : bool

    Raises
    ------
    InputError
        ``data_dir`` missing or without summaries; no ``figures_out`` while drawing.
    """
    from .claims import evaluate_claims

    t0 = time.perf_counter()
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise InputError(f"{str(data_dir)!r} is not a directory; give an exported data "
                         "directory such as data/reproduction/machine")
    if figures and figures_out is None:
        raise InputError("--from-data needs --figures-out DIR (or --no-figures for the claims "
                         "only)")
    outcome = ReproduceOutcome(data_dir=data_dir,
                               figures_dir=Path(figures_out) if figures else None)
    say(f"claims from {data_dir}")
    outcome.claims = evaluate_claims([data_dir])
    if figures:
        say(f"figures (from {data_dir}) -> {figures_out}")
        draw_from_data(data_dir, Path(figures_out), outcome, say=say)
    outcome.wall_seconds = time.perf_counter() - t0
    return outcome
