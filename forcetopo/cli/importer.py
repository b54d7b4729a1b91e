"""``forcetopo import FORMAT``: another simulator's output as a forcetopo run file.

Formats: ``lammps`` (also LIGGGHTS: ``dump custom`` atoms + ``dump local`` contacts),
``mercurydpm`` (``.data`` + ``.fstat``), ``table`` (``particles.csv`` + ``contacts.csv``, for
YADE and anything else). The run file (``--out``) is written atomically and records its
provenance; every forcetopo command reads it like a simulated run. See ``docs/import.md``.
"""

from __future__ import annotations

import argparse
import os
import sys

from .. import defaults
from ..importers.formats import IMPORT_FORMATS, import_format

FORMATS = tuple(fmt.name for fmt in IMPORT_FORMATS)

#: ``forcetopo import --help``: the one-line summary, the description and the example.
HELP = "import LAMMPS/LIGGGHTS, MercuryDPM or CSV contact tables as a run file"
DESCRIPTION = (
    "Write another simulator's particles and contacts as a forcetopo run file (HDF5), "
    "lengths in mean diameters and forces in mean normal forces unless told "
    "otherwise, with the provenance recorded; analyze and the measures read it like "
    "a simulated run."
)
EPILOG = (
    "Example: forcetopo import lammps --atoms atoms.dump --contacts contacts.dump "
    "--wall-types 2 --out run.h5 (docs/import.md)"
)


def _common(parents):
    p = argparse.ArgumentParser(add_help=False, parents=list(parents))
    p.add_argument("--out", required=True, metavar="RUN.h5",
                   help="run file to write (replaced only when the import succeeds)")
    p.add_argument("--wall-types", default="", metavar="T[,T]",
                   help="particle types that are wall particles (LAMMPS 'type')")
    p.add_argument("--wall-ids", default="", metavar="A-B[,C]",
                   help="ids (or inclusive ranges) of wall particles")
    p.add_argument("--box", default=defaults.BOX_RULE, metavar="RULE|X0,X1,Y0,Y1",
                   help="the region between the walls' inner lines: 'file' (LAMMPS box "
                        "bounds, MercuryDPM domain), 'walls' (inner edges of the wall "
                        "particles, or flat walls' lines), 'particles' (outer edges of the "
                        "bulk disks), or four entries X0,X1,Y0,Y1 each a number in the "
                        "source's length unit or a rule (walls,walls,walls,particles: an open "
                        "top); default 'auto': per side the walls where there are any (the "
                        "particles' edge on a side without), else the file's box, else the "
                        "particles'")
    p.add_argument("--rho", default=None, metavar="FILE|R,R,...",
                   help="packing fraction of each snapshot (a comma list, or a file with one "
                        "number per line) instead of rho from the box (docs/model.md)")
    p.add_argument("--length-scale", default=defaults.LENGTH_SCALE,
                   metavar=f"L|{defaults.LENGTH_SCALE}",
                   help="source length of one forcetopo length unit (default: the mean bulk "
                        "diameter of the first frame, so lengths come out in d_ave)")
    p.add_argument("--force-scale", default=defaults.FORCE_SCALE,
                   metavar=f"F|{defaults.FORCE_SCALE}",
                   help="source force of one forcetopo force unit (default: the mean |F_n| "
                        "over the contacts of the first frame that has any)")
    p.add_argument("--time-scale", type=float, default=defaults.TIME_SCALE, metavar="T",
                   help="source time of one forcetopo time unit (default "
                        f"{defaults.TIME_SCALE:g}: source units)")
    p.add_argument("--dt", type=float, default=None, metavar="DT",
                   help="source time step, for time = step * dt when the files carry no time "
                        "(MercuryDPM: step = round(time / dt))")
    p.add_argument("--average", type=int, default=defaults.AVERAGE, metavar="K",
                   help="average the per-disk forces over K consecutive frames into one "
                        "snapshot, like the paper's exposure (default "
                        f"{defaults.AVERAGE}: instantaneous)")
    p.add_argument("--friction", choices=defaults.FRICTIONS, default=defaults.FRICTION,
                   help="the source's friction model, for the rattler rule of Z (kinetic: "
                        "no tangential force at rest; default: %(default)s)")
    p.add_argument("--z-tolerance", type=float, default=defaults.Z_TOLERANCE, metavar="DZ",
                   help="largest spread of z allowed, in mean diameters (default: "
                        "%(default)g); more is 3D data, refused")
    p.add_argument("--frames", default=None, metavar="SEL",
                   help="frames to import, counted from 0 in file order: indices, slices "
                        "A:B[:S] and 'last', comma-separated (e.g. 0:10, ::5, last); "
                        "default all")
    p.add_argument("--mu", type=float, default=defaults.COULOMB_MU, metavar="MU",
                   help="the source's friction coefficient, for the check |ft| <= mu |fn| "
                        "(a warning when many rows exceed it: fn and ft swapped?); default "
                        "%(default)g")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress line")
    return p


