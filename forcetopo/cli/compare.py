"""``forcetopo compare``: simulated against photoelastic Betti curves.

For each photo, the disks are read from ``--centers`` or found as ``forcetopo detect`` finds
them (``--detector hough``: the older Hough transform), the per-disk ``G²`` force image
(``--mode g2-disks``, ``F̄ = G²/<G²>``) is repainted at the ensemble's resolution and its
``B0/N`` and ``B1/N`` are compared on the ensemble's ``F̄`` thresholds with the ensemble
means at every ρ target; the ρ of smallest distance is reported with its range within the
simulated spread. Outputs in ``--out``, written as one set
(:func:`forcetopo._atomic.staged_outputs`: all of them, or on a failure none, and a previous
compare's files this one lacks removed):
``compare.csv``, ``compare-distances.csv``, ``compare-curves.csv``, ``compare.json`` and
``plots/PHOTO.png``.

Like for like: ``--as-photo`` compares with the ensemble's snapshots rendered with the photo's
optics and read by the same ``G²`` pipeline (renders kept in ``OUT/as-photo-renders/``);
``--mode solved --solution DIR`` compares the photo's solved forces ``F/<F>`` (``forcetopo
solve``) with the ensemble's. See ``docs/compare.md``.
"""

from __future__ import annotations

import math
import os
import sys
import warnings

from .. import defaults
from ._parser import command
from ._photo_flags import (
    add_max_pixels_flag,
    add_out_dir_flag,
    add_photo_disk_flags,
    check_out_dir,
    file_error,
    photo_options,
    write_as_set,
)

MODES = defaults.COMPARE_MODES
#: Flags of ``--as-photo`` (each is refused without it).
AS_PHOTO_FLAGS = ("fsigma", "m_per_px", "render_blur", "px_per_diameter", "mean_force",
                  "mean_order", "realizations", "rho_every")
#: Sub-directory of ``--out`` where ``--as-photo`` keeps its renders.
RENDER_CACHE = "as-photo-renders"


#: ``forcetopo compare --help``: the one-line summary, the description and the example.
HELP = "compare photos' Betti curves with an ensemble's and find the closest rho"
DESCRIPTION = (
    "Put the Betti curves B0/N and B1/N of photoelastic photos (per-disk G^2, "
    "normalized by its mean) and of an ensemble's simulated packings (F/<F>) on the "
    "same threshold axis, and report for each photo the packing fraction rho whose "
    "curves are closest (root-mean-square distance over the thresholds)."
)
EPILOG = (
    "Example: forcetopo compare runs/poly-static/ Step09-0001.jpg --channel green "
    "--centers '{stem}_centers.txt' --out compare/"
)


