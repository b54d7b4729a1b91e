"""Synthetic photos written to files: PNG (8 or 16 bit) with provenance, from a run file or CSVs.

Outputs in ``out_dir`` (each photo's files land together, all or none:
:func:`forcetopo._atomic.staged_outputs`; ``docs/render.md``):

- ``NAME.png``: grey (one ``fsigma``) or RGB (three); the parameters as JSON in a ``tEXt``
  chunk with keyword ``forcetopo``;
- ``NAME.json``: the same parameters (input, optics, seed, mapping, forcetopo version);
- from a run file, also ``NAME.disks.csv`` (``x,y,r`` [pixels] in ``index_base``) and
  ``NAME.contacts.csv`` (``i,j,fn,ft,angle`` [N, rad]): the truth of the photo, so that it can
  be solved back and compared.

``NAME`` is the input's stem, plus ``-sKKKK`` (snapshot index) for run files. A photo whose
``NAME.json`` already records the same parameters is skipped, so an interrupted render resumes
where it stopped; SIGINT/SIGTERM stop it cleanly between photos.
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ... import defaults
from ..._atomic import staged_outputs, write_text_atomically
from ..._progress import ProgressBar
from ..._signals import catch_signals
from ...errors import InputError, InputTypeError
from .image import Optics, render_photo
from .scene import Scene, read_contacts_csv, write_contacts_csv, write_disks_csv

__all__ = ["BITS", "RenderSummary", "write_photo_png", "render_csv_files", "render_run_file",
           "parse_run_spec"]

#: PNG bit depths.
BITS = defaults.PNG_BITS


@dataclass
class RenderSummary:
    """What a render call did: ``written`` and ``skipped`` (already up to date) photo paths,
    and ``signal`` ("" or the name of the signal that stopped it)."""

    written: list[Path] = field(default_factory=list)
    skipped: list[Path] = field(default_factory=list)
    signal: str = ""


def _png_text_chunk(keyword: str, text: str) -> bytes:
    data = keyword.encode("latin-1") + b"\x00" + text.encode("latin-1", "replace")
    return (struct.pack(">I", len(data)) + b"tEXt" + data
            + struct.pack(">I", zlib.crc32(b"tEXt" + data) & 0xFFFFFFFF))


def write_photo_png(path, image: np.ndarray, *, bits: int = defaults.RENDER_BITS,
                    metadata: dict | None = None):
    """Write an image with values in ``[0, 1]`` as an 8- or 16-bit grey (H, W) or RGB (H, W, 3)
    PNG, atomically, with ``metadata`` as JSON in a ``tEXt`` chunk (keyword ``forcetopo``).
    Grey level ``round(v * (2^bits - 1))``."""
    import cv2

    from ..._atomic import write_bytes_atomically

    if bits not in BITS:
        raise InputError(f"bits must be 8 or 16, got {bits}")
    image = np.asarray(image, dtype=float)
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise InputError(f"a PNG holds a grey (H, W) or RGB (H, W, 3) image, got {image.shape}")
    top = 2 ** bits - 1
    grey = np.rint(np.clip(image, 0.0, 1.0) * top).astype(np.uint8 if bits == 8 else np.uint16)
    if grey.ndim == 3:
        grey = np.ascontiguousarray(grey[:, :, ::-1])  # OpenCV writes BGR
    ok, encoded = cv2.imencode(".png", grey)
    if not ok:  # pragma: no cover - OpenCV refuses nothing of these shapes and types
        raise InputError(f"{path}: OpenCV could not encode the image")
    png = encoded.tobytes()
    text = json.dumps(metadata or {}, sort_keys=True, default=_jsonable)
    png = png[:33] + _png_text_chunk("forcetopo", text) + png[33:]  # after IHDR
    write_bytes_atomically(path, png)
    return Path(path)


def _jsonable(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise InputTypeError(f"{value!r} is not JSON-serializable")


def _noise_seed(seed: int | None, index: int) -> int | None:
    """Independent noise seed of photo ``index`` from the root ``seed``."""
    if seed is None:
        return None
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def _up_to_date(out_dir: Path, name: str, request: dict) -> bool:
    """Whether ``NAME.png`` exists and ``NAME.json`` records the same request."""
    sidecar, png = out_dir / f"{name}.json", out_dir / f"{name}.png"
    if not (sidecar.is_file() and png.is_file()):
        return False
    try:
        old = json.loads(sidecar.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    new = json.loads(json.dumps(request, sort_keys=True, default=_jsonable))
    return isinstance(old, dict) and old.get("request") == new


def _write_photo(out_dir: Path, name: str, scene: Scene, optics: Optics, seed, bits,
                 request: dict, details: dict) -> Path:
    """Render and write ``NAME.png`` and ``NAME.json`` (``request``: the parameters asked
    for, compared on reruns; ``details``: what followed from them)."""
    from ... import __version__

    photo = render_photo(scene, optics, seed=seed)
    meta = {"forcetopo": __version__, "request": request,
            "details": details | {"shape": list(scene.shape), "disks": int(scene.radii.size),
                                  "contacts": len(scene.contacts)}}
    png = write_photo_png(out_dir / f"{name}.png", photo.image, bits=bits, metadata=meta)
    write_text_atomically(out_dir / f"{name}.json",
                          json.dumps(meta, sort_keys=True, indent=1, default=_jsonable) + "\n")
    return png


def _check_out_dir(out_dir) -> Path:
    """``out_dir`` as a Path, created if needed (InputError if it cannot be)."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot use {str(out_dir)!r} as output directory "
                         f"({exc.strerror or exc})") from None
    return out_dir


