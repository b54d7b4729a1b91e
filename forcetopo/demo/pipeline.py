"""The demo behind ``forcetopo demo``: one small compression, its analysis and two figures.

:func:`run_demo` runs the whole pipeline once, at a size that finishes in a few minutes on a
laptop: a one-realization ensemble (:func:`forcetopo.ensemble.run_ensemble`: simulate, then
:func:`forcetopo.measures.snapshot_measures` on every packing-fraction snapshot, then the
reduction to ``summary.h5``), a Fig. 1-style and a Fig. 2-style figure drawn from it by
:mod:`forcetopo.figures`, and a few headline numbers (:func:`demo_headline`). See
``docs/demo.md``.

Layout of the output directory ``OUT``::

    OUT/fig1.png            force snapshots coloured by F/<F>, a thresholded crop, its B0 and B1
    OUT/fig2.png            B0/N over (F/<F>, rho); Z and B0/N against rho at a few F/<F>
    OUT/ensemble/           the one-realization ensemble (docs/ensemble.md, "Files")
    OUT/ensemble.partial/   while a run is under way, or after it was interrupted

A run works in ``OUT/ensemble.partial/`` and only replaces ``OUT/ensemble/`` and the figures
when it has finished, so an interrupted run leaves the previous demo's outputs intact; the same
command again resumes the interrupted one (a different ``n``, ``vc`` or ``seed`` discards it).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import shutil
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .. import defaults
from .._atomic import move_durably
from ..errors import ForcetopoError, InputError

__all__ = ["DEMO_N", "DEMO_VC", "DEMO_PRESET", "DEMO_FIGURES", "DemoHeadline", "DemoResult",
           "check_replaceable", "demo_config", "demo_headline", "demo_out_dir",
           "run_demo"]

#: The demo system: the paper's poly-kinetic disks (rp = 0.2, kt = 0), fewer of them
#: (the paper: N = 2000), walls 4x faster (the paper: vc = 2.5e-5).
DEMO_PRESET = defaults.DEMO_PRESET
DEMO_N = defaults.DEMO_N
DEMO_VC = defaults.DEMO_VC

#: The demo's figures: file stem -> (module, function, description).
DEMO_FIGURES: dict[str, tuple[str, str, str]] = {
    "fig1": ("forcetopo.figures.fig1", "figure_1",
             "Fig. 1-style: force snapshots coloured by F/<F>, a thresholded crop with its "
             "B0 and B1"),
    "fig2": ("forcetopo.figures.fig2", "figure_2",
             "Fig. 2-style: B0/N over (F/<F>, rho); Z and B0/N against rho at a few F/<F>"),
}

#: The packing fraction at which the headline reports F/<F>_m (as the paper discusses).
FM_RHO = 0.85

_PARTIAL = "ensemble.partial"
_FINAL = "ensemble"
_OLD = "ensemble.old"


@dataclass
class DemoHeadline:
    """The few numbers ``forcetopo demo`` prints, read from the demo's ``summary.h5``.

    Attributes
    ----------
    n : int
        Disks.
    snapshots : int
        Packing-fraction snapshots measured.
    rho_first, rho_last : float
        Packing fraction of the first and the last snapshot (measured, not the targets).
    b0_peak : float
        Largest B0 (image clusters) over all snapshots and thresholds.
    b0_peak_per_n : float
        ``b0_peak / n``.
    b0_peak_rho, b0_peak_fbar : float
        Packing-fraction target and threshold F/<F> where it is reached (the first, if tied).
    fm_rho : float
        Packing-fraction target nearest :data:`FM_RHO` (NaN: the run did not get within 0.01).
    fm : float
        F/<F>_m there: the threshold maximizing B0 (NaN as ``fm_rho``).
    b0_at_fm : float
        B0 at ``fm`` there.
    rho_c_b0, rho_c_z : float
        Inflection points of B0(rho; F/<F>_m) and of Z(rho) (NaN: none found).
    rho_c_notes : dict of str to str
        Why a rho_c is NaN (the summary's notes), keyed ``"b0"``, ``"z"``.
    """

    n: int
    snapshots: int
    rho_first: float
    rho_last: float
    b0_peak: float
    b0_peak_per_n: float
    b0_peak_rho: float
    b0_peak_fbar: float
    fm_rho: float
    fm: float
    b0_at_fm: float
    rho_c_b0: float
    rho_c_z: float
    rho_c_notes: dict[str, str] = field(default_factory=dict)


@dataclass
class DemoResult:
    """What :func:`run_demo` did.

    Attributes
    ----------
    out : Path
        The output directory.
    status : str
        ``"complete"`` or ``"interrupted"`` (by ``signal``; the same call again resumes).
    signal : str
        ``"SIGINT"`` or ``"SIGTERM"`` when interrupted, else ``""``.
    ensemble : Path
        The ensemble directory: ``OUT/ensemble`` when complete, ``OUT/ensemble.partial``
        when interrupted.
    run_file, summary : Path
        The simulation run file and the summary in ``ensemble`` (``summary`` does not exist
        while interrupted).
    figures : dict of str to Path
        Figure files written, by stem (``"fig1"``, ``"fig2"``).
    skipped : dict of str to str
        Figures not drawn, by stem, with the reason.
    removed : list of Path
        Figures of an earlier demo removed because this one could not draw them.
    headline : DemoHeadline or None
        None when interrupted.
    resumed : bool
        An interrupted earlier run was continued.
    discarded : str
        Why an interrupted earlier run was thrown away instead ("" if none was).
    replaced : bool
        The outputs of an earlier demo were replaced.
    steps : int
        Time steps of the simulation.
    sim_seconds, measures_seconds, figure_seconds, total_seconds : float
        Wall time spent simulating (this call), measuring, drawing, and in all [s].
    """

    out: Path
    status: str
    ensemble: Path
    run_file: Path
    summary: Path
    signal: str = ""
    figures: dict[str, Path] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    removed: list[Path] = field(default_factory=list)
    headline: DemoHeadline | None = None
    resumed: bool = False
    discarded: str = ""
    replaced: bool = False
    steps: int = 0
    sim_seconds: float = 0.0
    measures_seconds: float = 0.0
    figure_seconds: float = 0.0
    total_seconds: float = 0.0


def demo_config(*, n: int = DEMO_N, vc: float = DEMO_VC, seed: int = defaults.SEED):
    """The demo's :class:`~forcetopo.simulate.SimulationConfig`: the ``poly-kinetic`` preset
    with ``n`` disks and wall speed ``vc`` [d_ave / tau_c]; ``seed`` is the ensemble's root
    seed (the realization's own seed is derived from it).

    Raises
    ------
    InputError
        A bad ``n``, ``vc`` or ``seed`` (the message names it and the valid range).
    """
    from ..simulate.config import build_config

    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"seed={seed!r} is invalid: give a non-negative integer")
    return build_config(preset=DEMO_PRESET, overrides={"n": n, "vc": vc, "seed": seed})


def _finite(value: Any) -> float:
    value = float(value)
    return value if math.isfinite(value) else math.nan


def demo_headline(summary) -> DemoHeadline:
    """The headline numbers of a (one-realization) ensemble summary.

    Parameters
    ----------
    summary : EnsembleSummary
        From :func:`forcetopo.ensemble.read_summary`.

    Returns
    -------
    DemoHeadline
    """
    import numpy as np

    n = int(summary.parameters["config"]["n"])
    targets = np.asarray(summary.rho_target, dtype=np.float64)
    rho = np.asarray(summary.mean["rho"], dtype=np.float64)
    b0 = np.asarray(summary.mean["b0"], dtype=np.float64)
    measured = np.isfinite(rho)
    if np.isfinite(b0).any():
        i, t = np.unravel_index(np.nanargmax(b0), b0.shape)
        peak, peak_rho, peak_f = float(b0[i, t]), float(targets[i]), float(summary.thresholds[t])
    else:
        peak = peak_rho = peak_f = math.nan
    near = int(np.argmin(np.abs(targets - FM_RHO)))
    if abs(targets[near] - FM_RHO) <= 0.01:
        fm_rho, fm, b0_fm = (float(targets[near]), _finite(summary.fm[near]),
                             _finite(summary.b0_at_fm[near]))
    else:
        fm_rho = fm = b0_fm = math.nan
    notes = dict(getattr(summary, "notes", {}) or {})
    return DemoHeadline(
        n=n, snapshots=int(measured.sum()),
        rho_first=float(rho[measured][0]) if measured.any() else math.nan,
        rho_last=float(rho[measured][-1]) if measured.any() else math.nan,
        b0_peak=peak, b0_peak_per_n=peak / n, b0_peak_rho=peak_rho, b0_peak_fbar=peak_f,
        fm_rho=fm_rho, fm=fm, b0_at_fm=b0_fm,
        rho_c_b0=_finite(summary.rho_c_b0), rho_c_z=_finite(summary.rho_c_z),
        rho_c_notes={k: str(notes[f"rho_c_{k}"]) for k in ("b0", "z") if f"rho_c_{k}" in notes},
    )


# ----------------------------------------------------------------------------- steps


def demo_out_dir(out: str | Path) -> Path:
    """Check and create the demo's output directory; returns it as a Path.

    Raises
    ------
    InputError
        ``out`` is a file, cannot be created, or is not writable.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} is a file; give a directory (it is created)")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create --out {str(out)!r} ({exc.strerror or exc}); "
                         "give a writable directory") from None
    if not os.access(out, os.W_OK | os.X_OK):
        raise InputError(f"--out {str(out)!r} is not writable; give a writable directory")
    return out


