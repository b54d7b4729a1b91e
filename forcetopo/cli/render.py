"""``forcetopo render``: synthetic photoelastic photos from a run file or from disks and contacts
CSVs (``docs/render.md``)."""

from __future__ import annotations

import argparse
import sys

from .. import defaults
from ._parser import command
from ._photo_flags import add_index_base_flag


#: ``forcetopo render --help``: the one-line summary, the description and the example.
HELP = "synthetic photoelastic photos (PNG) from a run file or disks + contacts CSVs"
DESCRIPTION = (
    "Render what a polariscope would show: each disk's stress from its contact forces "
    "(sum of Flamant solutions), the intensity sin^2(pi (s1 - s2) / fsigma) (dark "
    "field) or cos^2 (light field), then blur, noise and gamma. INPUT is a forcetopo "
    "run file (FILE.h5: every snapshot; FILE.h5:K: snapshot K), which also writes the "
    "truth NAME.disks.csv and NAME.contacts.csv, or a disks CSV x,y,r [pixels] with "
    "--contacts i,j,fn,ft[,angle] [N, rad]. Writes OUT/NAME.png and OUT/NAME.json "
    "(parameters); rerunning skips photos already made with the same parameters."
)
EPILOG = (
    "Examples: forcetopo render run.h5:-1 --px-per-diameter 60 --noise 0.02 "
    "--seed 1 --out photos/ ; forcetopo render disks.csv --contacts contacts.csv "
    "--m-per-px 4.375e-5 --fsigma 140 --out photos/"
)


def _declare(p) -> None:
    """The options of ``forcetopo render``."""
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="run file (FILE.h5 or FILE.h5:K) or disks CSV x,y,r [pixels]")
    p.add_argument("--out", "-o", metavar="DIR", required=True, help="output directory")
    g = p.add_argument_group("disks and contacts CSVs")
    g.add_argument("--contacts", metavar="CSV",
                   help="contacts i,j,fn,ft[,angle]: 0-based rows of the disks file, j = -1 a "
                        "boundary contact (then angle [rad] is needed), forces [N]; '{stem}' "
                        "is replaced by the disks file's name without extension")
    add_index_base_flag(g, "; also the base of the disks CSVs written from a run file")
    g.add_argument("--m-per-px", type=float, metavar="S",
                   help="scale [m per pixel] (needed with CSVs; run files: --diameter-m / "
                        "--px-per-diameter)")
    g.add_argument("--size", metavar="WxH", help="image size [pixels] (default: the disks' "
                                                 "extent)")
    g = p.add_argument_group("run files (lengths in mean diameters, model force units)")
    g.add_argument("--px-per-diameter", type=float, default=defaults.RENDER_PX_PER_DIAMETER,
                   metavar="P",
                   help="pixels per mean diameter (default %(default)s)")
    g.add_argument("--diameter-m", type=float, default=defaults.RENDER_DIAMETER_M, metavar="D",
                   help="metres per mean diameter (default %(default)s)")
    g.add_argument("--force-unit", type=float, metavar="N",
                   help="newtons per model force unit (default: the mean contact normal force "
                        "gives --mean-order fringes at a disk centre)")
    g.add_argument("--mean-order", type=float, default=defaults.RENDER_MEAN_ORDER, metavar="X",
                   help="with the automatic force unit: fringe order 8F/(pi D fsigma) at the "
                        "centre of a mean disk under the mean contact force (default "
                        "%(default)s)")
    g.add_argument("--tangential", choices=defaults.TANGENTIAL_MODES,
                   default=defaults.TANGENTIAL,
                   help="signs of the stored tangential force magnitudes: chosen to balance "
                        "each disk (default), none (normal forces only), or all positive")
    g.add_argument("--balance", action="store_true",
                   help="replace the forces by the nearby ones in exact force and torque "
                        "balance on every disk, fn >= 0 (a truth a balance-imposing solver can "
                        "recover exactly)")
    g = p.add_argument_group("optics and camera")
    g.add_argument("--fsigma", default=defaults.RENDER_FSIGMA, metavar="F[,F2,F3]",
                   help="stress-optic coefficient [N/m]; three values make an RGB photo "
                        "(default %(default)s)")
    g.add_argument("--field", choices=defaults.POLARISCOPE_FIELDS,
                   default=defaults.POLARISCOPE_FIELD,
                   help="polariscope field (default %(default)s)")
    g.add_argument("--gain", type=float, default=defaults.RENDER_GAIN,
                   help="disk pixel = offset + gain * intensity (default "
                        f"{defaults.RENDER_GAIN:g})")
    g.add_argument("--offset", type=float, default=defaults.RENDER_OFFSET,
                   help=f"(default {defaults.RENDER_OFFSET:g})")
    g.add_argument("--background", type=float, default=None,
                   help="value outside the disks (default: that of unloaded material, "
                        "--offset in a dark field, --offset + --gain in a light field)")
    g.add_argument("--blur", type=float, default=defaults.OPTICS_BLUR, metavar="SIGMA",
                   help=f"Gaussian blur [pixels] (default {defaults.OPTICS_BLUR:g})")
    g.add_argument("--noise", type=float, default=defaults.RENDER_NOISE, metavar="SD",
                   help="additive Gaussian noise, after the blur (default "
                        f"{defaults.RENDER_NOISE:g})")
    g.add_argument("--seed", type=int, default=defaults.SEED,
                   help=f"seed of the noise (default {defaults.SEED})")
    g.add_argument("--gamma", type=float, default=defaults.RENDER_GAMMA,
                   help=f"stored value = v^(1/gamma) (default {defaults.RENDER_GAMMA:g})")
    g.add_argument("--supersample", type=int, default=defaults.RENDER_SUPERSAMPLE,
                   metavar="S", help="S x S samples per pixel (default "
                                     f"{defaults.RENDER_SUPERSAMPLE}: the pixel centre)")
    g.add_argument("--legacy", action="store_true",
                   help="PeGS's stress engine before its 2023 fix (wrong fringes for "
                        "tangential forces; only to match images made with it)")
    g.add_argument("--bits", type=int, choices=defaults.PNG_BITS, default=defaults.RENDER_BITS,
                   help="PNG bit depth (default %(default)s)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


add_parser = command("render", _declare, help=HELP, description=DESCRIPTION,
                     epilog=EPILOG)


def _fsigma(text: str):
    from ..errors import InputError

    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, 3):
        raise InputError(f"--fsigma {text!r}: give one number [N/m] or three (R,G,B), e.g. "
                         "--fsigma 140 or --fsigma 120,140,170")
    return values[0] if len(values) == 1 else tuple(values)


