"""``forcetopo ensemble``: run N realizations (local pool or Dask) and reduce them."""

from __future__ import annotations

import argparse
import shlex
import sys

from .. import defaults
from ._parser import command
from .simulate import _CHOICE_FIELDS, _INT_FIELDS, FIELD_HELP, add_field_flags, overrides_from_args

#: Parameter flags of ``simulate`` that an ensemble takes too (``--seed`` is the root seed).
ENSEMBLE_FIELDS = {k: v for k, v in FIELD_HELP.items() if k != "seed"}


#: ``forcetopo ensemble --help``: the one-line summary and the description.
HELP = "run N realizations (local processes or a Dask cluster) and reduce them"
DESCRIPTION = (
    "Run independent realizations of a compression (seeds derived from --seed), "
    "measure every snapshot, and write ensemble means and standard deviations on a "
    "common (rho, F) grid to OUT/summary.h5 and OUT/summary.csv (docs/ensemble.md). "
    "Rerunning the same command skips finished realizations and resumes interrupted "
    "ones."
)


def _declare(p) -> None:
    """The options of ``forcetopo ensemble``."""
    p.add_argument("--out", "-o", metavar="DIR", required=True,
                   help="ensemble directory (created; one run file per realization)")
    p.add_argument("--preset", metavar="NAME",
                   help="poly-kinetic, poly-static, mono-static or mono-kinetic")
    p.add_argument("--config", metavar="FILE.toml", help="TOML file of parameters (name = value)")
    p.add_argument("--realizations", "-r", type=int, default=defaults.REALIZATIONS, metavar="K",
                   help=f"number of realizations (default {defaults.REALIZATIONS}, as in the "
                   "paper)")
    p.add_argument("--seed", type=int, default=defaults.SEED, metavar="K",
                   help="root seed; realization seeds are spawned from it (default "
                   f"{defaults.SEED})")
    p.add_argument("--workers", "-j", type=int, default=None, metavar="K",
                   help="local worker processes (default: the usable cores)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on this Dask scheduler's workers instead (they must see --out; "
                   "pip install 'forcetopo[cluster]')")
    p.add_argument("--retries", type=int, default=defaults.RETRIES, metavar="K",
                   help=f"further attempts after a realization fails (default {defaults.RETRIES})")
    p.add_argument("--sweep", metavar="KEY=V1,V2,...",
                   help="one ensemble per value of a parameter, in OUT/KEY=V/ (e.g. rp=0.1,0.2)")
    p.add_argument("--thresholds", metavar="START:STOP:STEP|T1,T2,...",
                   help=f"force thresholds F/<F>, a list is sorted (default {defaults.THRESHOLDS})")
    p.add_argument("--resolution", type=float, default=defaults.RESOLUTION, metavar="X",
                   help="force-image resolution [pixels per d_ave] (default "
                   f"{defaults.RESOLUTION:g})")
    p.add_argument("--min-hole-area", type=int, default=None, metavar="K",
                   help="smallest hole counted in B1 [pixels] (default: for the resolution)")
    p.add_argument("--flush-seconds", type=float, default=defaults.FLUSH_SECONDS, metavar="S",
                   help="least time between rewrites of each run file; a killed worker loses "
                   f"at most this much (default {defaults.FLUSH_SECONDS:g})")
    p.add_argument("--hang-seconds", type=float, default=None, metavar="S",
                   help="a realization without progress for this long is hung: its worker is "
                   "ended and it resumes elsewhere, charged an attempt (default: from its "
                   "expected cost, at least 300)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")
    add_field_flags(p.add_argument_group("parameters of every realization (see docs/simulate.md)"),
                    ENSEMBLE_FIELDS)


add_parser = command("ensemble", _declare, help=HELP, description=DESCRIPTION)


