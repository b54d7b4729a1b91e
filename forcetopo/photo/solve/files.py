"""Files of a solved photo: contacts and disks CSVs, residual images and a forcetopo run file
of one snapshot, all written atomically (``docs/solve.md``).

The run file (``docs/file-format.md``) makes a solved photo look like a simulated snapshot to
``forcetopo analyze``, the measures and ``compare``: lengths in units of the mean disk
diameter ``d_ave`` (in pixels: root attribute ``pixels_per_d_ave``), ``y`` up (the photo's
row 0 at the top is the largest ``y``), forces in newtons; boundary contacts become wall
contacts (``-1`` left, ``-2`` right, ``-3`` bottom, ``-4`` top, by the direction of the
contact); ``rho`` is the disks' area over that of their bounding box.
"""

from __future__ import annotations

import io
import json
import math
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..._atomic import write_text_atomically
from .packing_fit import ForceSolution

__all__ = [
    "CONTACT_COLUMNS",
    "DISK_COLUMNS",
    "write_solution_contacts",
    "write_solution_disks",
    "solution_snapshot",
    "write_solution_run",
    "write_residual_images",
    "residual_colour_bar",
    "RESIDUAL_RANGE",
]

#: Columns of ``contacts.csv`` (the render's conventions plus standard errors).
CONTACT_COLUMNS = ("i", "j", "angle", "fn", "ft", "fn_err", "ft_err")
#: Columns of ``disks.csv``.
DISK_COLUMNS = ("disk", "x", "y", "r", "z", "force_sum", "imbalance", "r2", "rms", "gain",
                "offset", "flags")


def _num(value: float) -> str:
    value = float(value)
    return "" if not math.isfinite(value) else repr(value)


def write_solution_contacts(path: str | os.PathLike, solution: ForceSolution) -> Path:
    """``i,j,angle,fn,ft,fn_err,ft_err``: 0-based disk rows (``j = -1`` boundary), angle
    [rad] from the centre of ``i`` (image coordinates), forces and errors [N] (an empty
    error: undetermined). Readable by :func:`forcetopo.photo.render.scene.read_contacts_csv`."""
    c = solution.contacts
    out = io.StringIO()
    out.write(",".join(CONTACT_COLUMNS) + "\n")
    for k in range(c.m):
        out.write(f"{int(c.i[k])},{int(c.j[k])},{_num(c.angle[k])},{_num(solution.fn[k])},"
                  f"{_num(solution.ft[k])},{_num(solution.fn_err[k])},"
                  f"{_num(solution.ft_err[k])}\n")
    return write_text_atomically(path, out.getvalue())


def write_solution_disks(path: str | os.PathLike, solution: ForceSolution, centers, radii, *,
                         index_base: int = 1) -> Path:
    """One row per disk: ``x, y, r`` [pixels, x = column, in ``index_base``], contacts ``z``,
    ``force_sum`` [N], ``imbalance`` (``|sum F| / sum |F|``), fit ``r2`` and ``rms``, the
    intensity model's ``gain`` and ``offset``, and ``flags`` (``z0``, ``z1``, ``failed``,
    ``nonconverged``, ``stopped``; ``;``-separated)."""
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    s = solution
    out = io.StringIO()
    out.write(",".join(DISK_COLUMNS) + "\n")
    for k in range(radii.size):
        out.write(f"{k},{_num(centers[k, 1] + index_base)},{_num(centers[k, 0] + index_base)},"
                  f"{_num(radii[k])},{int(s.z[k])},{_num(s.force_sum[k])},"
                  f"{_num(s.imbalance[k])},{_num(s.r2[k])},{_num(s.rms[k])},"
                  f"{_num(s.gain[k])},{_num(s.offset[k])},{s.flags[k]}\n")
    return write_text_atomically(path, out.getvalue())


