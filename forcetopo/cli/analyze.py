"""``forcetopo analyze``: Betti numbers B0 and B1 of force images at every threshold.

Inputs are photos (PNG, JPEG, TIFF: a force proxy is computed, see ``--mode``) or simulation
run files (HDF5: every snapshot is painted as a force image ``F/<F>``). Outputs, all written
atomically into ``--out``: ``betti.csv`` (tidy: one row per file, snapshot and threshold),
``disks.csv`` (``--mode g2-disks``: one row per disk per photo), ``plots/<name>.png`` (B0 and
B1 against the threshold, one per input) and ``overlay.png`` (all inputs). A file that cannot
be analysed gets one ``Error: FILE: ...`` line on stderr, the others are still analysed, and
the exit code is 2. See ``docs/analyze.md``.
"""

from __future__ import annotations

import math
import os
import sys
import warnings

from ._photo_flags import (  # noqa: F401 - CHANNELS, FIELDS, DEFAULT_G2_* are also analyze's
    CHANNELS,
    DEFAULT_G2_BLUR,
    DEFAULT_G2_CLIP,
    FIELDS,
    add_photo_disk_flags,
    check_out_dir,
    check_photo_disk_flags,
    out_write_error,
    parse_radius_range,
)

DEFAULT_THRESHOLDS = "0:3:0.05"
MODES = ("intensity", "g2", "g2-disks")
CSV_COLUMNS = (
    "file", "kind", "mode", "snapshot", "rho", "threshold", "b0", "b1", "b1_raw",
    "foreground_pixels", "normalize", "normalization", "min_hole_area", "n_disks",
    "resolution",
)
DISK_COLUMNS = ("file", "disk", "x", "y", "r", "g2", "f_bar")
_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def add_parser(subparsers, parents=()):
    """Declare ``forcetopo analyze`` and its options."""
    p = subparsers.add_parser(
        "analyze",
        parents=list(parents),
        help="Betti numbers B0, B1 of force images (photos or simulation HDF5) vs threshold",
        description=(
            "Compute B0 (connected components) and B1 (holes) of the force image of every "
            "input at every threshold (foreground = value > threshold, 8-connected). Photos: "
            "PNG, JPEG or TIFF, 8- or 16-bit, grey or colour. Simulation run files (.h5): "
            "every snapshot, keyed by its packing fraction rho."
        ),
        epilog="Example: forcetopo analyze images/*.png --mode g2-disks --centers "
               "'particles/{stem}_centers.txt' --channel green --out results/",
    )
    p.add_argument("inputs", nargs="+", metavar="FILE", help="photos and/or HDF5 run files")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="output directory (created if needed; default: %(default)s)")
    p.add_argument("--thresholds", default=DEFAULT_THRESHOLDS, metavar="SPEC",
                   help="START:STOP:STEP (STOP included) or a comma list, in units of the "
                        "normalized force F/<F> (default: %(default)s)")
    p.add_argument("--mode", choices=MODES, default="g2",
                   help="force proxy for photos: raw intensity, squared gradient G^2, or G^2 "
                        "averaged per disk and painted like a simulation (default: %(default)s)")
    p.add_argument("--normalize", choices=("mean", "none"), default="mean",
                   help="divide by the mean over particle pixels / disks (default: "
                        "%(default)s) or not")
    add_photo_disk_flags(p)
    p.add_argument("--resolution", type=float, default=10.0, metavar="R",
                   help="simulation files: pixels per mean diameter d_ave (default: "
                        "%(default)s)")
    p.add_argument("--include-walls", action="store_true",
                   help="simulation files: also paint the wall disks")
    p.add_argument("--min-hole-area", type=int, default=None, metavar="PIXELS",
                   help="holes smaller than this are left out of b1 (b1_raw counts all). "
                        "Default for painted images (simulations, g2-disks): "
                        "ceil(0.05 * D**2) with D pixels per disk diameter (5 at D = 10), "
                        "which drops the pores between three touching disks; for intensity "
                        "and g2: forcetopo.homology.DEFAULT_MIN_HOLE_AREA")
    p.add_argument("--max-pixels", type=float, default=50e6, metavar="N",
                   help="refuse images larger than this many pixels (default: %(default).0f; "
                        "analysis peaks at about 45 bytes per pixel)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV only")
    p.add_argument("--save-images", action="store_true",
                   help="also write each force image to DIR/images/: NAME.png (16-bit, value "
                        "= grey * scale, scale and geometry in its 'forcetopo' text chunk) "
                        "and NAME-color.png (colour map with a colour bar, like the paper's "
                        "Fig. 1); simulation files get one pair per snapshot")
    return p


