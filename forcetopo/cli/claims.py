"""``python -m forcetopo.cli.claims DIR`` (also ``python -m forcetopo.reproduce.claims``): the
paper's claims checked on a reproduction directory, the table printed, optionally written to
``claims.json`` and filled into a markdown file (:mod:`forcetopo.reproduce.claims`)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..ensemble.layout import CONVERGENCE_JSON, SUMMARY_H5
from ..errors import InputError
from ..reproduce.claims_markdown import MARK_END, MARK_START

__all__ = ["main"]


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m forcetopo.reproduce.claims DIR [--json OUT] [--fill FILE.md]
    [--convergence DIR] [--paper-point DIR]``."""
    import argparse
    import sys

    p = argparse.ArgumentParser(prog="python -m forcetopo.reproduce.claims",
                                description="Check the paper's claims on a reproduction "
                                "directory (run or exported data) and print the table.")
    p.add_argument("dir", help="reproduction directory or data/reproduction/<budget>/")
    p.add_argument("--json", metavar="FILE", help="also write claims.json here")
    p.add_argument("--fill", metavar="FILE.md",
                   help=f"replace the {MARK_START} ... {MARK_END} section of FILE.md (with the "
                   "column 'at the paper's parameters'), its <!-- convergence --> section, "
                   "its <!-- timings --> section and its <!-- additivity --> section (writing "
                   "additivity.csv and "
                   "additivity.json into the paper-point export) if it has them")
    p.add_argument("--convergence", metavar="DIR",
                   help="a convergence study's export for the column 'at the paper's "
                   "parameters' (default: a convergence directory next to DIR, if it holds "
                   "convergence.json; without one the column says 'not run')")
    p.add_argument("--paper-point", metavar="DIR",
                   help="a paper-point export for the column 'measured at the paper's N and "
                   "vc' and the additivity test (default: a paper-point directory next to "
                   "DIR, if it holds summaries and is not DIR itself)")
    args = p.parse_args(argv)
    try:
        from ..reproduce.claims import evaluate_claims
        from ..reproduce.claims_json import write_claims_json
        from ..reproduce.claims_markdown import (additivity_section, claims_table, fill_markdown,
                                                 measured_column)
        from ..reproduce.convergence_claims import (SECTION_END, SECTION_START,
                                                    convergence_section, paper_column)
        from ..reproduce.convergence_file import export_wall_rows, read_convergence

        claims = evaluate_claims([args.dir])
        source = (Path(args.convergence) if args.convergence else
                  Path(args.dir).resolve().parent / "convergence")
        doc = (read_convergence(source) if args.convergence or
               (source / CONVERGENCE_JSON).exists() else None)
        ids = [c.id for c in claims]
        walls, study_walls = export_wall_rows(args.dir), (export_wall_rows(source) if doc else None)
        if doc and walls != study_walls:
            column = dict.fromkeys(ids, f"not run on {walls} wall rows (the convergence "
                                   f"study's export is on {study_walls} rows)")
        else:
            column = paper_column(doc, ids, source if doc else None) if args.fill or doc \
                else None
        point_dir = _paper_point_dir(args.dir, args.paper_point)
        measured = None
        if point_dir is not None:
            point_walls = export_wall_rows(point_dir)
            if point_walls is None:
                raise InputError(f"no summary.h5 under {str(point_dir)!r}; give the paper-point "
                                 "export (forcetopo reproduce --budget paper-point writes it)")
            measured = (measured_column(evaluate_claims([point_dir]), ids)
                        if point_walls == walls else
                        dict.fromkeys(ids, f"not run on {walls} wall rows (the paper-point "
                                      f"export is on {point_walls} rows)"))
        table = claims_table(claims, column, measured)
        if args.json:
            write_claims_json(claims, args.json, source=str(args.dir))
        if args.fill:
            fill_markdown(args.fill, table)
            text = Path(args.fill).read_text(encoding="utf-8")
            if SECTION_START in text:
                fill_markdown(args.fill, convergence_section(doc), start=SECTION_START,
                              end=SECTION_END)
            from ..reproduce.additivity import SECTION_END as A_END, SECTION_START as A_START

            if A_START in text:
                fill_markdown(args.fill, additivity_section(source if doc else None, point_dir),
                              start=A_START, end=A_END)
            from ..reproduce.timings import (SECTION_END as T_END, SECTION_START as T_START,
                                             timings_section)

            if T_START in text:
                exports = ([args.dir] + ([source] if doc else [])
                           + ([point_dir] if point_dir else []))
                fill_markdown(args.fill, timings_section(exports), start=T_START, end=T_END)
    except InputError as exc:
        print(f"Error: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(table)
    return 0


def _paper_point_dir(directory: str | Path, given: str | None) -> Path | None:
    """The paper-point export given, or the ``paper-point`` directory next to ``directory``
    if it holds summaries and is not ``directory`` itself; None otherwise."""
    if given:
        return Path(given)
    candidate = Path(directory).resolve().parent / "paper-point"
    if candidate == Path(directory).resolve() or not candidate.is_dir():
        return None
    return candidate if any(candidate.rglob(SUMMARY_H5)) else None


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
