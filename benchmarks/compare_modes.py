"""The three ways of comparing a real photo with an ensemble, side by side (``docs/compare.md``).

For PeGS2's Step09-0001 (29 disks, green channel, its centres) and test.jpg (188 disks, red
channel, its centres), against one ensemble:

- ``g2-disks``: the photo's ``G²/<G²>`` against the ensemble's ``F/<F>`` (the default);
- ``as-photo``: against the ensemble rendered with the photo's optics (fσ = 140 N/m, 4.375e-5
  m per pixel, the photo's field and disk size, each render loaded to ``--mean-order`` fringe
  orders, default 1, or with ``--solved-force`` to the photo's mean solved contact force) and
  read by the same ``G²`` pipeline;
- ``solved``: the photo's ``forcetopo solve`` forces ``F/<F>`` against ``F/<F>``.

For each it prints a Markdown row: the best ρ, d, the spread, the ρ within the spread, and the
width of the minimum — the ρ interval around the best where ``d`` stays below 25 % of the way
from its minimum to its maximum. With ``--plot FILE`` it draws ``d(ρ)`` of the three (curves
only, no photo pixels). Run by hand, after solving the photos (``docs/compare.md``)::

    python benchmarks/compare_modes.py ENSEMBLE_DIR --solutions SOLVED_DIR --out OUT \\
        [--rho-every 2] [--realizations 2] [--plot docs/compare-modes.png] [--csv FILE]

``SOLVED_DIR/step09`` and ``SOLVED_DIR/test`` are the ``forcetopo solve --out`` directories.
Data: ``$FORCETOPO_PHOTO_DATA`` or ``../shared/data/photoelastic`` (never committed here).
"""

from __future__ import annotations

import argparse
import csv
import os
import time
from pathlib import Path

import numpy as np

# benchmarks/compare.py: this checkout's forcetopo on sys.path, the photos, a number format
from compare import PEGS2, _f, _range

FSIGMA, M_PER_PX = 140.0, 4.375e-5
DEPTH = 0.25


def photos():
    """(label, path, photo_disks keywords, solution sub-directory)."""
    return [
        ("Step09-0001", PEGS2 / "images" / "Step09-0001.jpg",
         dict(channel="green", centers=PEGS2 / "particles" / "Step09-0001_centers.txt"),
         "step09"),
        ("test.jpg", PEGS2 / "images" / "test.jpg",
         dict(channel="red", centers=PEGS2 / "particles" / "test_centers.txt"), "test"),
    ]


def mean_solved_force(solution: Path) -> float:
    """Mean positive contact normal force of a ``forcetopo solve`` output [N]."""
    with open(solution / "contacts.csv", newline="") as f:
        fn = [float(r["fn"]) for r in csv.DictReader(f) if r["fn"]]
    fn = [v for v in fn if v > 0]
    return float(np.mean(fn))


def width(rho, d, depth=DEPTH):
    """``(lo, hi)``: the contiguous ρ around ``argmin d`` with ``d <= min + depth (max -
    min)``."""
    rho, d = np.asarray(rho), np.asarray(d)
    i = int(np.argmin(d))
    level = d[i] + depth * (d.max() - d[i])
    lo = hi = i
    while lo > 0 and d[lo - 1] <= level:
        lo -= 1
    while hi < d.size - 1 and d[hi + 1] <= level:
        hi += 1
    return float(rho[lo]), float(rho[hi])