# ----------------------------------------------------------------------------- options


def parse_thresholds(spec: str):
    """``START:STOP:STEP`` (STOP included when it falls on the grid) or ``a,b,c`` (sorted,
    repeats dropped)."""
    import numpy as np

    from ..errors import InputError

    text = str(spec).strip()
    hint = "use START:STOP:STEP (e.g. 0:3:0.05) or a comma list (e.g. 0.5,1,1.5)"
    try:
        parts = [float(v) for v in text.split(":" if ":" in text else ",")]
    except ValueError:
        raise InputError(f"--thresholds {spec!r} is not valid; {hint}") from None
    if not all(math.isfinite(v) for v in parts):
        raise InputError(f"--thresholds {spec!r}: thresholds must be finite; {hint}")
    if ":" in text:
        if len(parts) != 3:
            raise InputError(f"--thresholds {spec!r}: expected 3 numbers START:STOP:STEP; "
                             f"{hint}")
        start, stop, step = parts
        if step <= 0 or stop < start:
            raise InputError(f"--thresholds {spec!r}: need STEP > 0 and STOP >= START; {hint}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > 100_000:
            raise InputError(f"--thresholds {spec!r}: {count} thresholds is too many "
                             "(at most 100000)")
        values = start + step * np.arange(count)
    else:
        values = np.unique(parts)  # sorted: the CSV rows and the plotted curves in order
    return np.round(values, 12)


def _check_options(args):
    from ..errors import InputError

    if not (math.isfinite(args.resolution) and args.resolution > 0):
        raise InputError(f"--resolution must be > 0 pixels per d_ave, got {args.resolution}")
    if args.min_hole_area is not None and args.min_hole_area < 0:
        raise InputError(f"--min-hole-area must be >= 0 pixels, got {args.min_hole_area}")
    check_photo_disk_flags(args)
    check_out_dir(args.out)


# ----------------------------------------------------------------------------- per file


def _file_kind(path):
    """``"hdf5"``, ``"image"``, or raise InputError/FormatError naming the file."""
    from ..errors import FormatError, InputError
    from ..raster.photo import _format_of

    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, not a file; give the files in it "
                         "(e.g. DIR/*.png)")
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file; check the path")
    with open(path, "rb") as f:
        head = f.read(16)
    if not head:
        raise FormatError(f"{path}: empty file (0 bytes); copy it again")
    if head.startswith(_HDF5_SIGNATURE):
        return "hdf5"
    if _format_of(head) is not None:  # the photo signatures forcetopo.raster reads
        return "image"
    raise FormatError(f"{path}: unsupported file (expected a PNG, JPEG or TIFF photo or a "
                      "forcetopo HDF5 run file)")


def _error_text(path, exc):
    """``FILE: reason`` on one line, whether or not the message already names the file."""
    text = " ".join(str(exc).split())
    for named in (f"{path}: ", f"{path!r} ", f"'{path}' "):
        if text.startswith(named):
            return f"{path}: {text[len(named):]}"
    return text if path in text else f"{path}: {text}"


def _auto_hole_area(args, pixels_per_diameter):
    """``--min-hole-area``, or by default :func:`forcetopo.homology.min_hole_area_for` of the
    painted image's pixels per disk diameter (the homology default when there is none)."""
    from ..homology import DEFAULT_MIN_HOLE_AREA, min_hole_area_for

    if args.min_hole_area is not None:
        return int(args.min_hole_area)
    if pixels_per_diameter is None:
        return int(DEFAULT_MIN_HOLE_AREA)
    return int(min_hole_area_for(pixels_per_diameter))


def _rows(path, kind, mode, snapshot, rho, curve, normalize, normalization, n_disks,
          resolution):
    """The CSV rows of one curve, made when written (a dict per row for every snapshot and
    threshold held at once would take ~1 kB a row: 0.87 GB for 855 000 rows)."""
    for k in range(len(curve.thresholds)):
        yield {
            "file": path, "kind": kind, "mode": mode, "snapshot": snapshot, "rho": rho,
            "threshold": float(curve.thresholds[k]), "b0": int(curve.b0[k]),
            "b1": int(curve.b1[k]), "b1_raw": int(curve.b1_raw[k]),
            "foreground_pixels": int(curve.foreground[k]), "normalize": normalize,
            "normalization": normalization, "min_hole_area": int(curve.min_hole_area),
            "n_disks": n_disks, "resolution": resolution,
        }


