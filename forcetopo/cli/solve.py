"""``forcetopo solve``: contact forces from a photoelastic photo.

Reads the photo's photoelastic channel, the disks (a centres CSV or Hough detection) and the
contacts (a contacts CSV, or from the geometry), fits every disk with exact force and torque
balance, then all contacts jointly (:func:`forcetopo.photo.solve.solve_packing`). Writes into
``--out``, atomically: ``contacts.csv``, ``disks.csv``, ``solved.h5`` (a forcetopo run file of
one snapshot, for ``analyze``, the measures and ``compare``), ``residual.tiff`` /
``residual.png`` and ``solve.json`` (parameters and provenance). See ``docs/solve.md``.
"""

from __future__ import annotations

import csv
import math
import os
import sys

from .. import defaults
from ..defaults import CHANNELS, FIELDS
from ._photo_flags import (
    add_centers_flags,
    add_detection_flags,
    check_out_dir,
    out_write_error,
    parse_radius_range,
)


def add_parser(subparsers, parents=()):
    """Declare ``forcetopo solve`` and its options."""
    p = subparsers.add_parser(
        "solve",
        parents=list(parents),
        help="contact forces from a photoelastic photo (per-disk fits, then a joint fit)",
        description=(
            "Fit the contact forces of every disk of a photoelastic photo to its fringes "
            "(I = sin^2(pi (sigma_1 - sigma_2) / fsigma), dark field; cos^2 light field), "
            "with exact force and torque balance per disk, then all contacts jointly, one "
            "force per contact. Forces in N, fsigma in N/m, scale in m per pixel."
        ),
        epilog="Example: forcetopo solve Step09-0001.jpg --centers Step09-0001_centers.txt "
               "--channel green --fsigma 140 --m-per-px 4.375e-5 --out solved/",
    )
    p.add_argument("photo", metavar="PHOTO", help="photo (PNG, JPEG or TIFF)")
    add_centers_flags(p, index_base_note="; also used for x, y in disks.csv")
    add_detection_flags(p, instead=True)
    p.add_argument("--contacts", metavar="CSV",
                   help="contacts as CSV with header i,j[,angle] (0-based disk rows; j = -1 "
                        "a boundary contact, which needs its angle [rad]); force columns are "
                        "ignored. Default: disks closer than --contact-tolerance")
    p.add_argument("--contact-tolerance", type=float, default=defaults.SOLVE_CONTACT_TOLERANCE,
                   metavar="T",
                   help="without --contacts: disks whose edges are closer than T times the "
                        "mean radius touch (default: %(default)s)")
    p.add_argument("--fsigma", type=float, required=True, metavar="F",
                   help="stress-optic coefficient [N/m] (one fringe per F of sigma_1 - "
                        "sigma_2; forces scale with it)")
    p.add_argument("--m-per-px", type=float, required=True, metavar="S",
                   help="image scale [m per pixel]")
    p.add_argument("--channel", choices=CHANNELS, default=defaults.CHANNEL,
                   help="photo channel carrying the photoelastic signal (default: %(default)s)")
    p.add_argument("--field", choices=FIELDS, default=defaults.FIELD,
                   help="dark field (sin^2), light field (cos^2) or auto: light if the "
                        "background around the disks is brighter (default: %(default)s)")
    p.add_argument("--blur", type=float, default=defaults.OPTICS_BLUR, metavar="SIGMA",
                   help="Gaussian blur of the optics modelled in the fit [pixels] "
                        "(default: %(default)s)")
    p.add_argument("--mask", type=float, default=defaults.FIT_MASK, metavar="FRAC",
                   help="fit the pixels within FRAC of each radius (default: %(default)s)")
    p.add_argument("--mu", type=float, default=None, metavar="MU",
                   help="Coulomb cap |ft| <= MU fn (default: none)")
    p.add_argument("--starts", type=int, default=defaults.FIT_STARTS, metavar="K",
                   help="starting loads refined per disk, against the fringe-order "
                        "ambiguity (default: %(default)s)")
    p.add_argument("--fit-gain", action="store_true",
                   help="fit each disk's intensity gain and offset too (real photos)")
    p.add_argument("--no-joint", action="store_true",
                   help="skip the joint fit: per-disk fits averaged per contact")
    p.add_argument("--max-disk-pixels", type=int, default=defaults.FIT_MAX_DISK_PIXELS,
                   metavar="N",
                   help="sample larger disks on a coarser grid to about N pixels "
                        "(default: %(default)s)")
    p.add_argument("--max-pixels", type=float, default=defaults.MAX_PIXELS, metavar="N",
                   help="refuse photos larger than this many pixels (default: %(default).0f)")
    p.add_argument("--out", default=defaults.SOLVE_OUT, metavar="DIR",
                   help="output directory (created if needed; default: %(default)s)")
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    return p


