"""ρ_c from a small, fast ensemble: inflection of B0(ρ; F̄m(ρ)) against that of Z(ρ).

Runs ``--realizations`` poly-kinetic compressions (N = 400, vc = 1e-3 by default: 40x the
paper's speed, seconds each), measures every snapshot with
:func:`forcetopo.measures.snapshot_measures`, averages over realizations on the common ρ
grid, and prints F̄m(ρ), the percolation threshold, and ρ_c from the image B0, the network
B0, Z and Z without rattlers (both inflection methods), plus the spread of the single-
realization ρ_c. A plot goes to ``--plot``. Not the paper's numbers (small, fast runs): a
check that the pipeline gives a consistent ρ_c.

Usage::

    python benchmarks/measures_rho_c.py [--realizations 8] [--n 400] [--vc 1e-3]
        [--preset poly-kinetic] [--plot docs/measures-rho-c.png]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from forcetopo.io import read_run
from forcetopo.measures import (
    DEFAULT_THRESHOLDS,
    friction_of,
    inflection_point,
    maximizing_threshold,
    percolation_threshold,
    snapshot_measures,
    spanning_fraction,
)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--realizations", type=int, default=8)
    p.add_argument("--n", type=int, default=400)
    p.add_argument("--vc", type=float, default=1e-3)
    p.add_argument("--preset", default="poly-kinetic")
    p.add_argument("--plot", default="docs/measures-rho-c.png")
    args = p.parse_args(argv)

    from forcetopo.simulate import build_config, simulate

    tmp = Path(tempfile.mkdtemp())
    per_run = []
    t0 = time.perf_counter()
    for seed in range(1, args.realizations + 1):
        cfg = build_config(preset=args.preset,
                           overrides={"n": args.n, "vc": args.vc, "seed": seed})
        simulate(cfg, tmp / f"r{seed}.h5", progress=False)
        run = read_run(tmp / f"r{seed}.h5")
        fr = friction_of(run.config)
        snaps = [s for s in run.snapshots if s.kind == "rho"]
        per_run.append({round(s.rho_target, 4): snapshot_measures(s, friction=fr)
                        for s in snaps})
    print(f"{args.realizations} x {args.preset} N={args.n} vc={args.vc:g}: simulated and "
          f"measured in {time.perf_counter() - t0:.0f} s")
    grid = sorted(set.intersection(*[set(r) for r in per_run]))
    rho = np.array(grid)
    t = DEFAULT_THRESHOLDS

    def stack(key):
        return np.array([[r[g][key] for g in grid] for r in per_run], dtype=float)

    b0 = stack("b0")
    b0n = stack("b0_network")
    z = stack("z")
    znr = stack("z_no_rattlers")
    sx = np.array([[r[g]["spans_x"] for g in grid] for r in per_run])
    sy = np.array([[r[g]["spans_y"] for g in grid] for r in per_run])
    mean_b0, mean_b0n = b0.mean(axis=0), b0n.mean(axis=0)
    fm = maximizing_threshold(t, mean_b0)
    fm_net = maximizing_threshold(t, mean_b0n)
    perc = np.array([percolation_threshold(t, spanning_fraction(sx[:, k], sy[:, k]))
                     for k in range(rho.size)])
    b0_max = mean_b0.max(axis=1)
    b0n_max = mean_b0n.max(axis=1)
    print(f"\n{'rho':>6} {'Fm img':>7} {'Fm net':>7} {'B0max/N':>8} {'netB0max/N':>10} "
          f"{'Z':>6} {'Z_nr':>6} {'perc F':>7}")
    for k in range(0, rho.size, 4):
        print(f"{rho[k]:6.3f} {fm[k]:7.2f} {fm_net[k]:7.2f} {b0_max[k] / args.n:8.4f} "
              f"{b0n_max[k] / args.n:10.4f} {z[:, k].mean():6.2f} "
              f"{np.nanmean(znr[:, k]) if np.isfinite(znr[:, k]).any() else np.nan:6.2f} "
              f"{perc[k]:7.2f}")

    curves = {"B0(rho; Fm) image": b0_max, "B0(rho; Fm) network": b0n_max,
              "Z": z.mean(axis=0)}
    singles = {"B0(rho; Fm) image": b0.max(axis=2), "B0(rho; Fm) network": b0n.max(axis=2),
               "Z": z}
    print("\nrho_c (ensemble-mean curve; single realizations: mean +- std)")
    print(f"{'curve':22s} {'local-quadratic':>16} {'tanh':>8} {'single (l-q)':>16}")
    print("(a single realization without a significant inflection is left out and counted)")
    for name, y in curves.items():
        lq = inflection_point(rho, y)
        th = inflection_point(rho, y, method="tanh")
        one = np.array([inflection_point(rho, row) for row in singles[name]])
        found = one[np.isfinite(one)]
        print(f"{name:22s} {lq:16.4f} {th:8.4f} {found.mean():9.4f} +- {found.std():.4f} "
              f"({found.size} of {one.size} with an inflection)")

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 3, figsize=(10.5, 3.0))
        ax = axes[0]
        ax.plot(rho, b0_max / args.n, "o-", ms=2, label="image")
        ax.plot(rho, b0n_max / args.n, "s-", ms=2, label="network")
        ax.axvline(inflection_point(rho, b0_max), color="C0", lw=0.8)
        ax.axvline(inflection_point(rho, b0n_max), color="C1", lw=0.8, ls="--")
        ax.set_xlabel("rho")
        ax.set_ylabel("B0(rho; Fm) / N")
        ax.legend(fontsize=7)
        ax = axes[1]
        ax.plot(rho, z.mean(axis=0), "o-", ms=2, label="Z")
        finite = np.isfinite(znr).sum(axis=0)
        znr_mean = np.where(finite > 0, np.nansum(znr, axis=0) / np.maximum(finite, 1), np.nan)
        ax.plot(rho, znr_mean, "s-", ms=2, label="Z without rattlers")
        ax.axvline(inflection_point(rho, z.mean(axis=0)), color="C0", lw=0.8)
        ax.set_xlabel("rho")
        ax.legend(fontsize=7)
        ax = axes[2]
        ax.plot(rho, fm, "o-", ms=2, label="Fm (image)")
        ax.plot(rho, fm_net, "s-", ms=2, label="Fm (network)")
        ax.plot(rho, perc, "k-", lw=1.5, label="percolation threshold")
        ax.set_xlabel("rho")
        ax.set_ylabel("F")
        ax.legend(fontsize=7)
        fig.suptitle(f"{args.realizations} x {args.preset}, N = {args.n}, vc = {args.vc:g}",
                     fontsize=9)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=80)
        print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main()