def _analyze_photo(path, args, thresholds):
    import numpy as np

    from ..errors import InputError
    from ..homology import betti_curve
    from ..raster import (
        detect_disks,
        photo_force_image,
        read_centers,
        read_image,
        select_channel,
    )

    raw = read_image(path, max_pixels=int(args.max_pixels))
    intensity = select_channel(raw, args.channel)
    detect = (select_channel(raw, args.detect_channel)
              if args.radius_range and args.detect_channel else intensity)
    del raw  # the decoded photo is not needed any more (memory: see docs/analyze.md)
    centers = radii = None
    if args.centers:
        stem = os.path.splitext(os.path.basename(path))[0]
        centers, radii = read_centers(args.centers.replace("{stem}", stem),
                                      index_base=args.centers_index_base,
                                      shape=intensity.shape)
    elif args.radius_range:
        centers, radii = detect_disks(detect,
                                      radius_range=parse_radius_range(args.radius_range),
                                      sensitivity=args.sensitivity)
        if radii.size == 0:
            raise InputError(f"{path}: no disks detected; widen --radius-range, raise "
                             "--sensitivity or give --centers")
    elif args.mode == "g2-disks":
        raise InputError(f"{path}: --mode g2-disks needs disks: give --centers CSV or "
                         "--radius-range MIN:MAX for Hough detection")
    del detect
    pfi = photo_force_image(intensity, mode=args.mode, centers=centers, radii=radii,
                            normalize=args.normalize,
                            contact_tolerance=args.contact_tolerance,
                            statistic=args.statistic, blur=args.g2_blur,
                            clip=args.g2_clip, field=args.field)
    diameter = 2.0 * float(np.mean(radii)) if (args.mode == "g2-disks") else None
    curve = betti_curve(pfi.image, thresholds, min_hole_area=_auto_hole_area(args, diameter))
    n_disks = int(radii.size) if radii is not None else ""
    if args.save_images:
        _save_image(args, path, "", pfi.image, pfi.mask, None,
                    {"source": path, "mode": args.mode, "channel": args.channel,
                     "normalize": args.normalize, "normalization": pfi.normalization,
                     "units": "pixels"})
    if args.mode == "g2-disks":
        args._disk_rows.append((path, pfi.centers, pfi.radii, pfi.raw_disk_values,
                                pfi.disk_values))
    groups = [(path, "image", args.mode, "", "", curve, args.normalize, pfi.normalization,
               n_disks, "")]
    return groups, [("", curve, n_disks)]


def _analyze_run(path, args, thresholds):
    from ..errors import FormatError
    from ..homology import betti_curve
    from ..io import iter_snapshots
    from ..raster import snapshot_image

    groups, curves = [], []
    min_hole_area = _auto_hole_area(args, args.resolution)
    for index, snap in enumerate(iter_snapshots(path)):
        fi = snapshot_image(snap, resolution=args.resolution, normalize=args.normalize,
                            include_walls=args.include_walls,
                            max_pixels=int(args.max_pixels))
        curve = betti_curve(fi.image, thresholds, min_hole_area=min_hole_area)
        if args.save_images:
            _save_image(args, path, f"-s{index:05d}", fi.image, fi.mask, fi.extent,
                        {"source": path, "snapshot": index, "rho": float(snap.rho),
                         "resolution": fi.resolution, "origin": list(fi.origin),
                         "normalize": args.normalize, "normalization": fi.normalization,
                         "units": "d_ave; row 0 is the largest y"},
                        title=fr"{os.path.basename(path)}, $\rho$ = {snap.rho:.4f}")
        groups.append((path, "simulation", "force", index, float(snap.rho), curve,
                       args.normalize, fi.normalization, snap.n, args.resolution))
        curves.append((float(snap.rho), curve, snap.n))
    if not curves:
        raise FormatError(f"{path}: the run file holds no snapshots")
    return groups, curves


# ----------------------------------------------------------------------------- output


def _quantity(args, kind):
    """Axis label of the analysed value: ``F/<F>`` for run files, the photo proxy otherwise."""
    if kind == "simulation":
        if args.normalize == "mean":
            return r"$\bar F = F/\langle F\rangle$"
        return r"$F$ [$m\,d_{ave}/\tau_c^2$]"
    if args.mode == "intensity":
        return r"$I/\langle I\rangle$" if args.normalize == "mean" else r"intensity $I$ (0-1)"
    if args.normalize == "mean":
        return r"$G^2/\langle G^2\rangle$"
    if args.mode == "g2-disks" and args.statistic == "sum":
        return r"$\sum_{disk} G^2$ [intensity$^2$]"
    return r"$G^2$ [intensity$^2$/pixel$^2$]"


