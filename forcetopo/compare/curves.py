"""Simulated Betti curves of an ensemble: ``B0/N`` and ``B1/N`` against ``F̄`` per ρ target.

Read from the ensemble's ``summary.h5`` (:func:`forcetopo.ensemble.read_summary`): the mean and
the sample standard deviation over realizations of ``b0_per_n`` and ``b1_per_n`` on the
ensemble's threshold grid, with the force-image parameters (resolution, ``min_hole_area``)
the curves were made with, so photos can be imaged the same way (:mod:`.photos`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..ensemble.layout import SUMMARY_H5
from ..errors import FormatError, InputError

__all__ = ["QUANTITIES", "SimulatedCurves", "read_simulated_curves"]

#: Curves that can be compared: ``b0`` (components) and ``b1`` (holes), each divided by N.
QUANTITIES = ("b0", "b1")


@dataclass(frozen=True)
class SimulatedCurves:
    """The ensemble's normalized Betti curves.

    Attributes
    ----------
    source : str
        The ensemble directory (or summary file) read.
    rho : (P,) ndarray of float64
        Packing-fraction targets with data for every threshold (others are dropped) [1].
    thresholds : (T,) ndarray of float64
        The ensemble's ``F̄`` grid [mean particle force].
    mean, std : dict of str to (P, T) ndarray of float64
        Keys :data:`QUANTITIES`: mean and sample standard deviation (ddof = 1; NaN with one
        realization) over realizations of ``B0/N`` and ``B1/N`` [1].
    count : (P,) ndarray of int64
        Realizations behind each row (the least over thresholds).
    n : (P,) ndarray of float64
        Mean number of bulk disks N [1].
    resolution : float
        Force-image resolution of the ensemble's ``b0``/``b1`` [pixels per d_ave].
    min_hole_area : int
        Holes smaller than this were not counted in ``b1`` [pixels at ``resolution``].
    rho_c_b0, rho_c_z : float
        The ensemble's jamming density ρ_c, the inflection point of ``B0(ρ; F̄m)`` and of
        ``Z(ρ)`` as its summary records them (:mod:`forcetopo.ensemble.reduce`; NaN: no
        inflection found, or not known) [1].
    """

    source: str
    rho: np.ndarray
    thresholds: np.ndarray
    mean: dict
    std: dict
    count: np.ndarray
    n: np.ndarray
    resolution: float
    min_hole_area: int
    rho_c_b0: float = math.nan
    rho_c_z: float = math.nan


def _is_export(summary_file: Path) -> bool:
    """Whether ``summary_file`` is a trimmed copy written by ``forcetopo.reproduce.export``
    (root attribute ``compact``), which keeps fewer measures than the ensemble's own."""
    import h5py

    try:
        with h5py.File(summary_file, "r") as f:
            return "compact" in f.attrs
    except OSError:
        return False


def read_simulated_curves(path: str | os.PathLike) -> SimulatedCurves:
    """Read an ensemble's ``B0/N`` and ``B1/N`` curves from its ``summary.h5``.

    Parameters
    ----------
    path : str or path-like
        Ensemble directory holding ``summary.h5`` (``forcetopo ensemble --out DIR``), or the
        summary file itself.

    Returns
    -------
    SimulatedCurves
        Only the ρ targets where every threshold has at least one realization.

    Raises
    ------
    InputError
        No such directory, no ``summary.h5`` in it, or a summary without Betti curves.
    FormatError
        Not a forcetopo ensemble summary.
    """
    from ..ensemble import read_summary
    from ..homology import min_hole_area_for

    p = Path(path)
    if not p.exists():
        raise InputError(f"{path}: no such ensemble directory; give a directory made by "
                         "forcetopo ensemble --out DIR")
    if p.is_dir() and not (p / SUMMARY_H5).exists():
        raise InputError(f"{path}: no summary.h5 in this directory; give an ensemble "
                         "directory (forcetopo ensemble --out DIR), or run forcetopo "
                         "ensemble on it to write the summary")
    try:
        summary = read_summary(p)
    except FormatError as exc:
        if p.is_dir():
            raise
        raise type(exc)(f"{exc}; give the ensemble directory (forcetopo ensemble --out DIR) "
                        "or its summary.h5") from None
    missing = [f"{q}_per_n" for q in QUANTITIES if f"{q}_per_n" not in summary.mean]
    if missing:
        if _is_export(p / SUMMARY_H5 if p.is_dir() else p):
            raise InputError(f"{path}: this exported summary (forcetopo reproduce's "
                             f"data/reproduction/) has no {', '.join(missing)}; give the "
                             "ensemble's own directory (e.g. runs/machine/systems/poly-static)")
        raise InputError(f"{path}: the ensemble summary has no {', '.join(missing)}; "
                         "rerun forcetopo ensemble with this version to rewrite it")
    mean = {q: np.asarray(summary.mean[f"{q}_per_n"], dtype=np.float64) for q in QUANTITIES}
    std = {q: np.asarray(summary.std[f"{q}_per_n"], dtype=np.float64) for q in QUANTITIES}
    count = np.min(np.stack([np.asarray(summary.count[f"{q}_per_n"]) for q in QUANTITIES]),
                   axis=(0, 2)).astype(np.int64)
    finite = np.all(np.stack([np.isfinite(mean[q]) for q in QUANTITIES]), axis=(0, 2))
    keep = (count > 0) & finite
    if not np.any(keep):
        raise InputError(f"{path}: the ensemble summary holds no finished realization; "
                         "run forcetopo ensemble to finish it")
    params = summary.parameters
    resolution = float(params.get("resolution") or 10.0)
    hole = params.get("min_hole_area")
    hole = int(min_hole_area_for(resolution)) if hole is None else int(hole)
    return SimulatedCurves(
        source=os.fspath(path),
        rho=np.asarray(summary.rho_target, dtype=np.float64)[keep],
        thresholds=np.asarray(summary.thresholds, dtype=np.float64),
        mean={q: v[keep] for q, v in mean.items()},
        std={q: v[keep] for q, v in std.items()},
        count=count[keep],
        n=np.asarray(summary.mean["n"], dtype=np.float64)[keep],
        resolution=resolution,
        min_hole_area=hole,
        rho_c_b0=float(summary.rho_c_b0),
        rho_c_z=float(summary.rho_c_z),
    )
