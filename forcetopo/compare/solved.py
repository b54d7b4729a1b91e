"""A photo's solved forces as a simulated snapshot (``forcetopo compare --mode solved``).

``forcetopo solve`` writes the photo's fitted contact forces as a run file of one snapshot
(``solved.h5``, ``docs/solve.md``): positions and radii in units of the mean diameter, per-disk
``force`` = the sum of ``|fn|`` over its contacts [N]. :func:`solved_disks` reads it (from the
output directory or the file) and :func:`solved_curves` counts ``B0/N`` and ``B1/N`` of its
force image ``F/<F>`` exactly as the ensemble did for each of its snapshots
(:func:`forcetopo.raster.snapshot_image` at the ensemble's resolution, then
:func:`forcetopo.homology.betti_curve` with its ``min_hole_area``), so both sides of the
distance are ``F/<F>`` of contact forces.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from .photos import PhotoCurves, PhotoDisks

__all__ = ["solution_file", "solved_disks", "solved_curves"]


def solution_file(solution: str | os.PathLike, photo: str | os.PathLike | None = None) -> Path:
    """The run file of a ``forcetopo solve`` output: ``solution`` itself, or
    ``solution/solved.h5``; ``{stem}`` in ``solution`` is the photo's file name without
    extension.

    Raises
    ------
    InputError
        No such file or directory, or a directory without ``solved.h5``.
    """
    text = os.fspath(solution)
    if photo is not None:
        text = text.replace("{stem}", os.path.splitext(os.path.basename(os.fspath(photo)))[0])
    p = Path(text)
    if p.is_dir():
        p = p / "solved.h5"
        if not p.is_file():
            raise InputError(f"{text}: no solved.h5 in this directory; give the output "
                             "directory of forcetopo solve (--out DIR) or its solved.h5")
    elif not p.is_file():
        raise InputError(f"{text}: no such solution; give the output directory of forcetopo "
                         "solve PHOTO --out DIR (or its solved.h5)")
    return p


def _source_of(path: Path) -> str:
    from ..io import read_run_attrs

    config, attrs = read_run_attrs(path)
    init = str(attrs.get("init") or "")
    return str(config.get("source") or (init[6:] if init.startswith("photo:") else ""))


def solved_disks(solution: str | os.PathLike, photo: str | os.PathLike | None = None, *,
                 check_photo: bool = True) -> tuple[PhotoDisks, object]:
    """The solved photo's disks with ``f̄ = F/<F>`` of the solved forces, and its snapshot.

    Parameters
    ----------
    solution : str or path-like
        ``forcetopo solve``'s output directory or its ``solved.h5`` (``{stem}``: the photo's
        file name without extension), or any forcetopo run file (its last snapshot).
    photo : str or path-like, optional
        The photo it should be the solution of.
    check_photo : bool
        Refuse a solution whose recorded source photo has another file name than ``photo``.

    Returns
    -------
    (PhotoDisks, forcetopo.io.Snapshot)
        ``centers``, ``radii`` in pixels of the solve (its ``pixels_per_d_ave``; 1 if
        absent), ``g2`` the per-disk force [N or model units], ``f_bar = F/<F>``,
        ``contacts`` the disk pairs, ``field`` ``"solved"``.

    Raises
    ------
    InputError
        Missing solution, a solution of another photo, or a snapshot whose forces are all 0.
    """
    from ..io import read_run_attrs, read_snapshot

    path = solution_file(solution, photo)
    source = _source_of(path)
    if check_photo and photo is not None and source and \
            os.path.basename(source) != os.path.basename(os.fspath(photo)):
        raise InputError(f"{path}: this is the solution of {os.path.basename(source)}, not of "
                         f"{os.path.basename(os.fspath(photo))}; give --solution for this "
                         "photo (a {stem} in it is the photo's name)")
    snap = read_snapshot(path, -1)
    force = np.asarray(snap.force, dtype=np.float64)
    if snap.n == 0 or not np.mean(force) > 0:
        raise InputError(f"{path}: every disk of the solution has force 0, so F/<F> is "
                         "undefined; check the solve (its disks.csv flags)")
    _, attrs = read_run_attrs(path)
    ppd = float(attrs.get("pixels_per_d_ave") or 1.0)
    pos = np.asarray(snap.positions, dtype=np.float64)
    centers = np.column_stack([(pos[:, 1].max() - pos[:, 1]), pos[:, 0]]) * ppd
    pairs = np.asarray(snap.contacts, dtype=np.int64).reshape(-1, 2)
    disks = PhotoDisks(path=os.fspath(photo if photo is not None else path),
                       shape=(int(np.ceil(centers[:, 0].max())) + 1,
                              int(np.ceil(centers[:, 1].max())) + 1),
                       centers=centers, radii=np.asarray(snap.radii, dtype=np.float64) * ppd,
                       g2=force, f_bar=force / float(np.mean(force)),
                       contacts=pairs[pairs[:, 1] >= 0], field="solved")
    return disks, snap


def solved_curves(snapshot, path: str, thresholds: np.ndarray, *, resolution: float,
                  min_hole_area: int) -> PhotoCurves:
    """``B0`` and ``B1`` of a solved snapshot's force image ``F/<F>`` at every threshold, as
    the ensemble counts its snapshots (module docstring).

    Parameters
    ----------
    snapshot : forcetopo.io.Snapshot
    path : str
        The photo (for the record).
    thresholds : (T,) array_like of float
        ``F̄`` thresholds [1].
    resolution : float
        Pixels per d_ave (the ensemble's).
    min_hole_area : int
        [pixels] (the ensemble's).

    Returns
    -------
    PhotoCurves
        ``repainted`` True: painted by the simulation's rule at ``resolution``.
    """
    from ..homology import betti_curve
    from ..raster import snapshot_image

    t = np.asarray(thresholds, dtype=np.float64)
    fi = snapshot_image(snapshot, resolution=resolution)
    curve = betti_curve(fi.image, t, min_hole_area=int(min_hole_area),
                        periodic=all(fi.periodic))
    return PhotoCurves(path=os.fspath(path), thresholds=t, b0=curve.b0.astype(np.int64),
                       b1=curve.b1.astype(np.int64), b1_raw=curve.b1_raw.astype(np.int64),
                       n_disks=int(snapshot.n), resolution=float(resolution), repainted=True,
                       min_hole_area=int(min_hole_area))