def _save_image(args, path, suffix, image, mask, extent, metadata, title=None):
    import numpy as np

    from ..raster import render_force_image, write_png16

    directory = os.path.join(args.out, "images")
    os.makedirs(directory, exist_ok=True)
    name = args._image_names[path] + suffix
    write_png16(os.path.join(directory, name + ".png"), image, metadata=metadata)
    kind = "image" if extent is None else "simulation"
    vmax = None
    if kind == "image" and args.mode != "g2-disks" and mask.any():
        # pixel proxies have rare huge values (rims, noise): scale the colours to the 99.5th
        # percentile of the particle pixels
        vmax = float(np.percentile(image[mask], 99.5)) or None
    render_force_image(image, mask=mask, extent=extent, title=title or os.path.basename(path),
                       label=_quantity(args, kind), vmax=vmax,
                       path=os.path.join(directory, name + "-color.png"))


class _Progress:
    """A progress bar over files on stderr (one line per file when stderr is not a TTY)."""

    def __init__(self, total, stream=None):
        self.total = total
        self.stream = stream or sys.stderr
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.done = 0
        self._open = False

    def step(self, name):
        self.done += 1
        width = 24
        filled = int(round(width * self.done / self.total))
        bar = "#" * filled + "-" * (width - filled)
        text = f"analyze [{bar}] {self.done}/{self.total} {os.path.basename(name)}"
        if self.tty:
            self.stream.write("\r\x1b[K" + text)
            self._open = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def message(self, text):
        self.close()
        self.stream.write(text + "\n")
        self.stream.flush()

    def close(self):
        if self._open:
            self.stream.write("\n")
            self._open = False


def _write_csv(path, rows):
    """Stream ``rows`` (dicts) into ``path``, atomically."""
    import csv

    from ..raster import atomic_write

    with atomic_write(path, "w") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for row in rows:
            for key in ("rho", "normalization"):
                if isinstance(row[key], float):
                    row[key] = repr(row[key])
            writer.writerow(row)


def _write_disks_csv(path, photos, index_base):
    """``disks.csv``: one row per disk per photo, ``file, disk, x, y, r, g2, f_bar``, with
    ``x`` = column and ``y`` = row in pixels in the ``--centers-index-base`` convention (so
    the file can be given back as ``--centers``), ``disk`` 0-based in the order of the
    centres file or of the Hough detection, ``g2`` the per-disk G^2 before normalization
    and ``f_bar`` the value painted (``g2`` divided as the force image is). Atomic."""
    import csv

    from ..raster import atomic_write

    count = 0
    with atomic_write(path, "w") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(DISK_COLUMNS)
        for name, centers, radii, raw, values in photos:
            for k in range(radii.shape[0]):
                writer.writerow([name, k, repr(float(centers[k, 1]) + index_base),
                                 repr(float(centers[k, 0]) + index_base),
                                 repr(float(radii[k])), repr(float(raw[k])),
                                 repr(float(values[k]))])
                count += 1
    return count


def _plot_names(paths):
    names, seen = {}, {}
    for path in paths:
        stem = os.path.splitext(os.path.basename(path))[0] or "input"
        count = seen.get(stem, 0) + 1
        seen[stem] = count
        names[path] = stem if count == 1 else f"{stem}-{count}"
    return names


def _save(fig, path):
    from ..raster import atomic_write

    with atomic_write(path) as f:
        fig.savefig(f, format="png", dpi=120)


def _plot_file(path, kind, curves, out_path, quantity):
    import matplotlib
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax0, ax1 = fig.subplots(1, 2, sharex=True)
    if kind == "simulation":
        rhos = [c[0] for c in curves]
        lo, hi = min(rhos), max(rhos)
        cmap = matplotlib.colormaps["viridis"]
        norm = matplotlib.colors.Normalize(lo, hi if hi > lo else lo + 1e-9)
        for rho, curve, n in curves:
            colour = cmap(norm(rho))
            ax0.plot(curve.thresholds, curve.b0 / max(n, 1), color=colour, lw=1)
            ax1.plot(curve.thresholds, curve.b1 / max(n, 1), color=colour, lw=1)
        ax0.set_ylabel("$B_0/N$")
        ax1.set_ylabel("$B_1/N$")
        fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax1,
                     label=r"$\rho$")
    else:
        (_, curve, _), = curves
        ax0.plot(curve.thresholds, curve.b0, "-", color="C0")
        ax1.plot(curve.thresholds, curve.b1, "-", color="C1",
                 label=f"holes >= {curve.min_hole_area} px")
        ax1.plot(curve.thresholds, curve.b1_raw, ":", color="C1", label="all holes")
        ax1.legend(fontsize="small")
        ax0.set_ylabel("$B_0$")
        ax1.set_ylabel("$B_1$")
        for ax in (ax0, ax1):
            ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    for ax in (ax0, ax1):
        ax.set_xlabel(f"threshold on {quantity}")
    fig.suptitle(os.path.basename(path), fontsize="medium")
    _save(fig, out_path)


