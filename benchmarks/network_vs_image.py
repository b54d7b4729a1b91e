"""How the image B0 approaches the contact-network B0 as the pixels get finer.

The force image joins two disks when their gap is at most one pixel (``JOIN_GAP``; its
contact necks can reach a third disk up to ~2.5 pixels away), the contact network when they
overlap. So at ``resolution`` pixels per d_ave the image also joins every pair closer than
``1 / resolution`` d_ave, and the image B0 can only be at or below the network B0 built from
*all* overlapping pairs; the two agree once a few pixels are smaller than every gap between
two above-threshold disks that do not touch. The measure
(``b0_network``) counts only contacts with a positive normal force; overlapping pairs whose
dashpot pulls at the snapshot step are also shown (``overlap`` column).

Runs a short compression (or reads a run file), picks snapshots near the requested packing
fractions, prints a table (B0 at a few thresholds: network, network of all overlapping pairs,
image at each resolution) and the gap statistics, and saves a plot.

Usage::

    python benchmarks/network_vs_image.py [--run RUN.h5] [--n 400] [--vc 1e-3] [--seed 1]
        [--rhos 0.70 0.78 0.85 0.90] [--resolutions 2.5 5 10 20 40 80 160]
        [--plot docs/measures-network-vs-image.png]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from forcetopo.homology import betti_curve
from forcetopo.io import read_run
from forcetopo.measures import bulk_contacts, network_curve, snapshot_network
from forcetopo.raster import JOIN_GAP, contact_pairs, snapshot_image


def _run(args):
    if args.run:
        return read_run(args.run)
    from forcetopo.simulate import build_config, simulate

    out = Path(tempfile.mkdtemp()) / "run.h5"
    cfg = build_config(preset="poly-kinetic",
                       overrides={"n": args.n, "vc": args.vc, "seed": args.seed})
    t = time.perf_counter()
    simulate(cfg, out, progress=False)
    print(f"simulated N={args.n} vc={args.vc} seed={args.seed} poly-kinetic in "
          f"{time.perf_counter() - t:.1f} s -> {out}")
    return read_run(out)


def _smallest_gaps(snap, t):
    """Smallest gap [d_ave] between two disks with F̄ > t that do not overlap."""
    fbar = snap.normalized_force
    keep = np.nonzero(fbar > t)[0]
    if keep.size < 2:
        return np.inf
    pos, rad = snap.positions[keep], snap.radii[keep]
    near = contact_pairs(pos, rad, tolerance=0.5)
    d = np.hypot(*(pos[near[:, 0]] - pos[near[:, 1]]).T) - rad[near[:, 0]] - rad[near[:, 1]]
    d = d[d > 0]
    return float(d.min()) if d.size else np.inf


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--run", help="existing run file (default: simulate one)")
    p.add_argument("--n", type=int, default=400)
    p.add_argument("--vc", type=float, default=1e-3)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rhos", type=float, nargs="+", default=[0.70, 0.78, 0.85, 0.90])
    p.add_argument("--thresholds", type=float, nargs="+", default=[0.0, 0.5, 1.0, 1.5, 2.0])
    p.add_argument("--resolutions", type=float, nargs="+",
                   default=[2.5, 5, 10, 20, 40, 80, 160])
    p.add_argument("--plot", default="docs/measures-network-vs-image.png")
    args = p.parse_args(argv)

    run = _run(args)
    snaps = run.snapshots
    rhos = np.array([s.rho for s in snaps])
    chosen = [snaps[int(np.argmin(np.abs(rhos - r)))] for r in args.rhos]
    t = np.array(args.thresholds)
    fine_t = np.round(np.arange(0.0, 3.0001, 0.05), 10)
    res = args.resolutions
    header = ("rho", "F", "network", "overlap", *[f"img@{r:g}" for r in res], "min gap")
    print("B0 at each threshold: contact network (positive F_n), network of all overlapping "
          "pairs, image at each resolution [px/d_ave]; min gap [d_ave] between non-touching "
          "above-threshold disks")
    print(" ".join(f"{h:>8}" for h in header))
    curves = []
    for snap in chosen:
        net = snapshot_network(snap, fine_t).b0
        ovl = snapshot_network(snap, fine_t, repulsive_only=False).b0
        imgs = {r: betti_curve(snapshot_image(snap, resolution=r).image, fine_t).b0
                for r in res}
        curves.append((snap.rho, net, ovl, imgs))
        for tv in t:
            k = int(np.argmin(np.abs(fine_t - tv)))
            gap = _smallest_gaps(snap, fine_t[k])
            row = [f"{snap.rho:8.3f}", f"{fine_t[k]:8.2f}", f"{net[k]:8d}", f"{ovl[k]:8d}",
                   *[f"{imgs[r][k]:8d}" for r in res], f"{gap:8.2g}"]
            print(" ".join(row))
        pulling = int(np.count_nonzero((snap.contacts >= 0).all(axis=1)) - len(bulk_contacts(snap)))
        print(f"    rho={snap.rho:.3f}: {pulling} overlapping disk pairs with F_n <= 0")
    print("\ntwin check, every F = 0..3 (step 0.05) of every snapshot: image B0 equal to the "
          "B0 of the network of pairs with gap <= 1 pixel; and between it and the network of "
          "pairs within 2.5 pixels (the contact necks reach that far):")
    for r in res:
        same = between = 0
        for snap in snaps:
            img = betti_curve(snapshot_image(snap, resolution=r).image, fine_t).b0
            f = snap.normalized_force
            within = [network_curve(f, contact_pairs(snap.positions, snap.radii,
                                                     tolerance=g / r), fine_t).b0
                      for g in (JOIN_GAP, 2.5)]
            same += np.array_equal(img, within[0])
            between += bool(np.all(within[1] <= img) and np.all(img <= within[0]))
        print(f"    {r:g} px/d_ave: equal in {same}, between in {between} of {len(snaps)} "
              f"snapshots")
    print("\nmean |image - overlap network| / overlap network over F = 0..3 (where > 0):")
    print(" ".join(f"{h:>8}" for h in ("rho", *[f"{r:g}" for r in res])))
    errors = []
    for rho, net, ovl, imgs in curves:
        ok = ovl > 0
        e = [float(np.mean(np.abs(imgs[r][ok] - ovl[ok]) / ovl[ok])) for r in res]
        errors.append(e)
        print(" ".join([f"{rho:8.3f}", *[f"{v:8.3f}" for v in e]]))

    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 3, figsize=(10.5, 6.0))
        axes = axes.ravel()
        cmap = plt.get_cmap("viridis")
        for ax, (rho, net, ovl, imgs) in zip(axes[:4], curves):
            for i, r in enumerate(res):
                ax.plot(fine_t, imgs[r] / chosen[0].n, color=cmap(i / max(len(res) - 1, 1)),
                        lw=1, label=f"image {r:g} px/d")
            ax.plot(fine_t, net / chosen[0].n, "k--", lw=1.5, label="network")
            ax.set_title(f"rho = {rho:.3f}", fontsize=9)
            ax.set_xlabel("threshold F", fontsize=8)
            ax.set_ylabel("B0 / N", fontsize=8)
        axes[0].legend(fontsize=6)
        ax = axes[4]
        for (rho, *_), e in zip(curves, errors):
            ax.loglog(res, np.maximum(e, 1e-4), "o-", ms=3, label=f"rho {rho:.2f}")
        ax.set_xlabel("resolution [px / d_ave]", fontsize=8)
        ax.set_ylabel("mean |image - network| / network", fontsize=8)
        ax.set_title("B0 over F = 0..3 (1e-4: equal)", fontsize=9)
        ax.legend(fontsize=6)
        ax = axes[5]
        for snap in chosen:
            keep = np.nonzero(snap.normalized_force > 0)[0]
            pos, rad = snap.positions[keep], snap.radii[keep]
            near = contact_pairs(pos, rad, tolerance=1.0)
            gap = (np.hypot(*(pos[near[:, 0]] - pos[near[:, 1]]).T)
                   - rad[near[:, 0]] - rad[near[:, 1]])
            gap = np.sort(gap[gap > 0])
            ax.loglog(gap, np.arange(1, gap.size + 1) / snap.n, lw=1,
                      label=f"rho {snap.rho:.2f}")
        for r in res:
            ax.axvline(1.0 / r, color="0.8", lw=0.7)
        ax.set_xlabel("gap g [d_ave] (grey: 1 pixel at each resolution)", fontsize=8)
        ax.set_ylabel("non-touching pairs with gap <= g, / N", fontsize=8)
        ax.set_title("gaps between disks with F > 0", fontsize=9)
        ax.legend(fontsize=6)
        fig.tight_layout()
        fig.savefig(args.plot, dpi=80)
        print(f"\nplot: {args.plot}")


if __name__ == "__main__":
    main()
