"""``forcetopo reproduce``: every ensemble of a budget, ρ_c uncertainties, the exported data,
the figures and the claims table (``docs/reproduction.md``)."""

from __future__ import annotations

import argparse
import shlex
import sys

from .. import defaults
from ._parser import command


#: ``forcetopo reproduce --help``: the one-line summary and the description.
HELP = "reproduce the paper: ensembles, rho_c, exported data, figures, claims"
DESCRIPTION = (
    "Run every ensemble of a budget (the four systems, the mu and rp sweeps, the size "
    "check; resumable: rerun the same command to continue), estimate rho_c with "
    "bootstrap intervals, export the reduced data (a few MB) to --data-out, draw the "
    "figures from that export and check the paper's claims (docs/reproduction.md). "
    "With --from-data DIR: only the figures and claims, from exported data. "
    "--budget convergence runs the open claims' quantities against vc and N instead, "
    "extrapolated to the paper's parameters (docs/reproduction.md, 'Convergence')."
)


def _declare(p) -> None:
    """The options of ``forcetopo reproduce``."""
    from ..reproduce.convergence import CONVERGENCE_BUDGETS
    from ..reproduce.plan import BUDGETS

    names = [*BUDGETS, *CONVERGENCE_BUDGETS]
    p.add_argument("--budget", choices=names, metavar="{" + ",".join(names) + "}",
                   help="size of the run: quick (minutes), machine (a 2-core "
                   "machine, about 1.5 h), paper (the paper's sizes; for a cluster), convergence (the "
                   "open claims against vc and N, extrapolated to the paper's; ~2 h)")
    p.add_argument("--out", "-o", metavar="DIR",
                   help="reproduction directory (ensembles and run files; large)")
    p.add_argument("--data-out", metavar="DIR",
                   help="exported data directory (default data/reproduction/BUDGET)")
    p.add_argument("--figures-out", metavar="DIR",
                   help="figures directory (default OUT/figures)")
    p.add_argument("--from-data", metavar="DIR",
                   help="redraw figures and claims from an exported data directory (e.g. "
                   "data/reproduction/machine) without running anything")
    p.add_argument("--workers", "-j", type=int, default=None, metavar="K",
                   help="local worker processes (default: the usable cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler's workers instead (they must see --out)")
    p.add_argument("--seed", type=int, default=defaults.SEED, metavar="K",
                   help="root seed of every ensemble and of the bootstrap (default "
                   f"{defaults.SEED})")
    p.add_argument("--resamples", type=int, default=defaults.RESAMPLES, metavar="K",
                   help=f"bootstrap resamples of rho_c per ensemble (default {defaults.RESAMPLES})")
    p.add_argument("--no-figures", action="store_true", help="do not draw the figures")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")


add_parser = command("reproduce", _declare, help=HELP, description=DESCRIPTION)