def _declare(p) -> None:
    """The options of ``forcetopo compare``."""
    p.add_argument("ensemble", metavar="ENSEMBLE_DIR",
                   help="ensemble directory with summary.h5 (forcetopo ensemble --out DIR)")
    p.add_argument("photos", nargs="+", metavar="PHOTO", help="PNG, JPEG or TIFF photos")
    p.add_argument("--mode", choices=MODES, default=defaults.COMPARE_MODE,
                   help="what of the photo is compared: g2-disks, its per-disk G^2/<G^2> "
                        "(default); solved, its solved forces F/<F> (--solution)")
    p.add_argument("--solution", default=None, metavar="DIR|solved.h5",
                   help="--mode solved: the output directory of forcetopo solve PHOTO (or "
                        "its solved.h5); '{stem}' is replaced by each photo's file name "
                        "without extension")
    a = p.add_argument_group(
        "like for like (--as-photo)",
        "render the ensemble's snapshots with the photo's optics and read them with the "
        "photo's G^2 pipeline, so both sides are G^2/<G^2>; renders are kept in "
        f"OUT/{RENDER_CACHE}/ for reruns")
    a.add_argument("--as-photo", action="store_true",
                   help="compare with the ensemble rendered as the photo (needs --fsigma)")
    a.add_argument("--fsigma", type=float, default=None, metavar="N/m",
                   help="the photo's stress-optic coefficient [N/m]")
    a.add_argument("--m-per-px", type=float, default=None, metavar="M",
                   help=f"the photo's scale [m per pixel] (default: {defaults.COMPARE_M_PER_PX})")
    a.add_argument("--render-blur", type=float, default=None, metavar="SIGMA",
                   help=f"Gaussian blur of the renders [pixels] (default: "
                        f"{defaults.OPTICS_BLUR:g})")
    a.add_argument("--px-per-diameter", type=float, default=None, metavar="P",
                   help="mean disk diameter of the renders [pixels] (default: the photo's)")
    a.add_argument("--mean-force", type=float, default=None, metavar="N",
                   help="mean contact normal force of each render [N], the photo's known "
                        "load (default: from --mean-order)")
    a.add_argument("--mean-order", type=float, default=None, metavar="X",
                   help="without --mean-force: fringe orders at the centre of a mean disk "
                        f"under the mean contact force (default: {defaults.RENDER_MEAN_ORDER:g})")
    a.add_argument("--realizations", type=int, default=None, metavar="K",
                   help=f"run files rendered (default: {defaults.COMPARE_AS_PHOTO_REALIZATIONS})")
    a.add_argument("--rho-every", type=int, default=None, metavar="K",
                   help="render every K-th rho target (default: "
                        f"{defaults.COMPARE_AS_PHOTO_RHO_EVERY}: all)")
    add_out_dir_flag(p, defaults.COMPARE_OUT)
    p.add_argument("--quantity", default=defaults.COMPARE_QUANTITY, metavar="Q[,Q]",
                   help="curves in the distance: b0, b1 or b0,b1 (default: %(default)s)")
    p.add_argument("--fbar-max", type=float, default=defaults.COMPARE_FBAR_MAX, metavar="F",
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
    add_max_pixels_flag(p, "refuse photos with more pixels (default: %(default).0f)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV files only")
    p.add_argument("--metric", choices=("bottleneck", "wasserstein"), default=None,
                   help="also place each photo at the rho whose persistence diagrams are "
                        "closest, by the bottleneck or Wasserstein (W2) distance")


add_parser = command("compare", _declare, help=HELP, description=DESCRIPTION,
                     epilog=EPILOG)


def _parse_quantities(spec):
    from ..errors import InputError

    qs = tuple(q.strip() for q in str(spec).split(",") if q.strip())
    if not qs or any(q not in ("b0", "b1") for q in qs) or len(set(qs)) != len(qs):
        raise InputError(f"--quantity {spec!r} is not valid; use b0, b1 or b0,b1")
    return qs


def _parse_resolution(spec):
    from ..grids import parse_positive

    text = str(spec).strip().lower()
    if text in ("ensemble", "native"):
        return text
    message = (f"--resolution {spec!r} is not valid; use a number of pixels per d_ave > 0, "
               "'ensemble' or 'native'")
    return parse_positive(text, not_a_number=message, not_positive=message)


def _as_photo_options(args):
    """The :class:`~forcetopo.compare.AsPhotoOptions` of the flags (None without
    ``--as-photo``); InputError for a flag of it without ``--as-photo``, or without
    ``--fsigma``."""
    from ..compare import AsPhotoOptions
    from ..errors import InputError, flags_in_messages

    given = {name: getattr(args, name) for name in AS_PHOTO_FLAGS
             if getattr(args, name) is not None}
    if not args.as_photo:
        if given:
            flag = "--" + next(iter(given)).replace("_", "-")
            raise InputError(f"{flag} is an option of --as-photo; add --as-photo or drop it")
        return None
    if args.mode == "solved":
        raise InputError("--as-photo renders the ensemble for the G^2 proxy; it does not go "
                         "with --mode solved (solved forces are compared with F/<F>)")
    if "fsigma" not in given:
        raise InputError("--as-photo renders the ensemble with the photo's optics: give "
                         "--fsigma F, the photo's stress-optic coefficient [N/m] (and "
                         "--m-per-px, its scale)")
    if "render_blur" in given:
        given["blur"] = given.pop("render_blur")
    with flags_in_messages(set(AS_PHOTO_FLAGS)):
        return AsPhotoOptions(**given)


def _check_options(args):
    """The photo options of the flags, after checking the others (InputError in flags)."""
    from ..errors import InputError

    if args.mode == "solved" and not args.solution:
        raise InputError("--mode solved compares the photo's solved forces: give --solution "
                         "DIR, the output directory of forcetopo solve PHOTO --out DIR")
    if args.solution and args.mode != "solved":
        raise InputError("--solution is used by --mode solved only; add --mode solved or "
                         "drop --solution")
    if args.mode == "solved":
        if args.metric:
            raise InputError("--metric compares the photo's G^2 diagrams; it does not go with "
                             "--mode solved")
        options = None
    else:
        options = photo_options(args, normalize="mean", mode="g2-disks")
    if args.min_hole_area is not None and args.min_hole_area < 0:
        raise InputError(f"--min-hole-area must be >= 0 pixels, got {args.min_hole_area}")
    if not (math.isfinite(args.fbar_max) and args.fbar_max > 0):
        raise InputError(f"--fbar-max must be > 0 (in units of the mean force), got "
                         f"{args.fbar_max}")
    check_out_dir(args.out)
    return options


def run(args) -> int:
    """Compare every photo with the ensemble; return 0, or 2 if some photo failed."""
    from ..compare import (
        compare_photo,
        read_simulated_curves,
        threshold_window,
        write_comparisons,
    )
    from ..analyze.photos import photo_summary
    from ..compare.report import format_table
    from ..errors import ForcetopoError

    quantities = _parse_quantities(args.quantity)
    resolution = _parse_resolution(args.resolution)
    options = _check_options(args)
    as_photo = _as_photo_options(args)
    sim = read_simulated_curves(args.ensemble)
    threshold_window(sim.thresholds, args.fbar_max)
    if as_photo is not None:  # the run files to render, before any photo is read
        from ..compare.as_photo import rendered_snapshots

        rendered_snapshots(args.ensemble, sim.rho, as_photo)
    photos = list(dict.fromkeys(args.photos))
    comparisons, failed = [], []
    for path in photos:
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                comparisons.append(compare_photo(
                    sim, path, quantities=quantities, fbar_max=args.fbar_max,
                    resolution=None if resolution == "native" else resolution,
                    min_hole_area=args.min_hole_area, metric=args.metric,
                    mode=args.mode, solution=args.solution, as_photo=as_photo,
                    cache_dir=os.path.join(args.out, RENDER_CACHE), options=options,
                    detector=args.detector))
            for message in dict.fromkeys(str(w.message) for w in caught):
                print(f"Warning: {path}: {' '.join(message.split())}", file=sys.stderr)
            d = comparisons[-1].disks
            if args.mode == "solved":
                print(f"compared {path}", file=sys.stderr)
            else:
                print("compared " + photo_summary(path, d.detection, d.field, d.field_reason),
                      file=sys.stderr)
        except (ForcetopoError, ValueError, OSError) as exc:
            if args.debug:
                raise
            failed.append(path)
            print(f"Error: {file_error(path, exc, vars(args))}", file=sys.stderr)
    if comparisons:
        for path in write_as_set(args.out, "compare", lambda stage: write_comparisons(
                stage, sim, comparisons, plots=not args.no_plots), debug=args.debug):
            print(f"wrote {path}")
        print(format_table(comparisons))
    if failed:
        print(f"Error: {len(failed)} of {len(photos)} photo(s) failed", file=sys.stderr)
        return 2
    return 0


__all__ = ["add_parser", "run"]