def _check_options(args):
    from ..errors import InputError

    for name in ("fsigma", "m_per_px"):
        value = getattr(args, name)
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"--{name.replace('_', '-')} must be > 0, got {value}")
    if not (math.isfinite(args.blur) and args.blur >= 0):
        raise InputError(f"--blur must be >= 0 pixels, got {args.blur}")
    if not (0 < args.mask <= 1):
        raise InputError(f"--mask must be a fraction of the radius in (0, 1], got {args.mask}")
    if args.mu is not None and not (math.isfinite(args.mu) and args.mu > 0):
        raise InputError(f"--mu must be > 0, got {args.mu}")
    if args.starts < 1:
        raise InputError(f"--starts must be >= 1, got {args.starts}")
    if args.max_disk_pixels < 50:
        raise InputError(f"--max-disk-pixels must be >= 50, got {args.max_disk_pixels}")
    if not (math.isfinite(args.contact_tolerance) and args.contact_tolerance >= 0):
        raise InputError(f"--contact-tolerance must be >= 0, got {args.contact_tolerance}")
    if not (0 < args.sensitivity < 1):
        raise InputError(f"--sensitivity must be in (0, 1), got {args.sensitivity}")
    if args.centers and args.radius_range:
        raise InputError("give --centers (disks from a CSV) or --radius-range (Hough "
                         "detection), not both")
    if not (args.centers or args.radius_range):
        raise InputError("solve needs disks: give --centers CSV or --radius-range MIN:MAX "
                         "for Hough detection")
    check_out_dir(args.out)


def read_contact_rows(path: str, n_disks: int):
    """``(pairs (P, 2), boundary (B, 2) rows (i, angle))`` from a contacts CSV with header
    ``i,j[,angle]`` (other columns, e.g. forces, ignored); an InputError naming the line."""
    import numpy as np

    from ..errors import InputError

    try:
        with open(path, newline="") as fh:
            rows = [r for r in csv.reader(fh) if any(c.strip() for c in r)]
    except FileNotFoundError:
        raise InputError(f"{path}: no such contacts file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot read contacts file ({exc})") from None
    if not rows:
        raise InputError(f"{path}: empty contacts file; expected a header i,j[,angle]")
    header = [c.strip().lower() for c in rows[0]]
    if "i" not in header or "j" not in header:
        raise InputError(f"{path}: line 1: header lacks column i or j; expected i,j[,angle] "
                         "(0-based disk rows, j = -1 boundary, angle in rad)")
    ci, cj = header.index("i"), header.index("j")
    ca = header.index("angle") if "angle" in header else None
    pairs, boundary = [], []
    for lineno, row in enumerate(rows[1:], 2):
        try:
            i, j = int(row[ci]), int(row[cj])
            text = row[ca].strip() if ca is not None and ca < len(row) else ""
            angle = float(text) if text else math.nan
        except (IndexError, ValueError):
            raise InputError(f"{path}: line {lineno}: i, j must be integers and angle a "
                             f"number, got {','.join(row)!r}") from None
        if not (0 <= i < n_disks) or not (-1 <= j < n_disks) or i == j:
            raise InputError(f"{path}: line {lineno}: i={i}, j={j}: need disk rows "
                             f"0..{n_disks - 1} (j = -1 boundary), i != j")
        if j == -1:
            if not math.isfinite(angle):
                raise InputError(f"{path}: line {lineno}: a boundary contact (j = -1) needs "
                                 "its angle [rad] (column 'angle')")
            boundary.append((i, angle))
        else:
            pairs.append((i, j))
    return (np.array(pairs, dtype=np.int64).reshape(-1, 2),
            np.array(boundary, dtype=float).reshape(-1, 2))