def _wall_id(angle: float) -> int:
    """Wall index of a boundary contact at image direction ``angle`` (y down)."""
    c, s = math.cos(angle), math.sin(angle)
    if abs(c) >= abs(s):
        return -1 if c < 0 else -2
    return -3 if s > 0 else -4


def solution_snapshot(solution: ForceSolution, centers, radii, shape: tuple[int, int]):
    """The solved photo as a :class:`forcetopo.io.Snapshot` (module docstring for units).

    Returns
    -------
    snapshot : Snapshot
    pixels_per_d_ave : float
    """
    from ...io import Snapshot

    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    d = 2.0 * float(np.mean(radii))
    height = int(shape[0])
    positions = np.column_stack([centers[:, 1] / d, (height - 1 - centers[:, 0]) / d])
    r = radii / d
    c = solution.contacts
    second = np.array([j if j >= 0 else _wall_id(a) for j, a in zip(c.j, c.angle)],
                      dtype=np.int64)
    contacts = np.column_stack([c.i, second]).astype(np.int64).reshape(-1, 2)
    force = np.zeros(radii.size)
    np.add.at(force, c.i, np.abs(solution.fn))
    pair = c.j >= 0
    np.add.at(force, c.j[pair], np.abs(solution.fn[pair]))
    lo = (positions - r[:, None]).min(axis=0)
    hi = (positions + r[:, None]).max(axis=0)
    rho = float(np.sum(math.pi * r * r) / np.prod(hi - lo))
    n = radii.size
    snap = Snapshot(
        rho=rho, step=0, time=0.0, positions=positions, radii=r,
        velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n), force=force,
        force_instant=force.copy(), contacts=contacts,
        contact_normal_force=np.asarray(solution.fn, dtype=float),
        contact_tangential_force=np.abs(np.asarray(solution.ft, dtype=float)),
        wall_positions=np.full(4, np.nan), exposure_steps=0, kind="",
    )
    return snap, d


def write_solution_run(path: str | os.PathLike, solution: ForceSolution, centers, radii,
                       shape: tuple[int, int], *, source: str = "",
                       status: str = "complete",
                       provenance: Mapping[str, Any] | None = None) -> Path:
    """Write a forcetopo run file (``docs/file-format.md``) holding the solved photo as one
    snapshot; ``config`` records the solve's parameters and ``source``, the root attributes
    ``pixels_per_d_ave``, ``status`` and ``init = "photo:SOURCE"``. Atomic."""
    from ...io import create_run_file, update_run_file

    snap, d = solution_snapshot(solution, centers, radii, shape)
    config = {"source": str(source), "kind": "solved-photo", "n": int(snap.n),
              "force_unit": "N", "length_unit": "d_ave", "pixels_per_d_ave": d,
              **{k: v for k, v in solution.params.items()}, **dict(provenance or {})}
    config = json.loads(json.dumps(config, default=float))
    from ..._atomic import atomic_path

    path = Path(path)
    with atomic_path(path) as tmp:
        create_run_file(tmp, config=config, attrs={
            "status": status, "status_message": "", "init": f"photo:{source}",
            "walls": "none", "initial_wall_positions": np.full(4, np.nan),
            "rho_start": snap.rho, "disk_area": float(np.sum(math.pi * snap.radii ** 2)),
            "end_step": 0, "pixels_per_d_ave": d})
        update_run_file(tmp, snapshot=snap)
    return path


#: Range of the residual PNG's colour map (photo minus model, intensity in [0, 1]); beyond it
#: the colours saturate.
RESIDUAL_RANGE = 0.5
#: The residual PNG's colour map (diverging: red, the photo brighter than the model).
RESIDUAL_CMAP = "RdBu_r"
#: The colour of the pixels outside the fitted disks (RGB in [0, 1]).
_OUTSIDE = (0.5, 0.5, 0.5)