def _say(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _command(argv: list[str]) -> str:
    if len(argv) > 1 and argv[1] == "reproduce":
        return "forcetopo " + " ".join(shlex.quote(a) for a in argv[1:])
    return "forcetopo reproduce ..."


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo reproduce``."""
    from ..errors import InputError

    if args.from_data is not None:
        given = [f for f, v in (("--budget", args.budget), ("--out", args.out),
                                ("--data-out", args.data_out), ("--scheduler", args.scheduler),
                                ("--workers", args.workers)) if v is not None]
        if given:
            raise InputError(f"--from-data redraws from exported data and runs nothing; drop "
                             f"{', '.join(given)}")
        from ..reproduce.pipeline import redraw

        outcome = redraw(args.from_data, figures_out=args.figures_out,
                         figures=not args.no_figures, say=_say)
        return _report(outcome, args)
    if args.budget is None or args.out is None:
        missing = " and ".join(f for f, v in (("--budget", args.budget), ("--out", args.out))
                               if v is None)
        raise InputError(f"give {missing} (e.g. forcetopo reproduce --budget quick --out "
                         "runs/quick), or --from-data DIR to redraw from exported data")
    if args.resamples < 0:
        raise InputError(f"--resamples must be >= 0, got {args.resamples}")
    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers must be >= 1, got {args.workers}")
    from pathlib import Path

    from ..reproduce.pipeline import check_inputs, default_data_dir, reproduce
    from ..reproduce.plan import budget_by_name, budget_lines
    from ._cluster import connect_scheduler

    from ..reproduce.convergence import is_convergence_budget

    if is_convergence_budget(args.budget):
        return _run_convergence(args)
    budget = budget_by_name(args.budget)
    check_inputs(budget, args.out,
                 args.data_out if args.data_out is not None else default_data_dir(budget),
                 None if args.no_figures else
                 (args.figures_out if args.figures_out is not None
                  else Path(args.out) / "figures"))
    client = connect_scheduler(args)
    for line in budget_lines(budget, _workers(args, client)):
        _say(line)
    if budget.name == "paper" and client is None:
        _say("Warning: the paper budget is for a cluster (--scheduler); on a local pool it "
             "takes days")
    try:
        outcome = reproduce(budget, args.out, data_out=args.data_out,
                            figures_out=args.figures_out, workers=args.workers, client=client,
                            seed=args.seed, figures=not args.no_figures,
                            resamples=args.resamples, progress=False if args.quiet else None,
                            command=_command(sys.argv), say=_say)
    finally:
        if client is not None:
            client.close()
    return _report(outcome, args)


def _workers(args, client) -> int:
    if client is not None:
        return max(1, len(client.scheduler_info().get("workers", {})))
    from ..ensemble.local import usable_cores

    return args.workers or usable_cores()


def _run_convergence(args: argparse.Namespace) -> int:
    """``forcetopo reproduce --budget convergence``: the study, its export and figures."""
    from ..reproduce.convergence import (CONVERGENCE_BUDGETS, check_convergence_inputs,
                                         convergence_lines, reproduce_convergence)
    from ._cluster import connect_scheduler

    budget = CONVERGENCE_BUDGETS[args.budget]
    check_convergence_inputs(budget, args.out, args.data_out, args.figures_out,
                             figures=not args.no_figures)
    client = connect_scheduler(args)
    for line in convergence_lines(budget, _workers(args, client)):
        _say(line)
    try:
        outcome = reproduce_convergence(
            budget, args.out, data_out=args.data_out, figures_out=args.figures_out,
            workers=args.workers, client=client, seed=args.seed,
            figures=not args.no_figures, replicates=args.resamples,
            progress=False if args.quiet else None, command=_command(sys.argv), say=_say)
    finally:
        if client is not None:
            client.close()
    return _report(outcome, args)


def _claims_text(claims) -> str:
    width = max((len(c.id) for c in claims), default=10)
    lines = []
    for i, c in enumerate(claims, 1):
        lines.append(f"{i:>3}  {c.verdict:<8}  {c.id:<{width}}  {c.measured}")
        lines.append(f"     {'':<8}  {c.reason}")
    kinds = ("agree", "disagree", "not yet", "not tested")
    counts = {v: sum(c.verdict == v for c in claims) for v in kinds}
    lines.append("claims: " + ", ".join(f"{counts[v]} {v}" for v in kinds
                                        if counts[v] or v != "not tested"))
    return "\n".join(lines)


def _report(outcome, args) -> int:
    """Claims table and what was written (stdout); problems on stderr; the exit code."""
    if outcome.interrupted:
        print(f"Interrupted by {outcome.interrupted}: finished realizations are kept and the "
              f"running ones checkpointed; continue with: {_command(sys.argv)}",
              file=sys.stderr)
        return 143 if outcome.interrupted == "SIGTERM" else 130
    print("\n".join(outcome.convergence) if outcome.convergence else
          _claims_text(outcome.claims))
    if outcome.additivity:
        print("\nadditivity test (the convergence model at the paper's N and vc against the "
              "paper-point export):\n" + "\n".join(outcome.additivity))
    if outcome.out is not None:
        print(f"ensembles: {outcome.out}")
    if outcome.rho_c_csv is not None:
        print(f"rho_c with 68 % bootstrap intervals: {outcome.rho_c_csv}")
    if outcome.exported:
        print(f"exported data: {outcome.data_dir} ({len(outcome.exported)} files, "
              f"{outcome.export_bytes / 1e6:.2f} MB; "
              + ("convergence.json, points.csv, extrapolation.csv)" if outcome.convergence
                 else "claims.json, rho_c.csv, reproduction.json)"))
    if outcome.figures_dir is not None:
        print(f"figures: {outcome.figures_dir} ({len(outcome.figures)} files"
              + (f"; skipped: {', '.join(sorted(outcome.figures_skipped))}"
                 if outcome.figures_skipped else "") + ")")
    if outcome.failed:
        print(f"Error: {outcome.failed} realization(s) failed for good; the summaries, figures "
              f"and claims use the others (see each ensemble's manifest.json); fix the cause "
              f"and rerun {_command(sys.argv)}", file=sys.stderr)
        return 1
    if outcome.figures_dir is not None and not outcome.figures:
        print("Error: no figure could be drawn ("
              + "; ".join(f"{k}: {v}" for k, v in outcome.figures_skipped.items())[:300]
              + ")", file=sys.stderr)
        return 1
    return 0