def _demo_parameters(ensemble: Path) -> dict[str, Any] | None:
    """The demo parameters (preset, n, vc, seed) of a demo's ensemble directory, from its
    manifest; None if it is not one (no readable manifest, or not one poly-kinetic
    realization)."""
    from ..ensemble.layout import EnsembleLayout

    try:
        manifest = json.loads(EnsembleLayout(ensemble).manifest.read_text())
        params = manifest["parameters"]
        found = {"preset": params["config"]["preset"], "n": params["config"]["n"],
                 "vc": params["config"]["vc"], "seed": params["root_seed"]}
        ok = manifest["realizations"] == 1 and found["preset"] == DEMO_PRESET
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return found if ok else None


def check_replaceable(out: str | Path) -> None:
    """Refuse to touch outputs in ``out`` that an earlier demo did not write.

    Raises
    ------
    InputError
        ``out/ensemble``, ``ensemble.partial`` or ``ensemble.old`` is not a demo's
        ensemble (nor empty), or
        ``out/fig1.png`` / ``fig2.png`` exist without a demo's ensemble beside them.
    """
    out = Path(out)
    final = out / _FINAL
    foreign = [p for p in (final, out / _PARTIAL, out / _OLD)
               if p.exists() and not (p.is_dir() and (_demo_parameters(p) is not None
                                                      or not any(p.iterdir())))]
    if not final.exists():
        foreign += [out / f"{stem}.png" for stem in DEMO_FIGURES
                    if (out / f"{stem}.png").exists()]
    if foreign:
        raise InputError(f"{str(foreign[0])!r} is not the output of an earlier forcetopo demo "
                         "and would be replaced; move it away or choose another --out")