def residual_colour_bar(height: int, *, vmax: float = RESIDUAL_RANGE,
                        cmap: str = RESIDUAL_CMAP) -> np.ndarray:
    """The residual PNG's colour bar as an RGB image, ``height`` pixels tall.

    A vertical bar of ``cmap`` over ``-vmax .. vmax`` with ticks, labelled "photo − model"
    (intensity, the photo's scale ``[0, 1]``), arrows at both ends (values beyond ``vmax``
    saturate), and a grey swatch for the pixels outside the disks. Its text scales with
    ``height`` (at least 240 pixels are drawn; crop or pad to the image it is joined to).

    Returns
    -------
    (max(height, 240), W) uint8 ndarray, RGB
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    from matplotlib.figure import Figure

    h = max(int(height), 240)
    font = float(np.clip(h / 45.0, 7.0, 28.0))
    width = int(round(12.0 * font))
    dpi = 100.0
    fig = Figure(figsize=(width / dpi, h / dpi), dpi=dpi, facecolor="white")
    FigureCanvasAgg(fig)
    pad = 2.2 * font / h
    cax = fig.add_axes((0.1, 3.5 * pad, 0.15, 1.0 - 5.0 * pad))
    bar = fig.colorbar(ScalarMappable(Normalize(-vmax, vmax), cmap), cax=cax, extend="both")
    bar.set_ticks(np.linspace(-vmax, vmax, 5))
    bar.ax.tick_params(labelsize=font)
    bar.set_label("photo − model [intensity 0..1]", fontsize=font)
    sw = fig.add_axes((0.1, 0.6 * pad, 0.15, 1.4 * pad))
    sw.set_facecolor(_OUTSIDE)
    sw.set_xticks([])
    sw.set_yticks([])
    fig.text(0.3, 1.3 * pad, "outside disks", fontsize=0.8 * font, va="center")
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    return np.ascontiguousarray(rgba[:, :, :3])


#: Pixels coloured at a time by :func:`write_residual_images`.
_COLOUR_BLOCK = 1 << 18


def write_residual_images(directory: str | os.PathLike, image, model, *,
                          metadata: Mapping[str, Any] | None = None) -> list[Path]:
    """``residual.tiff`` (float32: photo minus model inside the disks, 0 outside) and
    ``residual.png`` (the same in a diverging colour map, ``-0.5 .. 0.5``, grey outside the
    disks, the photo's pixels one for one, with the colour bar of
    :func:`residual_colour_bar` on the right; a photo shorter than the bar is padded white
    below), atomic."""
    import cv2
    import matplotlib

    from ..._atomic import write_bytes_atomically
    from ...raster import write_tiff_float

    directory = Path(directory)
    resid = np.where(np.isfinite(model), np.asarray(image, dtype=float) - model, 0.0)
    tiff = directory / "residual.tiff"
    write_tiff_float(tiff, resid, metadata={"what": "photo - model", **dict(metadata or {})})
    v = RESIDUAL_RANGE
    cmap = matplotlib.colormaps[RESIDUAL_CMAP]
    rgb = np.empty(resid.shape + (3,), dtype=np.uint8)
    rows = max(1, _COLOUR_BLOCK // max(1, resid.shape[1]))
    for r0 in range(0, resid.shape[0], rows):   # a block of rows at a time: no whole-photo
        block = slice(r0, r0 + rows)            # float RGBA (8 bytes x 4 a pixel)
        rgba = cmap((np.clip(resid[block], -v, v) + v) / (2 * v))
        rgba[~np.isfinite(model[block])] = (*_OUTSIDE, 1.0)
        rgb[block] = (rgba[:, :, :3] * 255).round().astype(np.uint8)
    bar = residual_colour_bar(rgb.shape[0])
    height = bar.shape[0]
    canvas = np.full((height, rgb.shape[1] + bar.shape[1], 3), 255, dtype=np.uint8)
    canvas[:rgb.shape[0], :rgb.shape[1]] = rgb
    canvas[:, rgb.shape[1]:] = bar
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(canvas[:, :, ::-1]))
    png = directory / "residual.png"
    write_bytes_atomically(png, buf.tobytes())
    return [tiff, png]
