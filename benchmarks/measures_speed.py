"""Cost of snapshot_measures per snapshot, against the simulation that produced the snapshots.

Runs one poly-kinetic compression (default N = 2000 at vc = 1e-3, 40x the paper's speed, so it
takes seconds instead of ~8 minutes), then times :func:`forcetopo.measures.snapshot_measures`
on every snapshot and each of its parts. The simulation is the peer measured in the same run:
its cost per step, times the steps of a compression at the paper's vc = 2.5e-5 (the same
wall travel, 40x more steps), gives the full compression the measures are compared with.

Usage::

    python benchmarks/measures_speed.py [--n 2000] [--vc 1e-3] [--repeat 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from forcetopo.homology import betti_curve, min_hole_area_for
from forcetopo.io import read_run
from forcetopo.measures import (
    DEFAULT_FORCE_BINS,
    DEFAULT_R_BINS,
    DEFAULT_THRESHOLDS,
    force_pdf,
    friction_of,
    snapshot_coordination,
    snapshot_measures,
    snapshot_network,
    snapshot_rdf,
)
from forcetopo.raster import snapshot_image

from _common import call_times

PAPER_VC = 2.5e-5


def _best(fn, repeat):
    return min(call_times(fn, repeat)[0])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=2000)
    p.add_argument("--vc", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--repeat", type=int, default=3, help="best of this many per snapshot")
    args = p.parse_args(argv)

    from forcetopo.simulate import build_config, simulate

    out = Path(tempfile.mkdtemp()) / "run.h5"
    cfg = build_config(preset="poly-kinetic",
                       overrides={"n": args.n, "vc": args.vc, "seed": args.seed})
    t0 = time.perf_counter()
    summary = simulate(cfg, out, progress=False)
    sim = time.perf_counter() - t0
    run = read_run(out)
    friction = friction_of(run.config)
    snaps = run.snapshots
    per_step = sim / summary.step
    full = per_step * summary.step * args.vc / PAPER_VC
    print(f"peer: simulate N={args.n} vc={args.vc:g}: {summary.step} steps, {len(snaps)} "
          f"snapshots in {sim:.1f} s ({per_step * 1e6:.1f} us/step); at vc={PAPER_VC:g}: "
          f"~{full / 60:.1f} min")

    snapshot_measures(snaps[0], friction=friction)  # JIT warm-up
    parts = {
        "coordination": lambda s: snapshot_coordination(s, friction=friction),
        "network+spans": lambda s: snapshot_network(s, DEFAULT_THRESHOLDS),
        "image paint": lambda s: snapshot_image(s, resolution=10.0),
        "pdf": lambda s: force_pdf(s.normalized_force, DEFAULT_FORCE_BINS),
        "g(r)": lambda s: snapshot_rdf(s, DEFAULT_R_BINS),
    }
    totals = []
    breakdown = {k: [] for k in [*parts, "betti_curve"]}
    for s in snaps:
        totals.append(_best(lambda: snapshot_measures(s, friction=friction), args.repeat))
        for name, fn in parts.items():
            breakdown[name].append(_best(lambda: fn(s), args.repeat))
        img = snapshot_image(s, resolution=10.0).image
        breakdown["betti_curve"].append(_best(
            lambda: betti_curve(img, DEFAULT_THRESHOLDS, min_hole_area=min_hole_area_for(10)),
            args.repeat))
    totals = np.array(totals)
    print(f"\nsnapshot_measures (201 thresholds, 10 px/d_ave), best of {args.repeat}, over "
          f"{len(snaps)} snapshots: median {np.median(totals) * 1e3:.1f} ms, max "
          f"{totals.max() * 1e3:.1f} ms, total {totals.sum():.2f} s")
    print(f"  = {totals.sum() / sim * 100:.1f} % of this (fast) simulation, "
          f"{totals.sum() / full * 100:.2f} % of a compression at vc={PAPER_VC:g}")
    print("\nmedian per part [ms]:")
    for name, values in breakdown.items():
        print(f"  {name:14s} {np.median(values) * 1e3:8.2f}")


if __name__ == "__main__":
    main()
