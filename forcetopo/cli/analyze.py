"""``forcetopo analyze``: Betti numbers B0 and B1 of force images at every threshold.

Inputs are photos (PNG, JPEG, TIFF: a force proxy is computed, see ``--mode``) or simulation
run files (HDF5: every snapshot is painted as a force image ``F/<F>``). Outputs, written
into ``--out``: ``betti.csv`` (tidy: one row per file, snapshot and threshold),
``disks.csv`` (``--mode g2-disks``: one row per disk per photo), ``analyze.json`` (per input:
the field used and why, how the disks were had), ``plots/<name>.png`` (B0 and B1 against the
threshold, one per input) and ``overlay.png`` (all inputs), as one set
(:func:`forcetopo._atomic.staged_outputs`: all of them or, on a failure, none; a previous
analyze's files this one lacks are removed). Without ``--centers`` the disks are
found as ``forcetopo detect`` finds them (``--detector hough``: the older Hough transform);
each photo's line on stdout says how many disks were found and which field was used. A file
that cannot be analysed gets one ``Error: FILE: ...`` line on stderr, the others are still analysed, and
the exit code is 2. Each file's results are kept in ``--out`` as soon as it is done
(:mod:`forcetopo.analyze.resume`): the same command after an interruption analyses only the
files not done yet. The work is done by :mod:`forcetopo.analyze`; see ``docs/analyze.md``.
"""

from __future__ import annotations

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
    out_write_error,
    photo_options,
    write_as_set,
)

__all__ = ["add_parser", "run", "parse_thresholds"]


#: ``forcetopo analyze --help``: the one-line summary, the description and the example.
HELP = "Betti numbers B0, B1 of force images (photos or simulation HDF5) vs threshold"
DESCRIPTION = (
    "Compute B0 (connected components) and B1 (holes) of the force image of every "
    "input at every threshold (foreground = value > threshold, 8-connected). Photos: "
    "PNG, JPEG or TIFF, 8- or 16-bit, grey or colour. Simulation run files (.h5): "
    "every snapshot, keyed by its packing fraction rho."
)
EPILOG = (
    "Example: forcetopo analyze images/*.png --mode g2-disks --centers "
    "'particles/{stem}_centers.txt' --channel green --out results/"
)


def _declare(p) -> None:
    """The options of ``forcetopo analyze``."""
    p.add_argument("inputs", nargs="+", metavar="FILE", help="photos and/or HDF5 run files")
    add_out_dir_flag(p, defaults.ANALYZE_OUT)
    p.add_argument("--thresholds", default=defaults.ANALYZE_THRESHOLDS, metavar="SPEC",
                   help="START:STOP:STEP (STOP included) or a comma list, in units of the "
                        "normalized force F/<F> (default: %(default)s)")
    p.add_argument("--mode", choices=defaults.PHOTO_MODES, default=defaults.ANALYZE_MODE,
                   help="force proxy for photos: raw intensity, squared gradient G^2, or G^2 "
                        "averaged per disk and painted like a simulation (default: %(default)s)")
    p.add_argument("--normalize", choices=defaults.NORMALIZATIONS, default=defaults.NORMALIZE,
                   help="divide by the mean over particle pixels / disks (default: "
                        "%(default)s) or not")
    add_photo_disk_flags(p)
    p.add_argument("--resolution", type=float, default=defaults.RESOLUTION, metavar="R",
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
    add_max_pixels_flag(p, "refuse images larger than this many pixels (default: "
                           "%(default).0f; analysis peaks at about 45 bytes per pixel)")
    p.add_argument("--no-plots", action="store_true", help="write the CSV only")
    p.add_argument("--save-images", action="store_true",
                   help="also write each force image to DIR/images/: NAME.png (16-bit, value "
                        "= grey * scale, scale and geometry in its 'forcetopo' text chunk) "
                        "and NAME-color.png (colour map with a colour bar, like the paper's "
                        "Fig. 1); simulation files get one pair per snapshot")


add_parser = command("analyze", _declare, help=HELP, description=DESCRIPTION,
                     epilog=EPILOG)


def parse_thresholds(spec: str):
    """``--thresholds``: ``START:STOP:STEP`` (STOP included when it falls on the grid) or
    ``a,b,c`` (sorted, repeats dropped), as an array (:func:`forcetopo.grids.parse_grid`)."""
    import numpy as np

    from ..grids import parse_grid

    return np.asarray(parse_grid(spec, name="--thresholds",
                                 example=defaults.ANALYZE_THRESHOLDS), dtype=np.float64)


def _options(args):
    """The :class:`forcetopo.analyze.AnalyzeOptions` of the flags (InputError in flags)."""
    from ..analyze import AnalyzeOptions
    from ..errors import flags_in_messages

    photo = photo_options(args)
    with flags_in_messages(vars(args)):
        return AnalyzeOptions(photo=photo, resolution=args.resolution,
                              include_walls=args.include_walls,
                              min_hole_area=args.min_hole_area, detector=args.detector)


def run(args) -> int:
    """Analyse every input; return 0, or 2 if some file failed."""
    from .._progress import ItemProgress
    from ..analyze import PartialResults, analyze_file, output_names, provenance, write_results
    from ..analyze.photos import photo_summary
    from ..errors import ForcetopoError

    thresholds = parse_thresholds(args.thresholds)
    options = _options(args)
    check_out_dir(args.out)
    inputs = list(dict.fromkeys(args.inputs))
    names = output_names(inputs)
    partial = PartialResults(args.out)
    progress = ItemProgress(len(inputs), "analyze")
    analyses, failed, kept = [], [], 0
    for path in inputs:
        images = (os.path.join(args.out, "images"), names[path]) if args.save_images else None
        key = provenance(path, thresholds, options, images)
        earlier = partial.load(names[path], key)
        if earlier is not None:
            analyses.append(earlier)
            kept += 1
            progress.step(os.path.basename(path))
            continue
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                analyses.append(analyze_file(path, thresholds, options, images=images))
            for message in dict.fromkeys(str(w.message) for w in caught):
                progress.message(f"Warning: {path}: {message}")
        except (ForcetopoError, ValueError, OSError) as exc:
            if args.debug:
                raise
            failed.append(path)
            progress.message(f"Error: {file_error(path, exc, vars(args))}")
        except Exception as exc:  # noqa: BLE001 - one bad file must not stop the others
            if args.debug:
                raise
            failed.append(path)
            text = " ".join(str(exc).split())
            progress.message(f"Error: {path}: {type(exc).__name__}: {text}")
        else:
            try:
                partial.save(names[path], key, analyses[-1])
            except OSError as exc:
                raise out_write_error(args.out, exc) from None
        progress.step(os.path.basename(path))
    progress.close()
    if kept:
        print(f"kept the results of {kept} of {len(inputs)} input(s) written by an earlier "
              f"run ({partial.directory})")
    for analysis in analyses:
        if analysis.kind == "image" and (analysis.detection or analysis.field):
            print(photo_summary(analysis.path, analysis.detection, analysis.field,
                                analysis.field_reason))
    if analyses:
        for path in write_as_set(args.out, "analyze", lambda stage: write_results(
                stage, analyses, index_base=args.centers_index_base, plots=not args.no_plots,
                names=names), debug=args.debug):
            print(f"wrote {path}")
    if failed:  # the kept results stay: the run after fixing the file redoes only that one
        print(f"Error: {len(failed)} of {len(inputs)} input(s) failed", file=sys.stderr)
        return 2
    partial.clear()
    return 0