def add_parser(subparsers, parents=()):
    """Declare ``forcetopo import`` and its three formats (each with the options of
    ``parents`` and those of every format)."""
    p = subparsers.add_parser("import", parents=list(parents), help=HELP,
                              description=DESCRIPTION, epilog=EPILOG)
    sub = p.add_subparsers(dest="format", metavar="FORMAT")
    common = _common(parents)
    for fmt in IMPORT_FORMATS:
        cmd = sub.add_parser(fmt.name, parents=[common], help=fmt.help)
        for flag in fmt.inputs:
            cmd.add_argument(flag.flag, required=True, metavar=flag.metavar,
                             **({"nargs": "+"} if flag.many else {}),
                             **({"help": flag.help} if flag.help else {}))
        for flag in fmt.options:
            cmd.add_argument(flag.flag, default=None, metavar=flag.metavar,
                             **({"help": flag.help} if flag.help else {}))
        cmd.set_defaults(parser=cmd)
    return p


# ----------------------------------------------------------------------------- options


def _int_list(text: str, flag: str) -> tuple[int, ...]:
    from ..errors import InputError

    try:
        return tuple(int(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(f"{flag} {text!r}: expected whole numbers separated by commas") \
            from None


def _id_ranges(text: str) -> tuple[tuple[int, int], ...]:
    from ..errors import InputError

    out = []
    for part in (v.strip() for v in text.split(",")):
        if not part:
            continue
        lo, _, hi = part.partition("-")
        try:
            out.append((int(lo), int(hi or lo)))
        except ValueError:
            raise InputError(f"--wall-ids {text!r}: expected ids or ranges A-B separated by "
                             "commas") from None
    return tuple(out)


def _scale(text: str, flag: str, default: str):
    from ..grids import parse_positive

    if text == default:
        return None
    return parse_positive(text, not_a_number=f"{flag} {text!r}: give a number > 0 or "
                                             f"{default!r}",
                          not_positive=f"{flag} must be > 0, got {text}")


def _box(text: str):
    from ..errors import InputError

    if text in defaults.BOX_RULES:
        return text
    values = []
    for v in (p.strip() for p in text.split(",")):
        if v in defaults.BOX_RULES:
            values.append(v)
            continue
        try:
            values.append(float(v))
        except ValueError:
            values = []
            break
    if len(values) != 4:
        raise InputError(f"--box {text!r}: give {', '.join(defaults.BOX_RULES)} or "
                         "X0,X1,Y0,Y1, each a number or a rule (write --box=-1,1,-1,1 when it "
                         "starts with '-')")
    return tuple(values)


def _rho(text: str | None):
    from ..errors import InputError

    if text is None:
        return None
    if os.path.isfile(text):
        import numpy as np

        try:
            values = np.loadtxt(text, dtype=float, ndmin=1, comments="#")
        except ValueError as exc:
            raise InputError(f"--rho {text}: not one number per line ({exc})") from None
        return [float(v) for v in values.reshape(-1)]
    try:
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--rho {text!r}: give a file with one number per line or a comma "
                         "list of packing fractions") from None


def options_from_args(args):
    """The :class:`forcetopo.importers.ImportOptions` of parsed arguments."""
    from ..importers import ImportOptions

    opt = ImportOptions(
        wall_types=_int_list(args.wall_types, "--wall-types"),
        wall_ids=_id_ranges(args.wall_ids), box=_box(args.box), rho=_rho(args.rho),
        length_scale=_scale(args.length_scale, "--length-scale", defaults.LENGTH_SCALE),
        force_scale=_scale(args.force_scale, "--force-scale", defaults.FORCE_SCALE),
        time_scale=args.time_scale, dt=args.dt, average=args.average, friction=args.friction,
        z_tolerance=args.z_tolerance, mu=args.mu, frames=args.frames,
    )
    opt.check()
    return opt


def run(args) -> int:
    """Import; print what was written and any warning; return 0."""
    from .._progress import Counter
    from ..errors import InputError

    if not getattr(args, "format", None):
        raise InputError(f"forcetopo import: give a format: {', '.join(FORMATS[:-1])} or "
                         f"{FORMATS[-1]}; see forcetopo import --help")
    fmt = import_format(args.format)
    options = options_from_args(args)
    out_dir = os.path.dirname(os.path.abspath(args.out))
    if not os.path.isdir(out_dir):
        raise InputError(f"--out {args.out}: directory {out_dir} does not exist; create it")
    command = "forcetopo " + " ".join(sys.argv[1:]) if sys.argv else None
    inputs = [getattr(args, flag.dest) for flag in fmt.inputs]
    keywords = fmt.keywords(args)
    progress = Counter("import", "frames", enabled=False if args.quiet else None)
    try:
        result = fmt.load()(*inputs, args.out, options=options, command=command,
                            progress=progress, **keywords)
    finally:
        progress.close()
    for message in result.warnings:
        print(f"Warning: {message}", file=sys.stderr)
    units = result.provenance["units"]
    print(f"wrote {result.path}: {result.snapshots} snapshot(s) of N={result.n} disks from "
          f"{result.frames} frame(s) ({args.format}); length unit {units['length_scale']:.6g}, "
          f"force unit {units['force_scale']:.6g} in source units")
    return 0


__all__ = ["add_parser", "run", "options_from_args", "FORMATS"]
