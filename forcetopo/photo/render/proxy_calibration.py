"""How well the per-disk ``G^2`` proxy tracks force: rendered photos of known forces through the
photo pipeline of ``analyze``.

:func:`render_calibration_photos` renders snapshots of a simulated compression exactly as
``forcetopo render`` does (:func:`~forcetopo.photo.render.files.render_run_file`: PNG, JSON
sidecar and the truth CSVs ``NAME.disks.csv``, ``NAME.contacts.csv``), with one force unit for
all of them, so that loads grow with the packing fraction as in the simulation.
:func:`proxy_calibration` reads such photos back through
:func:`~forcetopo.photo.pipeline.photo_proxy` (the path of ``forcetopo analyze --mode
g2-disks --centers NAME.disks.csv``), and sets each disk's ``G^2`` against its true force:

- the sum of the normal-force magnitudes of its contacts, walls included (``force_sum =
  "normal"``, the paper's per-particle force, ``docs/model.md``), or of the force vectors'
  magnitudes ``hypot(fn, ft)`` (``"magnitude"``);
- Spearman rank correlations, of all disks pooled and photo by photo (the dependence on load:
  fringes crowd as the load grows), over all disks and over the loaded ones (``F > 0``);
- two monotone (isotonic) fits, by :func:`scipy.optimize.isotonic_regression`: the calibration
  curve ``G^2(F)`` (non-decreasing in ``F``: where it flattens, ``G^2`` has saturated) and the
  map ``F(G^2)`` (the least-squares non-decreasing estimate of the force given ``G^2``, what a
  photo's ``G^2`` can be converted with). Isotonic rather than a formula: ``G^2`` grows as a
  power of ``F`` while fringes are few and wide (``F^1.35`` measured below a third of a fringe),
  then levels off and even falls as they crowd and the blur and the pixels average them out;
  no power law with saturation covers that on real optics, and a monotone fit assumes only
  what a proxy must satisfy (where ``G^2`` falls, it shows as a plateau).

``docs/photoelastic.md`` (*Calibration against rendered packings*) has the figures of
``benchmarks/proxy_calibration.py``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from ... import defaults
from ...errors import InputError
from ..pipeline import PhotoOptions, photo_proxy
from .scene import read_contacts_csv

__all__ = ["FORCE_SUMS", "ProxyCalibration", "disk_force_sums", "monotone_fit",
           "proxy_calibration", "render_calibration_photos", "truth_files"]

#: The per-disk true forces :func:`proxy_calibration` can set ``G^2`` against.
FORCE_SUMS = ("normal", "magnitude")


@dataclass(frozen=True)
class ProxyCalibration:
    """Per-disk ``G^2`` of rendered photos against their true forces.

    Attributes
    ----------
    g2 : (n,) ndarray
        Per-disk ``G^2`` of every photo, as ``analyze`` computes it (the ``g2`` column of its
        ``disks.csv``: ``statistic`` mean [intensity**2 / pixel**2] or sum [intensity**2]).
    force : (n,) ndarray
        True force of each disk [N] (``force_sum``).
    photo : (n,) ndarray of int
        Index of each disk's photo in ``photos``.
    photos : list of str
        The photos, in the order given.
    levels : (P,) ndarray
        A label per photo (e.g. its packing fraction); default ``0, 1, ...``.
    mean_order : (P,) ndarray
        Load of each photo: the fringe order ``8 <fn> / (pi D fsigma)`` at the centre of a disk
        of the mean diameter ``D`` under the mean positive contact normal force ``<fn>``
        diametrally (NaN when its JSON sidecar gives no optics).
    spearman, spearman_loaded : float
        Rank correlation of ``g2`` with ``force`` over all disks pooled, and over those with
        ``force > 0``.
    spearman_by_photo, spearman_loaded_by_photo : (P,) ndarray
        The same photo by photo (NaN where fewer than 3 disks or constant values).
    curve_force, curve_g2 : (K,) ndarray
        The isotonic calibration curve ``G^2(F)``: non-decreasing ``curve_g2`` at the distinct
        forces ``curve_force`` (increasing).
    map_g2, map_force : (L,) ndarray
        The isotonic map ``F(G^2)`` at the distinct ``G^2`` values ``map_g2`` (increasing).
    force_sum : str
        One of :data:`FORCE_SUMS`.
    options : dict
        The :class:`~forcetopo.photo.PhotoOptions` used (provenance).
    """

    g2: np.ndarray
    force: np.ndarray
    photo: np.ndarray
    photos: list
    levels: np.ndarray
    mean_order: np.ndarray
    spearman: float
    spearman_loaded: float
    spearman_by_photo: np.ndarray
    spearman_loaded_by_photo: np.ndarray
    curve_force: np.ndarray
    curve_g2: np.ndarray
    map_g2: np.ndarray
    map_force: np.ndarray
    force_sum: str = "normal"
    options: dict = field(default_factory=dict)

    def force_from_g2(self, g2) -> np.ndarray:
        """Force [N] of disks of per-disk ``G^2`` ``g2`` by the monotone map (linear between
        its points, constant beyond its ends)."""
        return np.interp(np.asarray(g2, dtype=float), self.map_g2, self.map_force)

    def g2_from_force(self, force) -> np.ndarray:
        """``G^2`` expected of disks under ``force`` [N] by the calibration curve."""
        return np.interp(np.asarray(force, dtype=float), self.curve_force, self.curve_g2)

    def summary(self) -> dict:
        """JSON-ready numbers: pooled and per-photo Spearman, loads, counts."""
        return {"photos": len(self.photos), "disks": int(self.g2.size),
                "force_sum": self.force_sum, "spearman": self.spearman,
                "spearman_loaded": self.spearman_loaded,
                "per_photo": [
                    {"photo": os.path.basename(p), "level": float(lv), "mean_order": float(mo),
                     "disks": int(np.count_nonzero(self.photo == k)),
                     "loaded": int(np.count_nonzero((self.photo == k) & (self.force > 0))),
                     "spearman": float(s), "spearman_loaded": float(sl)}
                    for k, (p, lv, mo, s, sl) in enumerate(zip(
                        self.photos, self.levels, self.mean_order, self.spearman_by_photo,
                        self.spearman_loaded_by_photo))],
                "options": self.options}


def monotone_fit(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares non-decreasing fit of ``y`` as a function of ``x``.

    Points of equal ``x`` are first averaged (weighted by their count), then
    :func:`scipy.optimize.isotonic_regression` (pool-adjacent-violators) fits the averages.

    Returns
    -------
    xs : (K,) ndarray
        The distinct ``x``, increasing.
    fit : (K,) ndarray
        The fitted, non-decreasing values at ``xs``.
    """
    from scipy.optimize import isotonic_regression

    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.size != y.size or x.size == 0:
        raise InputError(f"monotone fit: need equally many x and y values, at least one; got "
                         f"{x.size} and {y.size}")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        raise InputError("monotone fit: x and y must be finite numbers")
    xs, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    means = np.bincount(inverse, y, xs.size) / counts
    return xs, isotonic_regression(means, weights=counts.astype(float), increasing=True).x


