"""Benchmark of ``forcetopo ensemble``: wall time, CPU utilization, cost of the reduction.

Run by hand (never from the test suite)::

    python benchmarks/ensemble.py                                   # 4 x N=2000, paper vc (~20 min on 2 cores)
    python benchmarks/ensemble.py --vc 2e-4 --rho-max 0.8           # a quick look (~1 min)

It runs one ensemble of ``--realizations`` compressions (preset poly-kinetic by default) on the
local process pool into a fresh directory and prints:

- wall time of the whole ensemble (pool start, simulations, per-snapshot measures, reduction);
- CPU utilization: CPU time of the pool processes (``resource.getrusage(RUSAGE_CHILDREN)``,
  user + system, counted once the pool has exited) over ``wall x cores``; and the same with the
  coordinator's own CPU time added;
- parallel efficiency against a peer measured in the same run: the sum over realizations of
  their own wall time (simulation + measures, timed inside each worker) over
  ``wall x workers`` (1.0 = no time lost to start-up, imbalance or the coordinator);
- the cost of the analysis as a fraction of the simulation: the per-snapshot measures
  (computed in the workers right after each simulation) and the ensemble reduction (reading
  the measures files, statistics, ρ_c, writing summary.h5 / summary.csv), each over the summed
  simulation time;
- the machine's load average before and after (the machine is shared).
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout, if not installed


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _cpu(who: int) -> float:
    usage = resource.getrusage(who)
    return usage.ru_utime + usage.ru_stime


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--realizations", type=int, default=4)
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--preset", default="poly-kinetic")
    parser.add_argument("--vc", type=float, default=2.5e-5, help="wall speed (paper: 2.5e-5)")
    parser.add_argument("--rho-max", type=float, default=0.90)
    parser.add_argument("--workers", type=int, default=None,
                        help="pool processes (default: the usable cores)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None,
                        help="ensemble directory (default: a fresh temporary one, deleted)")
    args = parser.parse_args(argv)

    from forcetopo import __version__
    from forcetopo.ensemble.local import usable_cores
    from forcetopo.ensemble.run import run_ensemble
    from forcetopo.simulate.config import build_config

    cores = usable_cores()
    workers = args.workers or cores
    config = build_config(preset=args.preset, overrides={"n": args.n, "vc": args.vc,
                                                         "rho_max": args.rho_max})
    scratch = None
    out = args.out
    if out is None:
        scratch = Path(tempfile.mkdtemp(prefix="forcetopo-bench-ensemble-"))
        out = scratch / "ens"
    if out.exists():
        log(f"{out} exists; give a new --out (the benchmark must compute every realization)")
        return 2
    load0 = os.getloadavg()
    log(f"forcetopo {__version__}, {platform.processor() or platform.machine()}, {cores} usable "
        f"cores; load average {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")
    log(f"{args.realizations} x {args.preset} N={args.n} vc={args.vc:g} rho 0.60 -> "
        f"{args.rho_max:g}, {workers} workers, into {out}")
    children0, self0 = _cpu(resource.RUSAGE_CHILDREN), _cpu(resource.RUSAGE_SELF)
    t0 = time.perf_counter()
    result = run_ensemble(config, out, realizations=args.realizations, seed=args.seed,
                          workers=workers, progress=None)
    wall = time.perf_counter() - t0
    children = _cpu(resource.RUSAGE_CHILDREN) - children0
    own = _cpu(resource.RUSAGE_SELF) - self0
    load1 = os.getloadavg()
    if not result.complete:
        log(f"ensemble incomplete: failed {result.failed}, interrupted {result.interrupted!r}")
        return 1
    sims = [r.sim_seconds for r in result.results]
    meas = [r.measures_seconds for r in result.results]
    task_wall = sum(sims) + sum(meas)
    rows = [
        ("realizations x N", f"{args.realizations} x {args.n} ({args.preset}, vc={args.vc:g}, "
                             f"rho_max={args.rho_max:g})"),
        ("workers / usable cores", f"{workers} / {cores}"),
        ("wall time", f"{wall:.1f} s ({wall / 60:.1f} min)"),
        ("simulation per realization (median, min-max)",
         f"{statistics.median(sims):.1f} s ({min(sims):.1f}-{max(sims):.1f})"),
        ("measures per realization (median)", f"{statistics.median(meas):.2f} s "
                                              f"({result.results[0].snapshots} snapshots)"),
        ("CPU utilization, pool processes", f"{children / (wall * cores):.3f} "
                                            f"({children:.1f} CPU-s)"),
        ("CPU utilization, with the coordinator", f"{(children + own) / (wall * cores):.3f} "
                                                  f"(coordinator {own:.1f} CPU-s)"),
        ("parallel efficiency (sum of task walls / (wall x workers))",
         f"{task_wall / (wall * workers):.3f}"),
        ("per-snapshot measures / simulation", f"{sum(meas) / sum(sims):.4f}"),
        ("ensemble reduction / simulation", f"{result.reduce_seconds / sum(sims):.5f} "
                                            f"({result.reduce_seconds:.2f} s)"),
        ("load average before / after (1 min)", f"{load0[0]:.2f} / {load1[0]:.2f}"),
    ]
    print("| quantity | value |\n|---|---|")
    for name, value in rows:
        print(f"| {name} | {value} |")
    print(f"\nrho_c(B0) = {result.rho_c.get('b0', float('nan')):.4f}, "
          f"rho_c(Z) = {result.rho_c.get('z', float('nan')):.4f} "
          f"({len(result.done)} realizations)")
    if scratch is not None:
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
