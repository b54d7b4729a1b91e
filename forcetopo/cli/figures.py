"""``forcetopo figures``: draw the paper's figures from ensemble outputs (docs/figures.md)."""

from __future__ import annotations

import sys

from .. import defaults
from ._parser import command


#: ``forcetopo figures --help``: the one-line summary and the description.
HELP = "draw the paper's Figures 1-6 and the rho_c study from ensembles"
DESCRIPTION = (
    "Draw analogs of the paper's figures (PNG and PDF) from ensemble directories: "
    "ensembles (holding summary.h5), sweeps, or a whole reproduction directory, "
    "searched recursively. A figure whose data is absent is skipped with the reason "
    "(docs/figures.md)."
)


def _declare(p) -> None:
    """The options of ``forcetopo figures``."""
    p.add_argument("inputs", nargs="+", metavar="DIR",
                   help="ensemble, sweep or reproduction directories")
    p.add_argument("--out", "-o", metavar="DIR", required=True,
                   help="output directory (created); fig1.png, fig1.pdf, ..., rho_c.pdf")
    p.add_argument("--format", default=defaults.FIGURE_FORMATS, metavar="FMT[,FMT]",
                   help=f"figure formats (default {defaults.FIGURE_FORMATS})")
    p.add_argument("--only", metavar="NAME[,NAME]",
                   help="figures to draw: 1,2,3,4,5,6,rho_c and the persistence figures "
                        "pd_diagrams,pd_complexes,pd_rate,pd_total (default all)")
    p.add_argument("--system", metavar="PRESET",
                   help=f"system of Figs. 1-3 and pd_diagrams, pd_complexes (default "
                        f"{defaults.FIGURE_SYSTEM}, the paper's; e.g. "
                        "poly-static, mono-static, mono-kinetic)")


add_parser = command("figures", _declare, help=HELP, description=DESCRIPTION)


def run(args) -> int:
    """Draw the figures. Exit 0 if at least one was written and none failed; 1 if a figure
    failed unexpectedly (the others are still drawn; ``--debug`` raises instead); an
    InputError (exit 2) if none could be drawn for lack of data."""
    from ..errors import InputError
    from ..figures.draw import draw_figures, parse_formats, parse_only

    only = parse_only(args.only)          # bad options fail before any summary is read
    formats = parse_formats(args.format)

    from .._atomic import staged_outputs
    from ._photo_flags import check_out_dir

    check_out_dir(args.out)  # a file in the way is bad input (exit 2), before any drawing
    lines = []  # stdout's lines, printed once the figures are in place

    def report(name, status, detail):
        if status == "written":
            lines.extend(f"wrote {stage.final(path)}" for path in detail)
        elif status == "skipped":
            lines.append(f"skipped {detail}")
        else:
            print(f"Error: {detail} (rerun with --debug for the traceback)", file=sys.stderr)

    # the figures land as a set: all of this run's or, on a failure, all the old ones (the
    # figures it does not draw, e.g. outside --only, stay)
    with staged_outputs(args.out, "figures", prune=False) as stage:
        result = draw_figures(args.inputs, stage.path, formats=formats, only=only,
                              progress=report, keep_going=not getattr(args, "debug", False),
                              system=getattr(args, "system", None))
        if not result.written and not result.failed:
            print("\n".join(lines + [""]), end="")  # the skips, each with its reason
            reasons = "; ".join(result.skipped.values())
            raise InputError(f"no figure drawn ({reasons}); give directories holding the "
                             "ensembles these figures need")
    print("\n".join(lines + [""]), end="")
    sys.stdout.flush()
    return 1 if result.failed else 0


__all__ = ["add_parser", "run"]