def _size(text: str | None):
    from ..errors import InputError

    if text is None:
        return None
    try:
        width, height = (int(v) for v in text.lower().split("x"))
        if width < 1 or height < 1:
            raise ValueError
    except ValueError:
        raise InputError(f"--size {text!r}: give WIDTHxHEIGHT in pixels, e.g. --size "
                         "900x840") from None
    return height, width


def _is_run_file(spec: str) -> bool:
    from ..photo.render.files import parse_run_spec

    path, _ = parse_run_spec(spec)
    return path.lower().endswith((".h5", ".hdf5", ".hdf"))


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo render``."""
    from ..errors import InputError
    from ..photo.render.image import Optics
    from ._photo_flags import check_out_dir, out_write_error

    fsigma = _fsigma(args.fsigma)
    shape = _size(args.size)
    runs = [s for s in args.inputs if _is_run_file(s)]
    tables = [s for s in args.inputs if not _is_run_file(s)]
    if tables and not args.contacts:
        raise InputError(f"{tables[0]}: a disks CSV needs --contacts CSV (i,j,fn,ft[,angle])")
    if tables and args.m_per_px is None:
        raise InputError("disks CSVs need the scale: give --m-per-px S [m per pixel]")
    if runs and args.m_per_px is not None:
        raise InputError("with a run file the scale is --diameter-m / --px-per-diameter; "
                         "drop --m-per-px")
    if runs and shape is not None:
        raise InputError("with a run file the image size follows from --px-per-diameter; "
                         "drop --size")
    if args.contacts and not tables:
        raise InputError("--contacts goes with a disks CSV input, not a run file")
    if "{stem}" not in (args.contacts or "") and len(tables) > 1:
        raise InputError("several disks CSVs need one contacts file each: put '{stem}' in "
                         "--contacts")

    def optics(m_per_px):
        return Optics(fsigma=fsigma, m_per_px=m_per_px, field=args.field, gain=args.gain,
                      offset=args.offset, background=args.background, blur=args.blur,
                      noise=args.noise, gamma=args.gamma, supersample=args.supersample,
                      legacy=args.legacy)

    if tables:
        optics(args.m_per_px)  # bad optics fail before anything is written
    check_out_dir(args.out)
    try:
        total = _render_all(args, runs, shape, optics)
    except OSError as exc:
        raise out_write_error(args.out, exc) from None
    message = f"{len(total.written)} photo(s) written to {args.out}"
    if total.skipped:
        message += f", {len(total.skipped)} already up to date"
    print(message)
    if total.signal:
        print(f"Stopped by {total.signal}; rerun the same command to render the rest.",
              file=sys.stderr)
        return 143 if total.signal == "SIGTERM" else 130
    return 0


def _render_all(args, runs, shape, optics):
    """Render every input in turn; stop after one that was stopped by a signal."""
    from pathlib import Path

    from ..photo.render.files import RenderSummary, render_csv_files, render_run_file

    total = RenderSummary()
    for spec in args.inputs:
        if spec in runs:
            summary = render_run_file(
                spec, args.out, optics, px_per_diameter=args.px_per_diameter,
                diameter_m=args.diameter_m, force_unit=args.force_unit,
                mean_order=args.mean_order, tangential=args.tangential,
                balance=args.balance, seed=args.seed,
                bits=args.bits, index_base=args.centers_index_base,
                progress=False if args.quiet else None)
        else:
            contacts = args.contacts.replace("{stem}", Path(spec).stem)
            summary = render_csv_files(spec, contacts, args.out, optics(args.m_per_px),
                                       shape=shape, index_base=args.centers_index_base,
                                       seed=args.seed, bits=args.bits)
        total.written += summary.written
        total.skipped += summary.skipped
        if summary.signal:
            total.signal = summary.signal
            break
    return total
