"""``forcetopo compare``: simulated against photoelastic Betti curves.

For each photo, the per-disk ``G²`` force image (``--mode g2-disks``, ``F̄ = G²/<G²>``) is
repainted at the ensemble's resolution and its ``B0/N`` and ``B1/N`` are compared on the
ensemble's ``F̄`` thresholds with the ensemble means at every ρ target; the ρ of smallest
distance is reported with its range within the simulated spread. Outputs in ``--out``, each
written atomically: ``compare.csv``, ``compare-distances.csv``, ``compare-curves.csv`` and
``plots/PHOTO.png``. See ``docs/compare.md``.
"""

from __future__ import annotations

import math
import os
import sys
import warnings

from ._photo_flags import (
    add_photo_disk_flags,
    check_out_dir,
    check_photo_disk_flags,
    out_write_error,
    parse_radius_range,
)

MODES = ("g2-disks",)


def add_parser(subparsers, parents=()):
    """Declare ``forcetopo compare`` and its options."""
    p = subparsers.add_parser(
        "compare",
        parents=list(parents),
        help="compare photos' Betti curves with an ensemble's and find the closest rho",
        description=(
            "Put the Betti curves B0/N and B1/N of photoelastic photos (per-disk G^2, "
            "normalized by its mean) and of an ensemble's simulated packings (F/<F>) on the "
            "same threshold axis, and report for each photo the packing fraction rho whose "
            "curves are closest (root-mean-square distance over the thresholds)."
        ),
        epilog="Example: forcetopo compare runs/poly-static/ Step09-0001.jpg --channel green "
               "--centers '{stem}_centers.txt' --out compare/",
    )
    p.add_argument("ensemble", metavar="ENSEMBLE_DIR",
                   help="ensemble directory with summary.h5 (forcetopo ensemble --out DIR)")
    p.add_argument("photos", nargs="+", metavar="PHOTO", help="PNG, JPEG or TIFF photos")
    p.add_argument("--mode", choices=MODES, default="g2-disks",
                   help="photo force proxy: per-disk G^2 (default: %(default)s)")
    p.add_argument("--out", default="compare", metavar="DIR",
                   help="output directory (created if needed; default: %(default)s)")
    p.add_argument("--quantity", default="b0,b1", metavar="Q[,Q]",
                   help="curves in the distance: b0, b1 or b0,b1 (default: %(default)s)")
    p.add_argument("--fbar-max", type=float, default=3.0, metavar="F",
                   help="compare thresholds 0 <= F/<F> <= F (default: %(default)s)")
    p.add_argument("--resolution", default="ensemble", metavar="R|ensemble|native",
                   help="repaint the photo's disks at R pixels per mean diameter before "
                        "counting; 'ensemble' (default): the ensemble's resolution, "
                        "'native': the photo's own pixels")
    p.add_argument("--min-hole-area", type=int, default=None, metavar="PIXELS",
                   help="holes smaller than this are not counted in the photo's B1 (default: "
                        "the ensemble's at its resolution, else ceil(0.05 D**2) with D "
                        "pixels per mean diameter)")
    add_photo_disk_flags(p)
    p.add_argument("--max-pixels", type=float, default=50e6, metavar="N",
                   help="refuse photos with more pixels (default: %(default).0f)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV files only")
    p.add_argument("--metric", choices=("bottleneck", "wasserstein"), default=None,
                   help="also place each photo at the rho whose persistence diagrams are "
                        "closest, by the bottleneck or Wasserstein (W2) distance")
    return p


def _parse_quantities(spec):
    from ..errors import InputError

    qs = tuple(q.strip() for q in str(spec).split(",") if q.strip())
    if not qs or any(q not in ("b0", "b1") for q in qs) or len(set(qs)) != len(qs):
        raise InputError(f"--quantity {spec!r} is not valid; use b0, b1 or b0,b1")
    return qs


def _parse_resolution(spec):
    from ..errors import InputError

    text = str(spec).strip().lower()
    if text in ("ensemble", "native"):
        return text
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InputError(f"--resolution {spec!r} is not valid; use a number of pixels per "
                         "d_ave > 0, 'ensemble' or 'native'")
    return value