def _plot_overlay(results, out_path, quantities):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.ticker import MaxNLocator
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    ax0, ax1 = fig.subplots(1, 2, sharex=True)
    for path, kind, curves in results:
        label = os.path.basename(path)
        if kind == "simulation":
            rho, curve, _ = max(curves, key=lambda c: c[0])
            label += f" (rho={rho:.3f})"
        else:
            _, curve, _ = curves[0]
        line, = ax0.plot(curve.thresholds, curve.b0, lw=1, label=label)
        ax1.plot(curve.thresholds, curve.b1, lw=1, color=line.get_color())
    ax0.set_ylabel("$B_0$")
    ax1.set_ylabel("$B_1$")
    quantity = (f"threshold on {quantities[0]}" if len(set(quantities)) == 1
                else r"threshold (on $\bar F$ for run files, on the proxy for photos)")
    for ax in (ax0, ax1):
        ax.set_xlabel(quantity)
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.suptitle("all inputs", fontsize="medium")
    if len(results) <= 12:
        ax0.legend(fontsize="x-small")
    _save(fig, out_path)


# ----------------------------------------------------------------------------- command


def run(args) -> int:
    """Analyse every input; return 0, or 2 if some file failed."""
    from ..errors import ForcetopoError

    thresholds = parse_thresholds(args.thresholds)
    _check_options(args)
    if args.radius_range:
        parse_radius_range(args.radius_range)
    inputs = list(dict.fromkeys(args.inputs))
    args._image_names = _plot_names(inputs)
    args._disk_rows = []
    progress = _Progress(len(inputs))
    groups, results, failed = [], [], []
    for path in inputs:
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                kind = _file_kind(path)
                if kind == "hdf5":
                    file_groups, curves = _analyze_run(path, args, thresholds)
                else:
                    file_groups, curves = _analyze_photo(path, args, thresholds)
            for message in dict.fromkeys(str(w.message) for w in caught):
                progress.message(f"Warning: {path}: {message}")
            results.append((path, "simulation" if kind == "hdf5" else "image", curves))
            groups.extend(file_groups)
        except (ForcetopoError, ValueError, OSError) as exc:
            if args.debug:
                raise
            failed.append(path)
            progress.message(f"Error: {_error_text(path, exc)}")
        except Exception as exc:  # noqa: BLE001 - one bad file must not stop the others
            if args.debug:
                raise
            failed.append(path)
            text = " ".join(str(exc).split())
            progress.message(f"Error: {path}: {type(exc).__name__}: {text}")
        progress.step(path)
    progress.close()
    if results:
        try:
            _write_results(args, groups, results)
        except OSError as exc:
            if args.debug:
                raise
            raise out_write_error(args.out, exc) from None
    if failed:
        print(f"Error: {len(failed)} of {len(inputs)} input(s) failed", file=sys.stderr)
        return 2
    return 0


def _write_results(args, groups, results):
    """Write ``betti.csv`` (the rows of every ``_rows`` argument tuple in ``groups``), the
    per-input plots and the overlay into ``args.out``."""
    os.makedirs(args.out, exist_ok=True)
    csv_path = os.path.join(args.out, "betti.csv")
    _write_csv(csv_path, (row for group in groups for row in _rows(*group)))
    count = sum(len(group[5].thresholds) for group in groups)
    print(f"wrote {csv_path} ({count} rows, {len(results)} input(s))")
    if getattr(args, "_disk_rows", None):
        disks_path = os.path.join(args.out, "disks.csv")
        n_disks = _write_disks_csv(disks_path, args._disk_rows, args.centers_index_base)
        print(f"wrote {disks_path} ({n_disks} disks, {len(args._disk_rows)} photo(s))")
    if not args.no_plots:
        plot_dir = os.path.join(args.out, "plots")
        os.makedirs(plot_dir, exist_ok=True)
        names = args._image_names
        for path, kind, curves in results:
            _plot_file(path, kind, curves, os.path.join(plot_dir, names[path] + ".png"),
                       _quantity(args, kind))
        overlay = os.path.join(args.out, "overlay.png")
        _plot_overlay(results, overlay, [_quantity(args, kind) for _, kind, _ in results])
        print(f"wrote {plot_dir}/ ({len(results)} plot(s)) and {overlay}")


__all__ = ["add_parser", "run", "parse_thresholds"]
