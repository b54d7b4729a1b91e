"""The whole reproduction in one call: ensembles → ρ_c uncertainties → export → figures → claims.

:func:`reproduce` is what ``forcetopo reproduce`` runs; :func:`redraw` is
``forcetopo reproduce --from-data``: figures and claims from an exported data directory,
without running anything. Both report through a ``say`` callback (one line per step) and
return a :class:`ReproduceOutcome`. Figures are always drawn from the *exported* data, so
the committed ``data/reproduction/<budget>/`` provably redraws them.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..ensemble.lock import holding_lock
from ..ensemble.layout import CONVERGENCE_JSON, MANIFEST_NAME, RHO_C_CSV
from ..errors import InputError
from .plan import Budget

__all__ = ["ReproduceOutcome", "reproduce", "redraw", "draw_from_data", "check_paths",
           "check_writable", "check_budget", "check_inputs", "default_data_dir"]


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
    convergence : list of str
        The extrapolation table of a convergence study (``--budget convergence``), by line.
    additivity : list of str
        The additivity test (:mod:`forcetopo.reproduce.additivity`) by line, when
        ``--from-data`` reads a convergence or paper-point export with the other next to it.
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
    convergence: list[str] = field(default_factory=list)
    additivity: list[str] = field(default_factory=list)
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


def check_writable(path: str | Path, option: str) -> None:
    """InputError unless ``path`` is, or can be created as, a writable directory.

    Checked before anything runs, so that an export or figures directory that cannot be
    written is not found out only after the ensembles (up to hours) and the bootstrap.
    """
    path = Path(path)
    probe = path.absolute()
    while not probe.exists() and probe.parent != probe:
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"{option} {str(path)!r} cannot be created: {str(probe)!r} is not a "
                         "directory; choose another " + option)
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{option} {str(path)!r} is not writable ({str(probe)!r} refuses "
                         "writes); choose a writable " + option)


def _stored_sizes(manifest: Path) -> tuple[object, object] | None:
    """``(n, vc)`` of the ensemble whose manifest is ``manifest`` (None if unreadable)."""
    try:
        config = json.loads(manifest.read_text())["parameters"]["config"]
        return config.get("n"), config.get("vc")
    except (OSError, ValueError, KeyError, TypeError):
        return None  # the ensemble layer reports a damaged manifest in its own words


def check_budget(budget: Budget, out: str | Path) -> None:
    """InputError if ``out`` holds ensembles of another size than ``budget`` plans.

    The ensemble layer would refuse them too, but only ensemble by ensemble and with a fix
    (``--n ...``) that ``forcetopo reproduce`` does not have; this names the budget the
    directory was made with (when one matches) before anything runs.
    """
    from .plan import BUDGETS, plan_ensembles

    for planned in plan_ensembles(budget, out):
        if planned.sweep_key is None:
            manifests = [planned.out / MANIFEST_NAME]
        else:
            manifests = sorted(planned.out.glob(f"*/{MANIFEST_NAME}"))
        want = (planned.overrides.get("n"), planned.overrides.get("vc"))
        for manifest in manifests:
            stored = _stored_sizes(manifest) if manifest.exists() else None
            if stored is None or (stored[0] == want[0] and _same(stored[1], want[1])):
                continue
            n, vc = stored
            key = "size_n" if planned.role == "size" else "n"
            match = [b.name for b in BUDGETS.values()
                     if getattr(b, key) == n and _same(b.vc, vc)]
            made = f"budget {match[0]}" if match else "no budget's sizes"
            fix = (f"rerun with --budget {match[0]}" if match else
                   "rerun with the budget it was made with")
            raise InputError(
                f"--out {str(Path(out))!r} holds a reproduction made with n={n}, vc={vc:g} "
                f"({made}; {manifest.parent.relative_to(Path(out)).as_posix()}), not budget "
                f"{budget.name}'s n={want[0]}, vc={want[1]:g}; {fix} to continue it, or "
                "choose another --out")


def check_inputs(budget: Budget, out: str | Path, data_dir: str | Path,
                 figures_dir: str | Path | None) -> None:
    """Every check :func:`reproduce` makes before it runs anything: :func:`check_paths`,
    :func:`forcetopo.reproduce.export.check_not_a_run_directory` of ``data_dir``,
    :func:`check_writable` of ``out``, ``data_dir`` and ``figures_dir`` (None: no figures)
    and :func:`check_budget`; the first problem is an InputError."""
    from .export import check_not_a_run_directory

    check_paths(out, data_dir)
    check_not_a_run_directory(data_dir)
    check_writable(out, "--out")
    check_writable(data_dir, "--data-out")
    if figures_dir is not None:
        check_writable(figures_dir, "--figures-out")
    check_budget(budget, out)


def _same(a: object, b: object) -> bool:
    try:
        return abs(float(a) - float(b)) <= 1e-12 * max(abs(float(a)), abs(float(b)), 1.0)
    except (TypeError, ValueError):
        return a == b


@holding_lock("out", what="reproduction directory")  # one coordinator per directory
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

    Raises
    ------
    InputError
        Before anything runs: ``data_out`` inside ``out`` or holding ensembles of a run;
        ``out``, ``data_out`` or ``figures_out`` not creatable or not writable; ``out``
        holding ensembles of another budget's sizes.
    """
    from .export import export_reproduction
    from .run import run_reproduction_ensembles
    from .uncertainty import DEFAULT_RESAMPLES, reproduction_rho_c, write_rho_c_csv

    t0 = time.perf_counter()
    out = Path(out)
    data_dir = Path(data_out) if data_out is not None else default_data_dir(budget)
    figures_dir = Path(figures_out) if figures_out is not None else out / "figures"
    check_inputs(budget, out, data_dir, figures_dir if figures else None)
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
    outcome.rho_c_csv = write_rho_c_csv(rows, out / RHO_C_CSV)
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