def parse_sweep(text: str) -> tuple[str, list]:
    """``"rp=0.1,0.2"`` -> ``("rp", [0.1, 0.2])`` (ints for integer fields), or InputError."""
    from ..errors import InputError

    key, sep, values = text.partition("=")
    key = key.strip().replace("-", "_")
    if not sep or not key or not values.strip():
        raise InputError(f"--sweep {text!r} is malformed; give KEY=V1,V2,... (e.g. rp=0.1,0.2)")
    if key in _CHOICE_FIELDS:
        parsed = [v.strip() for v in values.split(",")]
        bad = [v for v in parsed if v not in _CHOICE_FIELDS[key]]
        if bad:
            raise InputError(f"--sweep {text!r}: {bad[0]!r} is not a value of {key}; choose "
                             f"from {', '.join(_CHOICE_FIELDS[key])}")
        return key, parsed
    kind = int if key in _INT_FIELDS else float
    try:
        parsed = [kind(v) for v in values.split(",")]
    except ValueError:
        raise InputError(f"--sweep {text!r}: the values of {key} must be "
                         + ("integers" if kind is int else "numbers")) from None
    return key, parsed


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo ensemble``."""
    from ..ensemble.run import run_ensemble, run_sweep, sweep_configs
    from ..grids import parse_grid
    from ._cluster import connect_scheduler
    from ..simulate.config import build_config

    overrides = overrides_from_args(args)
    overrides.pop("seed", None)
    thresholds = (parse_grid(args.thresholds, name="--thresholds", example=defaults.THRESHOLDS)
                  if args.thresholds is not None else None)
    client = connect_scheduler(args)
    if client is not None and not client.scheduler_info().get("workers"):
        print(f"Warning: the scheduler at {args.scheduler} has no workers yet; the "
              f"realizations wait until some connect (dask worker {args.scheduler} "
              "--nthreads 1)", file=sys.stderr)
    common = dict(realizations=args.realizations, seed=args.seed, workers=args.workers,
                  client=client, retries=args.retries, thresholds=thresholds,
                  resolution=args.resolution, min_hole_area=args.min_hole_area,
                  flush_seconds=args.flush_seconds, progress=False if args.quiet else None,
                  hang_seconds=args.hang_seconds)
    try:
        if args.sweep:
            key, values = parse_sweep(args.sweep)
            configs = sweep_configs(key, values, preset=args.preset, toml=args.config,
                                    overrides=overrides)
            result = run_sweep(configs, args.out, key=key, **common)
            members = result.members
        else:
            config = build_config(preset=args.preset, toml=args.config, overrides=overrides)
            members = [run_ensemble(config, args.out, **common)]
    finally:
        if client is not None:
            client.close()
    return _report(members, args)


def _report(members, args) -> int:
    """Print one line per ensemble (stdout); problems on stderr; the exit code."""
    command = "forcetopo ensemble " + " ".join(shlex.quote(a) for a in sys.argv[2:]) \
        if len(sys.argv) > 2 and sys.argv[1] == "ensemble" else "the same command"
    nan = float("nan")
    stopped = next((m.interrupted for m in members if m.interrupted), "")
    for m in members:
        line = (f"{m.out}: {len(m.done)}/{m.realizations} realizations done "
                f"({len(m.skipped)} before this run)")
        if m.summary is not None:
            line += (f"; {m.summary}: rho_c(B0)={_fmt(m.rho_c.get('b0', nan))}, "
                     f"rho_c(Z)={_fmt(m.rho_c.get('z', nan))}")
        print(line)
    if stopped:
        done = sum(len(m.done) for m in members)
        total = sum(m.realizations for m in members)
        running = ("the ones already running on the cluster finish there (Dask cannot stop "
                   "them)" if args.scheduler else "the running ones checkpointed")
        print(f"Interrupted by {stopped}: {done} of {total} realizations done, {running}; "
              f"continue with: {command}", file=sys.stderr)
        return 143 if stopped == "SIGTERM" else 130
    failed = [(m, i, msg) for m in members for i, msg in sorted(m.failed.items())]
    if failed:
        m0, i0, msg0 = failed[0]
        msg0 = " ".join(str(msg0).split())  # one line, whatever the exception's text holds
        which = ", ".join(f"{m.out.name}/r{i:04d}" if len(members) > 1 else str(i)
                          for m, i, _ in failed)
        if all(m.summary is not None for m in members if m.failed):
            uses = "the summary uses the others"
        elif any(m.summary is not None for m in members):
            uses = "ensembles with no finished realization have no summary"
        else:
            uses = "no realization finished, so no summary was written"
        print(f"Error: {len(failed)} realization{'s' if len(failed) > 1 else ''} failed ({which}"
              f"; first: {msg0}); {uses}, the manifest records the failures; fix the cause "
              f"and rerun {command}", file=sys.stderr)
        return 1
    return 0


def _fmt(value: float) -> str:
    return "nan" if value != value else f"{value:.4f}"