def _disks(args, raw, intensity):
    from ..errors import InputError
    from ..photo import detect_disks, read_centers, select_channel

    if args.centers:
        return read_centers(args.centers, index_base=args.centers_index_base,
                            shape=intensity.shape)
    detect = select_channel(raw, args.detect_channel) if args.detect_channel else intensity
    centers, radii = detect_disks(detect, radius_range=parse_radius_range(args.radius_range),
                                  sensitivity=args.sensitivity)
    if radii.size == 0:
        raise InputError(f"{args.photo}: no disks detected; widen --radius-range, raise "
                         "--sensitivity or give --centers")
    return centers, radii


def run(args) -> int:
    """Run ``forcetopo solve``."""
    import json
    import time

    import numpy as np

    from .. import __version__
    from .._atomic import write_text_atomically
    from .._progress import ProgressBar
    from .._signals import catch_signals
    from ..photo.solution_files import (
        write_residual_images,
        write_solution_contacts,
        write_solution_disks,
        write_solution_run,
    )
    from ..photo.solve import contact_list, model_image, solve_packing
    from ..photo import photo_field, read_image, select_channel

    _check_options(args)
    raw = read_image(args.photo, max_pixels=int(args.max_pixels))
    intensity = select_channel(raw, args.channel)
    centers, radii = _disks(args, raw, intensity)
    del raw
    if args.contacts:
        pairs, boundary = read_contact_rows(args.contacts, radii.size)
        contacts = contact_list(centers, radii, pairs=pairs, boundary=boundary)
    else:
        contacts = contact_list(centers, radii, tolerance=args.contact_tolerance)
    field = args.field if args.field != "auto" else photo_field(intensity, centers, radii)
    options = dict(fsigma=args.fsigma, m_per_px=args.m_per_px, field=field, blur=args.blur,
                   mask=args.mask, mu=args.mu, starts=args.starts, fit_gain=args.fit_gain,
                   max_pixels=args.max_disk_pixels)
    bar = ProgressBar(radii.size, enabled=False if args.quiet else None)
    t0 = time.perf_counter()
    with catch_signals() as flag:
        solution = solve_packing(intensity, centers, radii, contacts,
                                 joint=not args.no_joint,
                                 progress=lambda done, total: bar.update(done, disk=done),
                                 stop=lambda: bool(flag.signal), **options)
    bar.close()
    seconds = time.perf_counter() - t0
    stopped = flag.signal
    provenance = {"forcetopo_version": __version__, "photo": os.path.abspath(args.photo),
                  "centers": args.centers or "", "contacts": args.contacts or "",
                  "channel": args.channel, "radius_range": args.radius_range or "",
                  "contact_tolerance": args.contact_tolerance, "seconds": seconds,
                  "joint": not args.no_joint, "stopped_by": stopped}
    os.makedirs(args.out, exist_ok=True)
    try:
        write_solution_contacts(os.path.join(args.out, "contacts.csv"), solution)
        write_solution_disks(os.path.join(args.out, "disks.csv"), solution, centers, radii,
                             index_base=args.centers_index_base)
        model = model_image(intensity.shape, centers, radii, contacts, solution.fn,
                            solution.ft, fsigma=args.fsigma, m_per_px=args.m_per_px,
                            field=field, blur=args.blur, gain=solution.gain,
                            offset=solution.offset)
        write_residual_images(args.out, intensity, model,
                              metadata={"source": args.photo, "fsigma": args.fsigma})
        write_solution_run(os.path.join(args.out, "solved.h5"), solution, centers, radii,
                           intensity.shape, source=args.photo,
                           status="interrupted" if stopped else "complete",
                           provenance=provenance)
        record = {"params": solution.params, "provenance": provenance,
                  "converged": solution.converged, "n_disks": int(radii.size),
                  "n_contacts": int(contacts.m)}
        write_text_atomically(os.path.join(args.out, "solve.json"),
                              json.dumps(record, indent=2, default=float) + "\n")
    except OSError as exc:
        raise out_write_error(args.out, exc) from None
    if stopped:
        print(f"Interrupted ({stopped}): disks not fitted are flagged 'stopped' in "
              f"{os.path.join(args.out, 'disks.csv')}", file=sys.stderr)
        return 130
    if not args.quiet:
        flags = [f for f in solution.flags if f]
        print(f"{radii.size} disks, {contacts.m} contacts solved in {seconds:.1f} s; median "
              f"R^2 {np.nanmedian(solution.r2):.3f}; {len(flags)} disk(s) flagged; "
              f"results in {args.out}", file=sys.stderr)
    return 0