def disk_force_sums(n_disks: int, contacts, *, force_sum: str = "normal") -> np.ndarray:
    """Per-disk true force [N] from contact forces (:class:`~forcetopo.photo.ContactForces`):
    the sum over each disk's contacts (walls included) of ``fn`` (``"normal"``) or of
    ``hypot(fn, ft)`` (``"magnitude"``)."""
    if force_sum not in FORCE_SUMS:
        raise InputError(f"force_sum must be one of {', '.join(FORCE_SUMS)}, got {force_sum!r}")
    mag = np.abs(contacts.fn) if force_sum == "normal" else np.hypot(contacts.fn, contacts.ft)
    pair = contacts.j >= 0
    return (np.bincount(contacts.i, mag, n_disks)
            + np.bincount(contacts.j[pair], mag[pair], n_disks))


def truth_files(photo) -> tuple[Path, Path]:
    """``NAME.disks.csv`` and ``NAME.contacts.csv`` next to photo ``NAME.png``: the truth that
    ``forcetopo render`` writes with a photo of a run file."""
    p = Path(photo)
    stem = p.with_suffix("")
    return Path(f"{stem}.disks.csv"), Path(f"{stem}.contacts.csv")


def _sidecar_optics(photo) -> dict | None:
    """``request.optics`` of the photo's JSON sidecar, if any."""
    try:
        meta = json.loads(Path(photo).with_suffix(".json").read_text(encoding="utf-8"))
        optics = meta["request"]["optics"]
        return optics if isinstance(optics, dict) else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def _mean_order(radii, contacts, optics) -> float:
    if not optics:
        return math.nan
    try:
        fsigma = float(np.atleast_1d(optics["fsigma"])[0])
        m_per_px = float(optics["m_per_px"])
    except (KeyError, TypeError, ValueError):
        return math.nan
    fn = contacts.fn[contacts.fn > 0]
    if not fn.size:
        return 0.0
    diameter = 2.0 * float(np.mean(radii)) * m_per_px
    return 8.0 * float(fn.mean()) / (math.pi * diameter * fsigma)


def _spearman(a, b) -> float:
    from scipy.stats import spearmanr

    if a.size < 3 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return math.nan
    return float(spearmanr(a, b).statistic)