def render_csv_files(disks_csv, contacts_csv, out_dir, optics: Optics, *, shape=None,
                     index_base: int = defaults.CENTERS_INDEX_BASE, seed: int | None = None,
                     bits: int = defaults.RENDER_BITS, name: str | None = None) -> RenderSummary:
    """Render the photo of a disks CSV (``x,y,r`` [pixels], :func:`forcetopo.photo.read_centers`
    with ``index_base``) and a contacts CSV (:func:`.scene.read_contacts_csv`, forces in N) into
    ``out_dir/NAME.png`` (``NAME`` = the disks file's stem by default) and ``NAME.json``.

    ``shape`` (H, W) defaults to the disks' extent; ``seed`` seeds the noise.
    """
    from ..centers import read_centers

    out_dir = _check_out_dir(out_dir)
    centers, radii = read_centers(disks_csv, index_base=index_base, shape=shape)
    contacts = read_contacts_csv(contacts_csv)
    try:
        contacts.validate(radii.size, source=os.fspath(contacts_csv))
    except InputError as exc:
        raise InputError(f"{exc} ({radii.size} disks in {os.fspath(disks_csv)})") from None
    scene = Scene.build(centers, radii, contacts, shape)
    name = name or Path(disks_csv).stem
    request = {"input": {"disks": os.fspath(disks_csv), "contacts": os.fspath(contacts_csv),
                         "index_base": index_base},
               "optics": optics.as_dict(), "seed": seed, "bits": bits,
               "shape": None if shape is None else list(shape)}
    summary = RenderSummary()
    if _up_to_date(out_dir, name, request):
        summary.skipped.append(out_dir / f"{name}.png")
        return summary
    with staged_outputs(out_dir, "render", prune=False) as stage:  # the photo and its request
        png = _write_photo(stage.path, name, scene, optics, seed, bits, request, {})
    summary.written.append(Path(stage.final(png)))
    return summary


def parse_run_spec(spec: str) -> tuple[str, int | None]:
    """``"FILE.h5"`` -> (path, None: every snapshot); ``"FILE.h5:K"`` -> (path, K)."""
    head, sep, tail = str(spec).rpartition(":")
    if sep and not Path(spec).exists():
        try:
            return head, int(tail)
        except ValueError:
            pass
    return str(spec), None