def _prepare_partial(partial: Path, wanted: dict[str, Any]) -> tuple[bool, str]:
    """Keep an interrupted run made with the same demo parameters (read from its ensemble
    manifest); discard another demo's. Returns (resumed, why discarded)."""
    if not partial.exists():
        return False, ""
    found = _demo_parameters(partial)
    if found == wanted:
        return True, ""
    if found is not None:
        differing = ", ".join(f"{k}={found.get(k)!r}" for k in wanted
                              if found.get(k) != wanted[k])
        why = f"an interrupted demo with {differing}"
    else:
        why = "an empty interrupted demo"
    shutil.rmtree(partial)
    return False, why


def _draw(ensemble: Path, where: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """Draw the demo figures from ``ensemble`` as PNGs into ``where``."""
    import importlib

    from ..figures import MissingData, load_sources, save_figure

    drawn: dict[str, Path] = {}
    skipped: dict[str, str] = {}
    sources = load_sources([ensemble])
    for stem, (module_name, function, _) in DEMO_FIGURES.items():
        draw = getattr(importlib.import_module(module_name), function)
        try:
            fig = draw(sources, preset=DEMO_PRESET)
        except MissingData as exc:
            skipped[stem] = str(exc)
            continue
        (path,) = save_figure(fig, where, stem, formats=("png",))
        drawn[stem] = Path(path)
    return drawn, skipped


def _install(out: Path, partial: Path, drawn: dict[str, Path],
             skipped: dict[str, str]) -> tuple[dict[str, Path], list[Path], bool]:
    """Move the finished run and its figures into place (each step a durable rename)."""
    final, old = out / _FINAL, out / _OLD
    replaced = final.exists()
    if old.exists():
        shutil.rmtree(old)
    if replaced:
        move_durably(final, old)
    move_durably(partial, final)
    figures = {}
    for stem, path in drawn.items():
        target = out / path.name
        replaced = replaced or target.exists()
        move_durably(final / path.name, target)
        figures[stem] = target
    removed = []
    for stem in skipped:
        stale = out / f"{stem}.png"
        if stale.exists():
            stale.unlink()
            removed.append(stale)
    if old.exists():
        shutil.rmtree(old)
    return figures, removed, replaced


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT and SIGTERM back for the duration (delivered afterwards)."""
    held = {signal.SIGINT, signal.SIGTERM}
    try:
        old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    except (AttributeError, OSError, ValueError):  # pragma: no cover - no pthread_sigmask
        yield
        return
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


# ----------------------------------------------------------------------------- public


def run_demo(out: str | Path = defaults.DEMO_OUT, *, n: int = DEMO_N, vc: float = DEMO_VC,
             seed: int = defaults.SEED, progress: bool | None = None) -> DemoResult:
    """Run the demo: simulate, analyse, draw, into ``out``.

    Parameters
    ----------
    out : str or Path
        Output directory (created). The outputs of an earlier demo there are replaced once
        this one has finished; an interrupted demo with the same ``n``, ``vc``, ``seed`` is
        resumed.
    n : int
        Disks (default 400; the paper: 2000).
    vc : float
        Wall speed [d_ave / tau_c] (default 1e-4; the paper: 2.5e-5).
    seed : int
        Root seed of the one-realization ensemble (the run's own seed is derived from it,
        as in ``forcetopo ensemble``).
    progress : bool or None
        Progress bar on stderr when it is a terminal (False: never).

    Returns
    -------
    DemoResult
        ``status`` is ``"interrupted"`` after SIGINT/SIGTERM (the run is checkpointed; call
        again with the same arguments to continue).

    Raises
    ------
    InputError
        A bad parameter or an unusable ``out``.
    ForcetopoError
        The simulation failed (e.g. became numerically unstable).
    """
    from ..ensemble import read_summary, run_ensemble
    from ..ensemble.layout import EnsembleLayout

    t_start = time.perf_counter()
    config = demo_config(n=n, vc=vc, seed=seed)
    out = demo_out_dir(out)
    check_replaceable(out)
    partial = out / _PARTIAL
    wanted = {"preset": DEMO_PRESET, "n": config.n, "vc": config.vc, "seed": seed}
    resumed, discarded = _prepare_partial(partial, wanted)
    layout = EnsembleLayout(partial)
    ens = run_ensemble(config, partial, realizations=1, seed=seed, workers=1,
                       flush_seconds=5.0, progress=progress)
    result = DemoResult(out=out, status="complete", ensemble=partial,
                        run_file=layout.run_path(0), summary=layout.summary,
                        resumed=resumed, discarded=discarded,
                        sim_seconds=ens.sim_seconds, measures_seconds=ens.measures_seconds)
    if ens.interrupted:
        result.status, result.signal = "interrupted", str(ens.interrupted)
        result.total_seconds = time.perf_counter() - t_start
        return result
    if ens.failed or not ens.complete:
        reason = next(iter(ens.failed.values()), "no result")
        raise ForcetopoError(f"the demo simulation failed: {reason}")
    t0 = time.perf_counter()
    drawn, skipped = _draw(partial, partial)
    result.figure_seconds = time.perf_counter() - t0
    with _signals_deferred():  # a Ctrl-C here would leave half-moved outputs
        result.figures, result.removed, result.replaced = _install(out, partial, drawn,
                                                                   skipped)
    result.skipped = skipped
    final = EnsembleLayout(out / _FINAL)
    result.ensemble, result.run_file, result.summary = final.root, final.run_path(0), final.summary
    result.headline = demo_headline(read_summary(result.summary))
    result.steps = _run_steps(result.run_file)
    result.total_seconds = time.perf_counter() - t_start
    return result


def _run_steps(run_file: Path) -> int:
    from ..io.hdf5 import read_run_attrs

    _, attrs = read_run_attrs(run_file)
    return int(attrs.get("end_step", 0))