def proxy_calibration(photos: Sequence[str | os.PathLike], *,
                      options: PhotoOptions | None = None, levels: Sequence[float] | None = None,
                      force_sum: str = "normal",
                      centers_index_base: int = defaults.CENTERS_INDEX_BASE
                      ) -> ProxyCalibration:
    """Per-disk ``G^2`` of rendered photos against the true per-disk forces (module docstring).

    Parameters
    ----------
    photos : sequence of path
        Photos with their truth next to them (:func:`truth_files`: ``NAME.disks.csv`` ``x, y,
        r`` [pixels], ``NAME.contacts.csv`` ``i, j, fn, ft`` [N]), as ``forcetopo render``
        writes them from a run file (:func:`render_calibration_photos`).
    options : PhotoOptions, optional
        The photo pipeline (channel, field, blur, clip, statistic; default those of
        ``analyze``); ``mode`` is set to ``g2-disks`` and the disks to each photo's disks CSV.
    levels : sequence of float, optional
        A label per photo (e.g. the packing fraction of its snapshot).
    force_sum : {"normal", "magnitude"}
        The true per-disk force (:func:`disk_force_sums`).
    centers_index_base : {1, 0}
        Of the disks CSVs (``forcetopo render --centers-index-base``, default 1).

    Returns
    -------
    ProxyCalibration

    Raises
    ------
    InputError
        No photos, a photo or truth file missing or unreadable, contacts naming disks the
        disks file does not have, ``levels`` of the wrong length, an unknown ``force_sum``,
        or fewer than 3 disks or constant ``G^2`` or forces (no rank correlation).

    Notes
    -----
    Cost: one ``analyze`` of each photo (read, blur, per-disk ``G^2``), seconds for
    megapixel photos.
    """
    photos = [os.fspath(p) for p in photos]
    if not photos:
        raise InputError("proxy calibration needs at least one photo")
    if force_sum not in FORCE_SUMS:
        raise InputError(f"force_sum must be one of {', '.join(FORCE_SUMS)}, got {force_sum!r}")
    if levels is None:
        levels_arr = np.arange(len(photos), dtype=float)
    else:
        levels_arr = np.asarray(levels, dtype=float).ravel()
        if levels_arr.size != len(photos):
            raise InputError(f"levels: one per photo needed, got {levels_arr.size} for "
                             f"{len(photos)} photos")
    base = PhotoOptions() if options is None else options
    g2s, forces, which, orders = [], [], [], []
    for k, path in enumerate(photos):
        disks_csv, contacts_csv = truth_files(path)
        for need in (path, disks_csv, contacts_csv):
            if not os.path.isfile(need):
                raise InputError(f"{need}: no such file; a calibration photo needs its truth "
                                 "next to it (forcetopo render of a run file writes "
                                 "NAME.disks.csv and NAME.contacts.csv)")
        # normalize="none": a photo of unloaded disks (all G^2 = 0) is data here, not an error
        o = dataclasses.replace(base, mode="g2-disks", normalize="none",
                                centers=os.fspath(disks_csv),
                                centers_index_base=centers_index_base, disks=None,
                                radius_range=None)
        pfi = photo_proxy(path, o)
        contacts = read_contacts_csv(contacts_csv)
        n = pfi.radii.size
        contacts.validate(n, source=os.fspath(contacts_csv))
        g2s.append(np.asarray(pfi.raw_disk_values, dtype=float))
        forces.append(disk_force_sums(n, contacts, force_sum=force_sum))
        which.append(np.full(n, k, dtype=np.int64))
        orders.append(_mean_order(pfi.radii, contacts, _sidecar_optics(path)))
    g2 = np.concatenate(g2s)
    force = np.concatenate(forces)
    photo = np.concatenate(which)
    if g2.size < 3 or np.ptp(g2) == 0 or np.ptp(force) == 0:
        raise InputError(f"proxy calibration needs at least 3 disks whose G^2 and forces "
                         f"are not all equal; got {g2.size} disks (check that the photos show "
                         "loaded disks, e.g. channel=)")
    loaded = force > 0
    by, by_loaded = [], []
    for k in range(len(photos)):
        sel = photo == k
        by.append(_spearman(g2[sel], force[sel]))
        by_loaded.append(_spearman(g2[sel & loaded], force[sel & loaded]))
    curve_force, curve_g2 = monotone_fit(force, g2)
    map_g2, map_force = monotone_fit(g2, force)
    return ProxyCalibration(
        g2=g2, force=force, photo=photo, photos=photos, levels=levels_arr,
        mean_order=np.array(orders, dtype=float), spearman=_spearman(g2, force),
        spearman_loaded=_spearman(g2[loaded], force[loaded]),
        spearman_by_photo=np.array(by), spearman_loaded_by_photo=np.array(by_loaded),
        curve_force=curve_force, curve_g2=curve_g2, map_g2=map_g2, map_force=map_force,
        force_sum=force_sum,
        options={k: (os.fspath(v) if isinstance(v, os.PathLike) else v)
                 for k, v in dataclasses.asdict(base).items()
                 if k not in ("centers", "disks", "radius_range")})