def main(argv=None):
    from forcetopo.compare import AsPhotoOptions, compare_photo, read_simulated_curves

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("ensemble")
    parser.add_argument("--solutions", required=True, type=Path)
    parser.add_argument("--out", required=True, type=Path, help="render cache directory")
    parser.add_argument("--rho-every", type=int, default=1)
    parser.add_argument("--realizations", type=int, default=2)
    parser.add_argument("--only", default=None, help="one photo label")
    parser.add_argument("--mean-order", type=float, default=1.0)
    parser.add_argument("--solved-force", action="store_true",
                        help="load the renders to the photo's mean solved force")
    parser.add_argument("--plot", default=None)
    parser.add_argument("--csv", default=None, help="write d(rho) of every photo and mode")
    args = parser.parse_args(argv)
    sim = read_simulated_curves(args.ensemble)
    print(f"ensemble {args.ensemble}: N = {sim.n.mean():.0f}, {sim.count.max()} realizations, "
          f"{sim.rho.size} rho targets", flush=True)
    results = {}
    for label, path, kw, sub in photos():
        if args.only and label != args.only:
            continue
        solution = args.solutions / sub
        force = mean_solved_force(solution)
        runs, seconds = {}, {}
        t0 = time.perf_counter()
        runs["g2-disks"] = compare_photo(sim, path, **kw)
        t1 = time.perf_counter()
        runs["as-photo"] = compare_photo(
            sim, path, **kw, cache_dir=args.out,
            as_photo=AsPhotoOptions(fsigma=FSIGMA, m_per_px=M_PER_PX,
                                    mean_force=force if args.solved_force else None,
                                    mean_order=args.mean_order,
                                    realizations=args.realizations,
                                    rho_every=args.rho_every))
        t2 = time.perf_counter()
        runs["solved"] = compare_photo(sim, path, mode="solved", solution=solution)
        t3 = time.perf_counter()
        renders = runs["as-photo"].provenance["as_photo"]["snapshots"]
        print(f"{label}: mean solved fn {force:.4g} N; seconds: g2-disks {t1 - t0:.1f}, "
              f"as-photo {t2 - t1:.1f} ({renders} snapshots), solved {t3 - t2:.1f}",
              flush=True)
        for mode, c in runs.items():
            m, p = c.match, c.profile
            lo, hi = width(p.rho, p.d)
            print(f"| {label} | {mode} | **{m.rho_best:.3f}** | {m.distance:.4f} | "
                  f"{_f(m.spread, '.4f')} | {_range(m)} | "
                  f"{lo:.3f}–{hi:.3f} ({hi - lo:.3f}) | {p.rho.size} |", flush=True)
        results[label] = runs
    if args.plot:
        plot(args.plot, results, args.ensemble)
    if args.csv:
        with open(args.csv, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["photo", "mode", "rho", "d", "spread"])
            for label, runs in results.items():
                for mode, c in runs.items():
                    for r, d, s in zip(c.profile.rho, c.profile.d, c.profile.spread):
                        w.writerow([label, mode, f"{r:.3f}", f"{d:.5f}", f"{s:.5f}"])


def plot(path, results, ensemble):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(results), squeeze=False)[0]
    styles = {"g2-disks": ("k", "photo G²/<G²> vs F/<F>"),
              "as-photo": ("C0", "photo G²/<G²> vs rendered G²/<G²>"),
              "solved": ("C3", "photo solved F/<F> vs F/<F>")}
    for ax, (label, runs) in zip(axes, results.items()):
        for mode, c in runs.items():
            color, text = styles[mode]
            p, m = c.profile, c.match
            ax.plot(p.rho, p.d, "-", color=color, lw=1.2, marker="." if p.rho.size < 30
                    else None, label=f"{text}: best {m.rho_best:.3f}")
            ax.plot([m.rho_best], [m.distance], "o", color=color)
            lo, hi = width(p.rho, p.d)
            ax.axvspan(lo, hi, color=color, alpha=0.08, lw=0)
        ax.set_title(label, fontsize="medium")
        ax.set_xlabel(r"packing fraction $\rho$")
        ax.set_ylabel(r"$d(\rho)$ [B/N, rms over $\bar F \leq 3$, B0+B1]")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize="x-small")
    fig.suptitle(f"three comparisons against {os.path.basename(os.path.normpath(ensemble))} "
                 f"(shaded: d within {DEPTH:.0%} of its depth of the minimum)",
                 fontsize="medium")
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
