"""An ensemble seen as the photo is seen: its snapshots rendered with the photo's optics and put
through the photo's own ``G²`` pipeline (``forcetopo compare --as-photo``).

For each chosen snapshot (every ``rho_every``-th ρ target of the ensemble's grid, in the first
``realizations`` run files):

1. **Render** it (:func:`forcetopo.photo.render_run_file`: the forward model of
   ``docs/render.md``) at the photo's disk size, a mean diameter ``2 <r>`` of
   ``px_per_diameter`` pixels (default the photo's), with the photo's ``fσ`` [N/m], scale
   ``m_per_px`` [m/pixel], field and blur. The load: each snapshot's model forces are scaled
   to newtons so that its mean positive contact normal force is ``mean_force`` [N] (the
   photo's, e.g. from its ``forcetopo solve`` fit), or, without it, gives ``mean_order``
   fringe orders at the centre of a mean disk loaded diametrally (``8 F / (π D fσ)``). One
   unit per snapshot: a photo is taken at its own load, whatever its ρ.
2. **Read it back as a photo**: :func:`forcetopo.photo.photo_proxy` (what
   :func:`forcetopo.compare.photo_disks` runs on the photo) on the rendered PNG with the
   rendered disks (the truth CSV; no detection noise) and the photo's ``PhotoOptions``
   (per-disk ``G²``, blur, clip, rim mask, statistic, contact tolerance; a grey render has one
   channel), and ``f̄ = G²/<G²>``; a render without fringes (a loose packing without forces)
   has ``f̄ = 0`` on every disk, where the photo pipeline would refuse a photo.
3. **Count** ``B0/N`` and ``B1/N`` of those disks repainted at the ensemble's resolution
   (:func:`forcetopo.compare.disk_betti_curves`), as the photo's are.

The mean and sample standard deviation over the realizations at each ρ make a
:class:`~forcetopo.compare.SimulatedCurves`, so ``d(ρ)``, the spread and the best match are
computed exactly as against the ensemble's own ``F/<F>`` curves, now with the same quantity on
both sides.

Renders are cached in ``cache_dir`` (PNG, JSON provenance and truth CSVs, as ``forcetopo
render`` writes them, plus ``NAME.g2.npz`` of the per-disk values), in a sub-directory per
ensemble and set of optics and pipeline options: a rerun with the same options reads them
back (a run file changed since is rendered again).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import defaults
from ..ensemble.layout import EXPORTED_RUN_NAME, run_files
from ..errors import InputError
from .curves import QUANTITIES, SimulatedCurves

__all__ = ["AsPhotoOptions", "rendered_snapshots", "rendered_curves"]



@dataclass(frozen=True, kw_only=True)
class AsPhotoOptions:
    """How to render an ensemble's snapshots as the photo (defaults: :mod:`forcetopo.defaults`).

    Attributes
    ----------
    fsigma : float
        The photo's stress-optic coefficient [N/m].
    m_per_px : float
        The photo's scale [m per pixel].
    field : {"dark", "light"}, optional
        Polariscope field of the renders; default the photo's (as its ``G²`` found it).
    blur : float
        Gaussian blur of the renders [pixels].
    px_per_diameter : float, optional
        Mean disk diameter ``2 <r>`` of the renders [pixels]; default the photo's (a
        snapshot is drawn at ``px_per_diameter / (2 <r>)`` pixels per ``d_ave``).
    mean_force : float, optional
        Mean positive contact normal force of each render [N] (the photo's); default from
        ``mean_order``.
    mean_order : float
        Without ``mean_force``: fringe orders at the centre of a mean disk under the mean
        contact force, diametrally.
    realizations : int
        Run files rendered (the lowest-numbered), >= 1.
    rho_every : int
        Render every k-th ρ target of the ensemble's grid (1: all).
    tangential : {"balanced", "none", "positive"}
        Signs of the stored tangential forces (:func:`forcetopo.photo.snapshot_scene`).
    """

    fsigma: float
    m_per_px: float = defaults.COMPARE_M_PER_PX
    field: str | None = None
    blur: float = defaults.OPTICS_BLUR
    px_per_diameter: float | None = None
    mean_force: float | None = None
    mean_order: float = defaults.RENDER_MEAN_ORDER
    realizations: int = defaults.COMPARE_AS_PHOTO_REALIZATIONS
    rho_every: int = defaults.COMPARE_AS_PHOTO_RHO_EVERY
    tangential: str = defaults.TANGENTIAL

    def __post_init__(self) -> None:
        def positive(name, allow_none=False):
            v = getattr(self, name)
            if v is None and allow_none:
                return
            if not (isinstance(v, (int, float)) and not isinstance(v, bool)
                    and math.isfinite(v) and v > 0):
                raise InputError(f"{name}= must be a number > 0, got {v!r}")

        positive("fsigma")
        positive("m_per_px")
        positive("mean_order")
        positive("px_per_diameter", allow_none=True)
        positive("mean_force", allow_none=True)
        if not (isinstance(self.blur, (int, float)) and math.isfinite(self.blur)
                and self.blur >= 0):
            raise InputError(f"blur= must be >= 0 pixels, got {self.blur!r}")
        if self.field is not None and self.field not in defaults.POLARISCOPE_FIELDS:
            raise InputError(f"field= must be one of {', '.join(defaults.POLARISCOPE_FIELDS)}, "
                             f"got {self.field!r}")
        for name in ("realizations", "rho_every"):
            v = getattr(self, name)
            if not (isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1):
                raise InputError(f"{name}= must be an integer >= 1, got {v!r}")
        if self.tangential not in defaults.TANGENTIAL_MODES:
            raise InputError(f"tangential= must be one of {', '.join(defaults.TANGENTIAL_MODES)}"
                             f", got {self.tangential!r}")

    def resolved(self, disks) -> "AsPhotoOptions":
        """These options with the photo's field and disk size filled in from ``disks``
        (:class:`~forcetopo.compare.PhotoDisks` of the photo)."""
        return dataclasses.replace(
            self, field=self.field or disks.field,
            px_per_diameter=self.px_per_diameter or float(disks.pixels_per_diameter))

    def as_dict(self) -> dict:
        """JSON-ready (provenance)."""
        return dataclasses.asdict(self)


def _run_files(source: str | os.PathLike) -> list[Path]:
    """The ensemble's run files ``rNNNN.h5`` in order, or its exported ``snapshots.h5``."""
    p = Path(source)
    directory = p if p.is_dir() else p.parent
    runs = run_files(directory)
    if runs:
        return runs
    if (directory / EXPORTED_RUN_NAME).is_file():
        return [directory / EXPORTED_RUN_NAME]
    raise InputError(f"{source}: --as-photo renders the ensemble's snapshots and needs its run "
                     "files (rNNNN.h5) or an exported snapshots.h5 next to summary.h5; give "
                     "the ensemble's own directory")


def rendered_snapshots(source: str | os.PathLike, rho_grid, options: AsPhotoOptions
                       ) -> list[tuple[Path, int, float]]:
    """The snapshots to render: ``(run_file, snapshot_index, rho_target)`` for every
    ``options.rho_every``-th value of ``rho_grid`` found as a ρ-target snapshot in the first
    ``options.realizations`` run files.

    Raises
    ------
    InputError
        No run file, or no snapshot at any of those ρ targets.
    """
    from ..io import snapshot_table

    grid = np.asarray(rho_grid, dtype=np.float64)[::options.rho_every]
    chosen = []
    for run in _run_files(source)[:options.realizations]:
        for k, attrs in enumerate(snapshot_table(run)):
            target = float(attrs.get("rho_target", math.nan))
            if attrs.get("kind") not in ("rho", "") or not math.isfinite(target):
                continue
            if np.any(np.abs(grid - target) < 1e-6):
                chosen.append((run, k, target))
    if not chosen:
        raise InputError(f"{source}: no packing-fraction snapshot of its run files is at a "
                         "ρ target of the ensemble's summary; give the ensemble's own "
                         "directory")
    return chosen


def _key(request: dict) -> str:
    text = json.dumps(request, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _force_unit(snapshot, mean_force: float | None, opts: AsPhotoOptions) -> float:
    """Newtons per model force unit of one snapshot (module docstring, step 1)."""
    from ..photo import auto_force_unit

    if mean_force is None:
        d_ave_m = opts.px_per_diameter * opts.m_per_px / (2.0 * float(np.mean(snapshot.radii)))
        return auto_force_unit([snapshot], diameter_m=d_ave_m, fsigma=opts.fsigma,
                               mean_order=opts.mean_order)
    fn = np.asarray(snapshot.contact_normal_force, dtype=float)
    fn = fn[fn > 0]
    return float(mean_force) / float(fn.mean()) if fn.size else 1.0


def _render_and_read(run: Path, k: int, directory: Path, opts: AsPhotoOptions,
                     photo_options) -> dict:
    """Render snapshot ``k`` of ``run`` into ``directory`` (skipped if up to date) and read
    it back through the photo pipeline; the per-disk values, cached as ``NAME.g2.npz``."""
    from ..io import read_snapshot
    from ..photo import Optics, photo_proxy, read_centers, render_run_file

    name = f"{run.stem}-s{k:04d}"
    npz = directory / f"{name}.g2.npz"
    stamp = _key({"run": os.fspath(run.resolve()), "snapshot": k,
                  "mtime_ns": run.stat().st_mtime_ns})
    if npz.is_file():
        with np.load(npz, allow_pickle=False) as f:
            if str(f["stamp"]) == stamp:
                return {key: f[key] for key in f.files}
        # the run file changed since: render again (the render's own check compares the
        # request only, not the file's contents)
        (directory / f"{name}.json").unlink(missing_ok=True)
    snap = read_snapshot(run, k)
    # the photo's mean disk diameter [pixels] is the snapshot's mean diameter [d_ave]
    px_per_d_ave = opts.px_per_diameter / (2.0 * float(np.mean(snap.radii)))
    unit = _force_unit(snap, opts.mean_force, opts)
    optics = Optics(fsigma=opts.fsigma, m_per_px=opts.m_per_px, field=opts.field,
                    blur=opts.blur)
    summary = render_run_file(f"{run}:{k}", directory, lambda _scale: optics,
                              px_per_diameter=px_per_d_ave,
                              diameter_m=px_per_d_ave * opts.m_per_px,
                              force_unit=unit, tangential=opts.tangential, index_base=0,
                              progress=False)
    if summary.signal:
        from .._signals import Interrupted

        raise Interrupted(summary.signal)
    png = directory / f"{name}.png"
    centers, radii = read_centers(directory / f"{name}.disks.csv", index_base=0)
    po = dataclasses.replace(photo_options, centers=None, radius_range=None,
                             disks=(centers, radii), field=opts.field)
    # the photo's pipeline (photo_disks) without its division by <G²>, done here, so that a
    # render without fringes (a loose packing carries no force) is a photo with f̄ = 0
    pfi = photo_proxy(png, po, mode="g2-disks", normalize="none")
    g2 = np.asarray(pfi.raw_disk_values, dtype=np.float64)
    mean = float(np.mean(g2)) if g2.size else 0.0
    values = {"stamp": np.asarray(stamp), "centers": np.asarray(pfi.centers, dtype=np.float64),
              "radii": np.asarray(pfi.radii, dtype=np.float64), "g2": g2,
              "f_bar": g2 / mean if mean > 0 else np.zeros_like(g2),
              "contacts": np.asarray(pfi.contacts, dtype=np.int64).reshape(-1, 2),
              "shape": np.asarray(pfi.image.shape), "force_unit": np.asarray(unit)}
    import io

    from .._atomic import write_bytes_atomically

    buffer = io.BytesIO()
    np.savez(buffer, **values)
    write_bytes_atomically(npz, buffer.getvalue())
    return values


def rendered_curves(source: str | os.PathLike, sim: SimulatedCurves, photo,
                    photo_options, options: AsPhotoOptions, *, cache_dir: str | os.PathLike,
                    progress: bool | None = None) -> tuple[SimulatedCurves, dict]:
    """The ensemble's ``B0/N`` and ``B1/N`` curves as the photo's pipeline sees them.

    Parameters
    ----------
    source : str or path-like
        The ensemble directory (run files ``rNNNN.h5`` or an exported ``snapshots.h5``).
    sim : SimulatedCurves
        The ensemble's own curves (its ρ grid, thresholds, resolution, ``min_hole_area``).
    photo : PhotoDisks
        The photo's disks (its field and disk size are the defaults of ``options``).
    photo_options : forcetopo.photo.PhotoOptions
        The options the photo was read with: the renders are read the same way.
    options : AsPhotoOptions
    cache_dir : path
        Where renders are kept (a sub-directory per ensemble and set of options).
    progress : bool, optional
        Progress bar on stderr (default: if it is a terminal).

    Returns
    -------
    (SimulatedCurves, dict)
        The curves (mean and sample standard deviation over the rendered realizations at
        each rendered ρ target, NaN with one; ``source`` the ensemble's) and the provenance
        (options, the cache directory, the snapshots rendered, the run files).

    Raises
    ------
    InputError
        No run file or no snapshot at the ρ targets (:func:`rendered_snapshots`), bad
        optics, or a render above the photo options' ``max_pixels``.

    Notes
    -----
    Cost: one render and one ``G²`` pass per snapshot, about the cost of reading a photo of
    N disks at ``px_per_diameter`` (seconds for 150 disks at 124-265 pixels per diameter);
    cached.
    """
    from .._atomic import write_text_atomically
    from .._progress import ProgressBar
    from .photos import PhotoDisks, disk_betti_curves

    opts = options.resolved(photo)
    pipeline = {k: v for k, v in dataclasses.asdict(photo_options).items()
                if k not in ("centers", "disks", "radius_range", "detect_channel",
                             "sensitivity", "centers_index_base", "max_pixels")}
    request = {"ensemble": os.fspath(Path(source).resolve()),
               "optics": opts.as_dict() | {"realizations": None, "rho_every": None},
               "pipeline": pipeline}
    directory = Path(cache_dir) / _key(request)
    directory.mkdir(parents=True, exist_ok=True)
    write_text_atomically(directory / "request.json",
                          json.dumps(request, indent=1, sort_keys=True, default=str) + "\n")
    chosen = rendered_snapshots(source, sim.rho, opts)
    curves: dict[float, list] = {}
    bar = ProgressBar(len(chosen), enabled=progress)
    try:
        for done, (run, k, target) in enumerate(chosen):
            v = _render_and_read(run, k, directory, opts, photo_options)
            disks = PhotoDisks(path=f"{run}:{k}", shape=tuple(int(x) for x in v["shape"]),
                               centers=v["centers"], radii=v["radii"], g2=v["g2"],
                               f_bar=v["f_bar"], contacts=v["contacts"].reshape(-1, 2),
                               field=str(opts.field))
            c = disk_betti_curves(disks, sim.thresholds, resolution=sim.resolution,
                                  min_hole_area=sim.min_hole_area)
            curves.setdefault(round(target, 6), []).append(
                (c.per_disk("b0"), c.per_disk("b1"), c.n_disks))
            bar.update(done + 1, force=done + 1 == len(chosen), rho=target)
    finally:
        bar.close()
    rho = np.array(sorted(curves))
    mean, std = {}, {}
    for qi, q in enumerate(QUANTITIES):
        stacks = [np.stack([row[qi] for row in curves[r]]) for r in rho]
        mean[q] = np.stack([s.mean(axis=0) for s in stacks])
        std[q] = np.stack([s.std(axis=0, ddof=1) if s.shape[0] > 1
                           else np.full(s.shape[1], np.nan) for s in stacks])
    count = np.array([len(curves[r]) for r in rho], dtype=np.int64)
    n = np.array([np.mean([row[2] for row in curves[r]]) for r in rho], dtype=np.float64)
    out = SimulatedCurves(source=os.fspath(sim.source), rho=rho,
                          thresholds=sim.thresholds, mean=mean, std=std, count=count, n=n,
                          resolution=sim.resolution, min_hole_area=sim.min_hole_area,
                          rho_c_b0=sim.rho_c_b0, rho_c_z=sim.rho_c_z)
    provenance = {"options": opts.as_dict(), "pipeline": pipeline,
                  "cache": os.fspath(directory), "snapshots": len(chosen),
                  "runs": sorted({os.fspath(r) for r, _, _ in chosen})}
    return out, provenance