def render_calibration_photos(run_file: str | os.PathLike, out_dir: str | os.PathLike,
                              optics, *, snapshots: Sequence[int] | None = None,
                              px_per_diameter: float = defaults.RENDER_PX_PER_DIAMETER,
                              top_order: float = 2.0, tangential: str = defaults.TANGENTIAL,
                              seed: int = 0, bits: int = defaults.RENDER_BITS,
                              progress: bool | None = None) -> tuple[list[Path], np.ndarray]:
    """Render the snapshots of a run file for :func:`proxy_calibration`, as ``forcetopo render
    FILE.h5`` does (every snapshot, with one force unit), and return the selected ones.

    Parameters
    ----------
    run_file : path
        A forcetopo run file (``forcetopo simulate``).
    out_dir : path
        Where the photos, their JSON sidecars and truth CSVs go (an existing, up-to-date photo
        is not rendered again).
    optics : Optics
        The polariscope and camera; its ``m_per_px`` with ``px_per_diameter`` fixes the
        physical disk size (``diameter_m = m_per_px * px_per_diameter``).
    snapshots : sequence of int, optional
        Snapshot indices to return (default all with a positive contact force); the force
        unit is set on these.
    px_per_diameter : float
        Pixels per mean disk diameter.
    top_order : float
        One force unit for all photos, chosen so that the snapshot with the largest mean
        contact normal force shows ``top_order`` fringe orders at the centre of a mean disk
        under that force diametrally (:func:`~forcetopo.photo.auto_force_unit`); the other
        snapshots show the simulation's smaller loads in the same unit.
    tangential : {"balanced", "none", "positive"}
        Signs of the stored tangential forces (``forcetopo render --tangential``).
    seed : int
        Root seed of the noise (per snapshot, as ``forcetopo render``).
    bits : {8, 16}
        PNG depth (8: as a camera's JPEG).
    progress : bool, optional
        Progress bar on stderr (default: if it is a terminal).

    Returns
    -------
    photos : list of Path
    rho : (P,) ndarray
        Packing fraction of each photo's snapshot.

    Raises
    ------
    InputError
        No run file, ``top_order`` not a positive number, no snapshot with a positive force.
    forcetopo._signals.Interrupted
        SIGINT or SIGTERM: the photos written so far are complete, and the same call again
        renders only the rest.
    """
    import dataclasses as dc

    from ..._signals import Interrupted
    from ...io import read_snapshot, snapshot_count
    from .files import render_run_file
    from .from_snapshot import auto_force_unit

    path = os.fspath(run_file)
    if not os.path.isfile(path):
        raise InputError(f"{path}: no such run file")
    if not (math.isfinite(top_order) and top_order > 0):
        raise InputError(f"top_order must be a number > 0, got {top_order}")
    count = snapshot_count(path)
    if snapshots is not None:
        bad = [k for k in snapshots if not -count <= int(k) < count]
        if bad:
            raise InputError(f"{path} holds {count} snapshots; index {bad[0]} is out of range")
        snapshots = list(dict.fromkeys(int(k) % count for k in snapshots))
    snaps = {k: read_snapshot(path, k) for k in
             (range(count) if snapshots is None else snapshots)}
    if snapshots is None:
        snaps = {k: s for k, s in snaps.items()
                 if np.any(np.asarray(s.contact_normal_force) > 0)}
    if not snaps:
        raise InputError(f"{path}: no snapshot with a positive contact force to render")

    def mean_positive(snap):
        fn = np.asarray(snap.contact_normal_force, dtype=float)
        return float(fn[fn > 0].mean()) if np.any(fn > 0) else 0.0

    top = max(snaps.values(), key=mean_positive)
    diameter_m = float(optics.m_per_px) * float(px_per_diameter)
    fsigma = optics.fsigma if optics.channels == 1 else optics.fsigma[0]
    force_unit = auto_force_unit([top], diameter_m=diameter_m, fsigma=fsigma,
                                 mean_order=top_order)
    summary = render_run_file(path, out_dir, lambda m: dc.replace(optics, m_per_px=m),
                              px_per_diameter=px_per_diameter, diameter_m=diameter_m,
                              force_unit=force_unit, tangential=tangential, seed=seed,
                              bits=bits, progress=progress)
    if summary.signal:  # the photos written are complete; the same call renders the rest
        raise Interrupted(summary.signal)
    stem = Path(path).stem
    photos = [Path(out_dir) / f"{stem}-s{k:04d}.png" for k in snaps]
    rho = [float(s.rho) for s in snaps.values()]
    return photos, np.array(rho)
