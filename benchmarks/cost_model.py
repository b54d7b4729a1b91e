"""One realization of each system run end to end, against the ensembles' cost model.

``forcetopo.ensemble.heartbeat.expected_seconds`` predicts the core seconds of one
realization (simulation plus measures); ``forcetopo reproduce`` sums it over a budget's plan
for its start message, and the hang timeout is a fraction of it. This script runs one
realization per system with ``forcetopo ensemble --realizations 1 --workers 1`` (a fresh
process each, one after another) and reports its CPU time (user + system of the process and
its children) beside the model's figure::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/cost_model.py --out DIR \\
        [--systems poly-static poly-kinetic mono-static mono-kinetic] [--n 2000] \\
        [--vc 2.5e-5] [--seed 7] [--json report.json]

The split into simulation and measures is the run file's wall-time split (``sim_seconds``,
``measures_seconds`` of ``r0000.measures.h5``) applied to the CPU time: on a shared machine the
wall times are longer than the CPU times, their ratio much less so. A directory that already
holds a finished realization is measured again from scratch (it is removed first).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

SYSTEMS = ("poly-static", "poly-kinetic", "mono-static", "mono-kinetic")


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run_one(system: str, out: Path, n: int, vc: float, seed: int) -> dict:
    """Run one realization of ``system`` into ``out / system``; its CPU and wall times [s]."""
    import h5py

    from forcetopo.ensemble.heartbeat import expected_seconds

    target = out / system
    shutil.rmtree(target, ignore_errors=True)
    command = [sys.executable, "-m", "forcetopo", "ensemble", "--out", str(target),
               "--preset", system, "--n", str(n), "--vc", repr(vc), "--realizations", "1",
               "--workers", "1", "--seed", str(seed), "--quiet"]
    cpu0, wall0 = _children_cpu(), time.perf_counter()
    subprocess.run(command, check=True, env={**os.environ, "OMP_NUM_THREADS": "1",
                                               "NUMBA_NUM_THREADS": "1"})
    cpu, wall = _children_cpu() - cpu0, time.perf_counter() - wall0
    with h5py.File(target / "r0000.measures.h5", "r") as f:
        sim_wall = float(f.attrs["sim_seconds"])
        measures_wall = float(f.attrs["measures_seconds"])
    share = sim_wall / max(sim_wall + measures_wall, 1e-12)
    model = expected_seconds({"n": n, "vc": vc})
    return {"system": system, "n": n, "vc": vc, "seed": seed, "cpu_seconds": cpu,
            "wall_seconds": wall, "sim_wall_seconds": sim_wall,
            "measures_wall_seconds": measures_wall, "sim_cpu_seconds": cpu * share,
            "measures_cpu_seconds": cpu * (1.0 - share), "model_seconds": model,
            "load_average": os.getloadavg()[0]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, required=True, help="directory of the ensembles")
    parser.add_argument("--systems", nargs="+", default=list(SYSTEMS), choices=SYSTEMS)
    parser.add_argument("--n", type=int, default=2000)
    parser.add_argument("--vc", type=float, default=2.5e-5)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--json", type=Path, help="write the rows here")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f"{'system':<14}{'CPU [s]':>9}{'sim':>8}{'measures':>10}{'model':>8}"
          f"{'CPU/model':>11}{'wall [s]':>10}{'load':>6}")
    for system in args.systems:
        row = run_one(system, args.out, args.n, args.vc, args.seed)
        rows.append(row)
        print(f"{system:<14}{row['cpu_seconds']:9.1f}{row['sim_cpu_seconds']:8.1f}"
              f"{row['measures_cpu_seconds']:10.1f}{row['model_seconds']:8.1f}"
              f"{row['cpu_seconds'] / row['model_seconds']:11.3f}{row['wall_seconds']:10.1f}"
              f"{row['load_average']:6.1f}", flush=True)
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
