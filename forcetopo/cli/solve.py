"""``forcetopo solve``: contact forces from a photoelastic photo.

Reads the photo's photoelastic channel, the disks (a centres CSV or Hough detection) and the
contacts (a contacts CSV, or from the geometry), fits every disk with exact force and torque
balance, then all contacts jointly: a thin shell over :func:`forcetopo.solve_photo` and
:func:`forcetopo.write_solution` (:mod:`forcetopo.photo.solve.from_photo`). Writes into ``--out``,
as one set (:func:`forcetopo._atomic.staged_outputs`: all or, on a failure, none):
``contacts.csv``, ``disks.csv``, ``solved.h5`` (a forcetopo run file of
one snapshot, for ``analyze``, the measures and ``compare``), ``residual.tiff`` /
``residual.png`` and ``solve.json`` (parameters, provenance, the fit's quality). Prints the
``R²`` distribution and the flagged disks, and one ``Warning:`` line on stderr per problem
(:mod:`forcetopo.photo.solve.report`). See ``docs/solve.md``.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import warnings

from .. import defaults
from ..defaults import FIELDS
from ._parser import command
from ._photo_flags import (
    add_centers_flags,
    add_channel_flag,
    add_max_pixels_flag,
    add_out_dir_flag,
    check_out_dir,
    out_write_error,
    parse_radius_range,
)


def _auto_or_number(what: str, ok):
    """An argparse type: ``auto``, or a finite number for which ``ok(value)`` holds;
    otherwise ``must be WHAT or auto``."""

    def parse(text: str):
        if text.strip().lower() == "auto":
            return "auto"
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what} or auto, got {text!r}") from None
        if not (math.isfinite(value) and ok(value)):
            raise argparse.ArgumentTypeError(f"must be {what} or auto, got {text!r}")
        return value

    return parse


#: ``--blur``: ``auto`` or a number of pixels >= 0.
_blur = _auto_or_number("a number of pixels >= 0", lambda v: v >= 0)
#: ``--contact-width``: ``auto`` or a fraction of the radius in ``[0, 1)``.
_contact_width = _auto_or_number("a fraction of the radius in [0, 1)", lambda v: 0 <= v < 1)


#: ``forcetopo solve --help``: the one-line summary, the description and the example.
HELP = "contact forces from a photoelastic photo (per-disk fits, then a joint fit)"
DESCRIPTION = (
    "Fit the contact forces of every disk of a photoelastic photo to its fringes "
    "(I = sin^2(pi (sigma_1 - sigma_2) / fsigma), dark field; cos^2 light field), "
    "with exact force and torque balance per disk, then all contacts jointly, one "
    "force per contact. Forces in N, fsigma in N/m, scale in m per pixel."
)
EPILOG = ("Example: forcetopo solve Step09-0001.jpg --centers Step09-0001_centers.txt "
          "--channel green --fsigma 140 --m-per-px 4.375e-5 --out solved/")


def _declare(p) -> None:
    """The options of ``forcetopo solve``."""
    p.add_argument("photo", metavar="PHOTO", help="photo (PNG, JPEG or TIFF)")
    add_centers_flags(p, index_base_note="; also used for x, y in disks.csv")
    p.add_argument("--radius-range", metavar="MIN:MAX",
                   help="find the disks in the photo with radii MIN..MAX pixels (default "
                        "without --centers: found with an estimated range)")
    p.add_argument("--sensitivity", type=float, default=defaults.DETECT_SENSITIVITY,
                   metavar="S",
                   help="disk detection: in (0, 1), higher accepts disks less of whose edge "
                        "is seen (default: %(default)s)")
    p.add_argument("--detect-channel", choices=defaults.CHANNELS, metavar="CHANNEL",
                   help="channel for disk detection (default: --channel; PeGS photos: red)")
    p.add_argument("--contacts", metavar="CSV",
                   help="contacts as CSV with header i,j[,angle] (0-based disk rows; j = -1 "
                        "a boundary contact, which needs its angle [rad]); force columns are "
                        "ignored. Default: found (--contacts-from)")
    p.add_argument("--contacts-from", choices=defaults.CONTACTS_FROM,
                   default=defaults.SOLVE_CONTACTS_FROM,
                   help="without --contacts: photo keeps the disk pairs and wall contacts "
                        "whose fringes show a load; geometry keeps every pair closer than "
                        "--contact-tolerance and every disk against a wall "
                        "(default: %(default)s)")
    p.add_argument("--contact-tolerance", type=float, default=None, metavar="T",
                   help="without --contacts: disks whose edges are closer than T times the "
                        "mean radius may touch (default: "
                        f"{defaults.PHOTO_CONTACT_TOLERANCE} with --contacts-from photo, "
                        f"{defaults.SOLVE_CONTACT_TOLERANCE} with geometry)")
    p.add_argument("--walls", default=defaults.SOLVE_WALLS, metavar="auto|none|SPEC",
                   help="the container's walls: auto finds them in the photo, none, or given "
                        "in pixels (0-based) as top=R,bottom=R,left=C,right=C (any of them) "
                        "or segments r0,c0,r1,c1;r0,c0,r1,c1. Disks against a wall get wall "
                        "contacts (default: %(default)s)")
    p.add_argument("--fsigma", type=float, required=True, metavar="F",
                   help="stress-optic coefficient [N/m] (one fringe per F of sigma_1 - "
                        "sigma_2; forces scale with it)")
    p.add_argument("--m-per-px", type=float, required=True, metavar="S",
                   help="image scale [m per pixel]")
    add_channel_flag(p)
    p.add_argument("--field", choices=FIELDS, default=defaults.FIELD,
                   help="dark field (sin^2), light field (cos^2) or auto: light if the "
                        "background around the disks is brighter (default: %(default)s)")
    p.add_argument("--blur", type=_blur, default=defaults.SOLVE_BLUR, metavar="SIGMA|auto",
                   help="Gaussian blur of the optics modelled in the fit [pixels]; auto: "
                        "measured on the disks' edges of a camera photo (8 bits a channel, "
                        "not a forcetopo render; 0 if below 2%% of the median radius), 0 "
                        "otherwise (default: %(default)s)")
    p.add_argument("--mask", type=float, default=defaults.FIT_MASK, metavar="FRAC",
                   help="fit the pixels within FRAC of each radius (default: %(default)s)")
    p.add_argument("--mu", type=float, default=None, metavar="MU",
                   help="Coulomb cap |ft| <= MU fn (default: none)")
    p.add_argument("--starts", type=int, default=defaults.FIT_STARTS, metavar="K",
                   help="starting loads refined per disk, against the fringe-order "
                        "ambiguity (default: %(default)s)")
    p.add_argument("--fit-gain", action=argparse.BooleanOptionalAction,
                   default=defaults.SOLVE_FIT_GAIN,
                   help="fit each disk's intensity gain and offset too (exposure, black "
                        "level); default: fitted on a camera photo (8 bits a channel, not a "
                        "forcetopo render), whose intensity scale is not known")
    p.add_argument("--contact-width", type=_contact_width,
                   default=defaults.SOLVE_CONTACT_WIDTH, metavar="A|auto",
                   help="spread each contact's force over a rim arc of half-width A radii "
                        "(an elliptical, Hertz-like pressure; 0: point loads); auto: on a "
                        "camera photo measured on the fringes of its most strongly fringed "
                        "disks (and the blur refined there), 0 otherwise "
                        "(default: %(default)s)")
    p.add_argument("--fringe-decay", type=float, default=defaults.FIT_FRINGE_DECAY,
                   metavar="D",
                   help="white light: the fringes' contrast falls as exp(-D N^2) with the "
                        "fringe order N (0: monochrome) (default: %(default)s)")
    p.add_argument("--fit-background", action=argparse.BooleanOptionalAction,
                   default=defaults.SOLVE_FIT_BACKGROUND,
                   help="fit each disk's background too: a linear gradient (uneven "
                        "illumination) and a radial term (a dimmer rim); 1.5-2.6 times the "
                        "CPU; default: on a camera photo")
    p.add_argument("--fringe-signal", action=argparse.BooleanOptionalAction,
                   default=defaults.SOLVE_FRINGE_SIGNAL,
                   help="fit the disks that show no fringe signal (their chroma on a colour "
                        "photo, else the channel, at the texture level of the photo's "
                        "fringe-less disks) as unloaded, flagged nofringe, their R^2 "
                        "reported apart (default: on)")
    p.add_argument("--refine-centers", action=argparse.BooleanOptionalAction,
                   default=defaults.SOLVE_REFINE_CENTERS,
                   help="move each loaded disk's centre (up to 0.1 radius) to where its "
                        "solved loads best draw its fringes and solve again with the same "
                        "contacts, up to two rounds (3-5 times the CPU on the Gsq photos); "
                        "default: on a camera photo in light field, one round on the disks "
                        f"fitting below R^2 {defaults.SOLVE_REFINE_CENTERS_BELOW:g} (about "
                        "twice the CPU)")
    p.add_argument("--edge-centers", type=_auto_on_off, default=defaults.SOLVE_EDGE_CENTERS,
                   metavar="auto|on|off",
                   help="before the fit, move each given disk's centre to the circle fitted "
                        "to its rim where the rim meets the background (the contacts' pairs "
                        "kept); auto: on a camera photo in light field (default: off)")
    p.add_argument("--edge-faces", choices=defaults.EDGE_FACES,
                   default=defaults.SOLVE_EDGE_FACES,
                   help="with --edge-centers: each outline as one circle (default), or as "
                        "the union of the disk's front and back faces shifted by one "
                        "parallax field over the photo (a camera looking off-axis), the "
                        "centre taken at the mid-plane or at a face")
    p.add_argument("--no-joint", action="store_true",
                   help="skip the joint fit: per-disk fits averaged per contact")
    p.add_argument("--balance-weight", type=float, default=defaults.SOLVE_BALANCE_WEIGHT,
                   metavar="W",
                   help="weight of each disk's force and torque balance against its pixel "
                        "residuals in the joint fit, > 0: higher balances more exactly, "
                        "lower fits the fringes more closely (default: %(default)g)")
    p.add_argument("--packing-balance", type=float, default=defaults.SOLVE_PACKING_BALANCE,
                   metavar="W",
                   help="weight of the whole packing's force balance (its wall and boundary "
                        "forces and the disks' weight summing to zero) in the joint fit, "
                        "per sqrt(N) disks' balance, >= 0; 0: none (default: %(default)g)")
    p.add_argument("--areal-weight", type=float, default=defaults.SOLVE_AREAL_WEIGHT,
                   metavar="N_PER_M2",
                   help="weight of the disks per unit face area [N/m^2] (density x "
                        "thickness x g), acting down the photo; 0: not modelled "
                        "(default: %(default)g)")
    p.add_argument("--hidden-friction", type=float, default=defaults.SOLVE_HIDDEN_FRICTION,
                   metavar="W",
                   help="weight of a least-friction prior on the tangential forces of the "
                        "wall contacts the photo does not show (behind the box's frame), "
                        "per disk balance, >= 0; 0: none (default: %(default)g)")
    p.add_argument("--max-disk-pixels", type=int, default=defaults.FIT_MAX_DISK_PIXELS,
                   metavar="N",
                   help="sample larger disks on a coarser grid to about N pixels "
                        "(default: %(default)s)")
    add_max_pixels_flag(p, "refuse photos larger than this many pixels (default: %(default).0f)")
    add_out_dir_flag(p, defaults.SOLVE_OUT)
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar or summary")


def _auto_on_off(text: str):
    """``"auto"``, or True / False for ``on`` / ``off`` (argparse type)."""
    value = str(text).strip().lower()
    if value == "auto":
        return "auto"
    if value in ("on", "true", "yes", "1"):
        return True
    if value in ("off", "false", "no", "0"):
        return False
    raise argparse.ArgumentTypeError(f"expected auto, on or off, got {text!r}")


add_parser = command("solve", _declare, help=HELP, description=DESCRIPTION,
                     epilog=EPILOG)


def _options(args):
    """The :class:`forcetopo.photo.solve.from_photo.SolveOptions` of the parsed flags; an
    InputError in flags for a bad value."""
    import dataclasses

    from ..errors import flags_in_messages
    from ..photo.solve.from_photo import SolveOptions

    given = vars(args)
    with flags_in_messages(given):
        fields = {f.name: given[f.name] for f in dataclasses.fields(SolveOptions)
                  if f.name in given}
        fields.update(centers=args.centers or None, contacts=args.contacts or None,
                      radius_range=(parse_radius_range(args.radius_range)
                                    if args.radius_range else None),
                      joint=not args.no_joint, max_pixels=int(args.max_pixels))
        return SolveOptions(**fields)


def run(args) -> int:
    """Run ``forcetopo solve``: parse, :func:`forcetopo.solve_photo`,
    :func:`forcetopo.write_solution`, print."""
    from .._progress import ProgressBar
    from .._signals import catch_signals, exit_status
    from ..errors import InputError, flag_message, flags_in_messages
    from ..photo.solve.from_photo import solve_photo, write_solution

    if args.centers and args.radius_range:
        raise InputError("give --centers (disks from a CSV) or --radius-range (disks found "
                         "in the photo), not both")
    options = _options(args)
    check_out_dir(args.out)
    bars = []

    def progress(done, total):
        if not bars:
            bars.append(ProgressBar(total, enabled=False if args.quiet else None))
        bars[0].update(done, disk=done)

    with flags_in_messages(vars(args)), catch_signals() as flag, \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        photo_solution = solve_photo(args.photo, options, progress=progress,
                                     stop=lambda: flag.signal)
    for bar in bars:
        bar.close()
    from .._atomic import staged_outputs

    try:  # the files land as a set: all of this run's or, on a failure, all the old ones
        with staged_outputs(args.out, "solve") as stage:
            write_solution(stage.path, photo_solution)
    except OSError as exc:
        raise out_write_error(args.out, exc) from None
    out = args.out
    warned = [f"Warning: {' '.join(flag_message(m, vars(args)).split())}"
              for m in dict.fromkeys(str(w.message) for w in caught)]
    if photo_solution.stopped_by:
        print("\n".join(warned + [""]), end="", file=sys.stderr)
        print(f"Interrupted ({photo_solution.stopped_by}): disks not fitted are flagged "
              f"'stopped' in {os.path.join(out, 'disks.csv')}", file=sys.stderr)
        return exit_status(photo_solution.stopped_by)
    report = photo_solution.report
    if not args.quiet:
        flagged = ", ".join(f"{name} {count}" for name, count in report.flags.items() if count)
        ps = photo_solution
        found = (f"found in the photo (radius {ps.radii.min():.1f}-{ps.radii.max():.1f} px)"
                 if ps.detection is not None else "given")
        walls = ", ".join(sorted({w.source for w in ps.walls}))
        wall_contacts = int((ps.contacts.j < 0).sum())
        print(f"{ps.radii.size} disks {found}; {len(ps.walls)} wall(s)"
              + (f" ({walls})" if walls else "") + f"; {ps.contacts.m} contacts "
              f"({wall_contacts} on walls) from {ps.provenance()['contacts_from']}; field "
              + (ps.field_reason if ps.field_reason != "given" else f"{ps.field} (given)"),
              file=sys.stderr)
        if ps.optics_reason != "given":
            print(f"optics: {ps.optics_reason}", file=sys.stderr)
        print(f"solved in {ps.seconds:.1f} s; results in {out}", file=sys.stderr)
        print(f"{report.summary_line()}; {report.n_flagged} disk(s) flagged"
              + (f" ({flagged})" if flagged else ""), file=sys.stderr)
    print("\n".join(warned + [""]), end="", file=sys.stderr)
    return 0