def _additivity(data_dir: Path, outcome: ReproduceOutcome, say: Callable[[str], None]) -> None:
    """The additivity test when ``data_dir`` is a convergence or paper-point export with the
    other next to it: its table into ``outcome.additivity``, its files into the paper-point
    export."""
    from .additivity import additivity_pair, additivity_table, additivity_test, write_additivity

    pair = additivity_pair(data_dir)
    if pair is None:
        return
    say(f"additivity test ({pair[0]} against {pair[1]})")
    result = additivity_test(*pair)
    write_additivity(result, pair[1])
    outcome.additivity = additivity_table(result).splitlines()


def redraw(data_dir: str | Path, *, figures_out: str | Path | None = None,
           figures: bool = True, say: Callable[[str], None] = _quiet) -> ReproduceOutcome:
    """Figures and claims from an exported data directory (nothing is run); for a
    convergence or paper-point export with the other next to it, also the additivity test
    (``outcome.additivity``; ``additivity.csv`` and ``additivity.json`` written into the
    paper-point export).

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
    _additivity(data_dir, outcome, say)
    if (data_dir / CONVERGENCE_JSON).exists():  # a convergence study's export
        from .convergence_file import convergence_table, read_convergence

        doc = read_convergence(data_dir)
        outcome.convergence = convergence_table(doc).splitlines()
        if figures:
            from ..figures.convergence import draw_convergence

            say(f"convergence figures (from {data_dir}) -> {figures_out}")
            outcome.figures = draw_convergence(doc, Path(figures_out))
        outcome.wall_seconds = time.perf_counter() - t0
        return outcome
    say(f"claims from {data_dir}")
    outcome.claims = evaluate_claims([data_dir])
    if figures:
        say(f"figures (from {data_dir}) -> {figures_out}")
        draw_from_data(data_dir, Path(figures_out), outcome, say=say)
    outcome.wall_seconds = time.perf_counter() - t0
    return outcome