def render_run_file(spec: str, out_dir, optics_for_scale, *, px_per_diameter: float,
                    diameter_m: float, force_unit: float | None = None,
                    mean_order: float = defaults.RENDER_MEAN_ORDER,
                    tangential: str = defaults.TANGENTIAL, balance: bool = False,
                    seed: int | None = None, bits: int = defaults.RENDER_BITS,
                    index_base: int = defaults.CENTERS_INDEX_BASE,
                    progress: bool | None = None) -> RenderSummary:
    """Render every snapshot of a run file (or snapshot ``K`` of ``FILE.h5:K``) and write the
    truth CSVs next to each photo (module docstring).

    Parameters
    ----------
    spec : str
        ``FILE.h5`` or ``FILE.h5:K`` (negative ``K`` counts from the end).
    out_dir : path
    optics_for_scale : callable
        ``m_per_px -> Optics``: the optics, given the scale the mapping implies
        (``diameter_m / px_per_diameter``).
    px_per_diameter, diameter_m, tangential, balance :
        :func:`.from_snapshot.snapshot_scene`.
    force_unit : float, optional
        Newtons per model force unit; default :func:`.from_snapshot.auto_force_unit` over the
        rendered snapshots with ``mean_order`` (one unit for the whole call).
    seed : int, optional
        Root seed of the noise; photo of snapshot ``K`` uses a seed derived from (seed, K).
    bits, index_base :
        PNG depth; index base of the disks CSV written.
    progress : bool, optional
        Progress bar on stderr (default: if it is a terminal).
    """
    from ...io import read_run_attrs, read_snapshot, snapshot_count
    from .from_snapshot import auto_force_unit, snapshot_scene

    out_dir = _check_out_dir(out_dir)
    path, index = parse_run_spec(spec)
    count = snapshot_count(path)
    config, attrs = read_run_attrs(path)
    initial_walls = attrs.get("initial_wall_positions")  # places the wall disks
    wall_rows = str(config.get("wall_rows") or "rigid")
    if index is None:
        indices = list(range(count))
    else:
        if not -count <= index < count:
            raise InputError(f"{path} holds {count} snapshots; index {index} is out of range")
        indices = [index % count]
    m_per_px = float(diameter_m) / float(px_per_diameter)
    optics = optics_for_scale(m_per_px)
    fsigma = optics.fsigma if optics.channels == 1 else optics.fsigma[0]
    auto = force_unit is None
    if auto:
        snaps = [read_snapshot(path, k) for k in indices]  # one force unit for the whole set
        force_unit = auto_force_unit(snaps, diameter_m=diameter_m, fsigma=fsigma,
                                     mean_order=mean_order)
    stem = Path(path).stem
    summary = RenderSummary()
    bar = ProgressBar(len(indices), enabled=progress)
    with catch_signals() as stop:
        for done, k in enumerate(indices):
            if stop.signal:
                summary.signal = stop.signal
                break
            name = f"{stem}-s{k:04d}"
            request = {
                "input": {"run": os.fspath(path), "snapshot": k, "index_base": index_base},
                "mapping": {"px_per_diameter": float(px_per_diameter),
                            "diameter_m": float(diameter_m),
                            "force_unit_N": "auto" if auto else float(force_unit),
                            "mean_order": float(mean_order) if auto else None,
                            "tangential": tangential, "balance": bool(balance)},
                "optics": optics.as_dict(), "seed": _noise_seed(seed, k), "root_seed": seed,
                "bits": bits, "selection": "all" if index is None else "this",
            }
            truth = (out_dir / f"{name}.disks.csv", out_dir / f"{name}.contacts.csv")
            if _up_to_date(out_dir, name, request) and all(p.is_file() for p in truth):
                summary.skipped.append(out_dir / f"{name}.png")
                bar.update(done + 1, snapshot=k)
                continue
            mapped = snapshot_scene(read_snapshot(path, k), force_unit=force_unit,
                                    px_per_diameter=px_per_diameter, diameter_m=diameter_m,
                                    tangential=tangential, balance=balance,
                                    initial_walls=initial_walls, wall_rows=wall_rows)
            scene = mapped.scene
            # the photo, its CSVs and its request land together (a photo without its CSVs
            # would be unsolvable, a request beside another run's CSVs wrongly up to date)
            with staged_outputs(out_dir, "render", prune=False) as stage:
                write_disks_csv(stage.path / truth[0].name, scene.centers, scene.radii,
                                index_base=index_base)
                write_contacts_csv(stage.path / truth[1].name, scene.centers, scene.contacts)
                png = _write_photo(stage.path, name, scene, optics, _noise_seed(seed, k),
                                   bits, request, mapped.provenance())
            summary.written.append(Path(stage.final(png)))
            bar.update(done + 1, snapshot=k)
    bar.close()
    return summary
