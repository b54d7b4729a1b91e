"""The real photos of ``../shared/data/photoelastic`` against an ensemble (``docs/compare.md``).

For each photo (PeGS2 Step09-0001 and Step09-0004 with the PeGS2 centres, green channel;
Step09-0001 with Hough disks; PeGS2 test.jpg with its centres, red channel) and each choice of
curves (B0+B1, B0, B1) it prints a Markdown table row: N, the best ρ, d, the spread, the range
of ρ within the spread, the second minimum. It also checks how the B0+B1 match moves with the
contact tolerance and with the resolution the disks are painted at. With ``--plots DIR`` it
writes ``compare-step09.png`` and ``compare-test.png`` (curves only: no photo pixels). Run by
hand::

    python benchmarks/compare.py runs/quick/systems/poly-static           # about 30 s
    python benchmarks/compare.py runs/machine/systems/poly-static --plots docs/

Data: ``$FORCETOPO_PHOTO_DATA`` or ``../shared/data/photoelastic`` (never committed here).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))
PEGS2 = DATA / "PeGS2"


def photos():
    """(label, path, photo_disks keywords) of the documented photos."""
    step = {"channel": "green"}
    return [
        ("Step09-0001, PeGS2 centres", PEGS2 / "images" / "Step09-0001.jpg",
         dict(step, centers=PEGS2 / "particles" / "Step09-0001_centers.txt")),
        ("Step09-0004, PeGS2 centres", PEGS2 / "images" / "Step09-0004.jpg",
         dict(step, centers=PEGS2 / "particles" / "Step09-0004_centers.txt")),
        ("Step09-0001, Hough 45:80", PEGS2 / "images" / "Step09-0001.jpg",
         dict(step, radius_range=(45, 80), detect_channel="red", detector="hough")),
        ("test.jpg (hopper), centres", PEGS2 / "images" / "test.jpg",
         dict(channel="red", centers=PEGS2 / "particles" / "test_centers.txt")),
    ]


def _range(m):
    """``low–high``, or ``n/a`` when the range is not defined (no spread)."""
    return f"{m.rho_low:.3f}–{m.rho_high:.3f}" if math.isfinite(m.rho_low) else "n/a"


def _f(value, fmt):
    return format(value, fmt) if math.isfinite(value) else "–"


def row(label, c):
    m = c.match
    return (f"| {label} | {c.curves.n_disks} | {'+'.join(c.profile.quantities)} | "
            f"**{m.rho_best:.3f}** | {m.distance:.4f} | {_f(m.spread, '.4f')} | "
            f"{_range(m)} | {_f(m.rho_second, '.3f')} "
            f"({_f(m.distance_second, '.4f')}) |")


def main(argv=None):
    from forcetopo.compare import compare_photo, read_simulated_curves
    from forcetopo.compare.report import plot_comparison

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ensemble", help="ensemble directory with summary.h5")
    parser.add_argument("--plots", metavar="DIR", help="write compare-*.png here")
    args = parser.parse_args(argv)
    if not PEGS2.exists():
        sys.exit(f"no photo data at {DATA}; set FORCETOPO_PHOTO_DATA")
    sim = read_simulated_curves(args.ensemble)
    print(f"ensemble {args.ensemble}: N = {sim.n.mean():.0f}, {int(sim.count.min())}-"
          f"{int(sim.count.max())} realizations, rho {sim.rho.min():.3f}-{sim.rho.max():.3f}, "
          f"{sim.resolution:g} px/d_ave, min_hole_area {sim.min_hole_area}")
    print("| photo | N | curves | best ρ | d | spread | ρ within spread | second minimum (d) |")
    print("|---|---|---|---|---|---|---|---|")
    best = {}
    for label, path, options in photos():
        for quantities in (("b0", "b1"), ("b0",), ("b1",)):
            t0 = time.perf_counter()
            c = compare_photo(sim, path, quantities=quantities, **options)
            print(row(label, c) + f" <!-- {time.perf_counter() - t0:.1f} s -->")
            if quantities == ("b0", "b1"):
                best[label] = c
    print("\nB0+B1 match against the contact tolerance and the painting resolution:")
    print("| photo | contact tolerance | resolution | contacts | B1(0) | best ρ | ρ within |")
    print("|---|---|---|---|---|---|---|")
    for label, path, options in photos():
        if "Hough" in label or "0004" in label:
            continue
        for tol, res in ((0.05, "ensemble"), (0.1, "ensemble"), (0.15, "ensemble"),
                         (0.25, "ensemble"), (0.15, None)):
            c = compare_photo(sim, path, contact_tolerance=tol, resolution=res, **options)
            m = c.match
            print(f"| {label} | {tol} | {'native' if res is None else sim.resolution} | "
                  f"{len(c.disks.contacts)} | {c.curves.b1[0]} | {m.rho_best:.3f} | "
                  f"{_range(m)} |")
    if args.plots:
        os.makedirs(args.plots, exist_ok=True)
        for label, name in (("Step09-0001, PeGS2 centres", "compare-step09.png"),
                            ("test.jpg (hopper), centres", "compare-test.png")):
            plot_comparison(os.path.join(args.plots, name), best[label], sim)
            print(f"wrote {os.path.join(args.plots, name)}")


if __name__ == "__main__":
    main()