def _check_options(args):
    from ..errors import InputError

    check_photo_disk_flags(args)
    if not (args.centers or args.radius_range):
        raise InputError("--mode g2-disks needs disks: give --centers CSV or --radius-range "
                         "MIN:MAX for Hough detection")
    if args.min_hole_area is not None and args.min_hole_area < 0:
        raise InputError(f"--min-hole-area must be >= 0 pixels, got {args.min_hole_area}")
    if not (math.isfinite(args.fbar_max) and args.fbar_max > 0):
        raise InputError(f"--fbar-max must be > 0 (in units of the mean force), got "
                         f"{args.fbar_max}")
    check_out_dir(args.out)


def _error_text(path, exc):
    text = " ".join(str(exc).split())
    for named in (f"{path}: ", f"{path!r} ", f"'{path}' "):
        if text.startswith(named):
            text = text[len(named):]
            break
    else:
        if path in text:
            return text
    return f"{path}: {text}"


def _compare_one(sim, path, args, quantities, resolution):
    from ..compare import compare_photo
    from ..errors import InputError

    if os.path.isdir(path):
        raise InputError(f"{path}: is a directory, not a photo; give the files in it")
    if not os.path.exists(path):
        raise InputError(f"{path}: no such file; check the path")
    options = dict(channel=args.channel, contact_tolerance=args.contact_tolerance,
                   statistic=args.statistic, blur=args.g2_blur, clip=args.g2_clip,
                   field=args.field, max_pixels=int(args.max_pixels))
    if args.centers:
        stem = os.path.splitext(os.path.basename(path))[0]
        options.update(centers=args.centers.replace("{stem}", stem),
                       index_base=args.centers_index_base)
    else:
        options.update(radius_range=parse_radius_range(args.radius_range),
                       detect_channel=args.detect_channel, sensitivity=args.sensitivity)
    return compare_photo(sim, path, quantities=quantities, fbar_max=args.fbar_max,
                         resolution=None if resolution == "native" else resolution,
                         min_hole_area=args.min_hole_area, metric=args.metric, **options)


def run(args) -> int:
    """Compare every photo with the ensemble; return 0, or 2 if some photo failed."""
    from ..compare import read_simulated_curves, threshold_window
    from ..compare.report import format_table
    from ..errors import ForcetopoError

    quantities = _parse_quantities(args.quantity)
    resolution = _parse_resolution(args.resolution)
    if args.radius_range:
        parse_radius_range(args.radius_range)
    _check_options(args)
    sim = read_simulated_curves(args.ensemble)
    threshold_window(sim.thresholds, args.fbar_max)
    photos = list(dict.fromkeys(args.photos))
    comparisons, failed = [], []
    for path in photos:
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                comparisons.append(_compare_one(sim, path, args, quantities, resolution))
            for message in dict.fromkeys(str(w.message) for w in caught):
                print(f"Warning: {path}: {' '.join(message.split())}", file=sys.stderr)
            print(f"compared {path}", file=sys.stderr)
        except (ForcetopoError, ValueError, OSError) as exc:
            if args.debug:
                raise
            failed.append(path)
            print(f"Error: {_error_text(path, exc)}", file=sys.stderr)
    if comparisons:
        try:
            _write_results(args, sim, comparisons)
        except OSError as exc:
            if args.debug:
                raise
            raise out_write_error(args.out, exc) from None
        print(format_table(comparisons))
    if failed:
        print(f"Error: {len(failed)} of {len(photos)} photo(s) failed", file=sys.stderr)
        return 2
    return 0


def _write_results(args, sim, comparisons):
    from ..compare.report import (
        plot_comparison,
        plot_names,
        write_compare_csv,
        write_curves_csv,
        write_distances_csv,
    )

    os.makedirs(args.out, exist_ok=True)
    files = {"compare.csv": write_compare_csv, "compare-distances.csv": write_distances_csv,
             "compare-curves.csv": write_curves_csv}
    for name, writer in files.items():
        path = os.path.join(args.out, name)
        if writer is write_compare_csv:
            writer(path, comparisons, sim)
        else:
            writer(path, comparisons)
        print(f"wrote {path}")
    if not args.no_plots:
        plot_dir = os.path.join(args.out, "plots")
        os.makedirs(plot_dir, exist_ok=True)
        names = plot_names([c.path for c in comparisons])
        for c in comparisons:
            plot_comparison(os.path.join(plot_dir, names[c.path] + ".png"), c, sim)
        print(f"wrote {plot_dir}/ ({len(comparisons)} plot(s))")


__all__ = ["add_parser", "run"]
