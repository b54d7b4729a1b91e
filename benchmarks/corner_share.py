"""Share of the total force on disks touching two walls, against rho, for each wall model.

Run by hand (never from the test suite)::

    python benchmarks/corner_share.py                                  # 4 presets x wall models
    python benchmarks/corner_share.py --presets poly-static --n 1000 --vc 2.5e-5 --seeds 0 1
    python benchmarks/corner_share.py --csv share.csv --plot docs/model-corner-share.png

Each run is an ordinary ``forcetopo.simulate.simulate`` compression (the paper's lattice at
rho0 = 0.60, snapshots at rho = 0.62, 0.625, ... up to ``--rho-max``) written to a temporary
file. For every snapshot the script takes the per-disk force as the model defines it (sum of
``|F_n|`` over a disk's contacts, wall contacts included, averaged over the exposure window;
``docs/model.md`` "Force snapshots") and reports

- ``share``: the part of the total force ``sum(F)`` carried by the disks that, at the snapshot
  step, touch the disks of two different walls (the corner disks);
- ``top3``: the part carried by the three largest forces;
- ``Fmax``: the largest ``F / <F>`` (``<F>`` the mean over the bulk disks);

and for every run the largest bulk-wall overlap seen at a health check (``max_wall_overlap``
of the run file, % of the smaller diameter) and its CPU time (``time.process_time``). Runs one
at a time, on one core.

``--measures RHO`` adds, for the snapshots below ``RHO``, the paper's measures of
:func:`forcetopo.measures.snapshot_measures` at ``F̄ = 0, 0.2, 0.5, 1, 1.5, 2`` to the CSV
(``np_*``, image ``b0_*``, ``b0net_*``) and P(F̄) (``pdf_*``, bins of
:data:`~forcetopo.measures.table.DEFAULT_FORCE_BINS`); ``--measures-plot`` draws them.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from forcetopo.io import iter_snapshots, read_run_attrs  # noqa: E402
from forcetopo.simulate.config import PRESETS, WALL_ROWS, build_config  # noqa: E402
from forcetopo.simulate.run import simulate  # noqa: E402

REPORT = (0.62, 0.65, 0.70, 0.75, 0.80, 0.85, 0.90)


def two_wall_disks(n: int, contacts: np.ndarray) -> np.ndarray:
    """(N,) bool: the disks that touch the disks of at least two different walls."""
    wall = contacts[:, 1] < 0
    touches = np.zeros((n, 4), dtype=bool)
    touches[contacts[wall, 0], -contacts[wall, 1] - 1] = True
    return np.count_nonzero(touches, axis=1) >= 2


def snapshot_shares(snap) -> tuple[float, float, float, int]:
    """(share on two-wall disks, share of the 3 largest forces, max F/<F>, two-wall disks)."""
    f = np.asarray(snap.force, dtype=np.float64)
    total = float(f.sum())
    corner = two_wall_disks(f.shape[0], np.asarray(snap.contacts))
    if total <= 0.0:
        return 0.0, 0.0, 0.0, int(corner.sum())
    top = np.sort(f)[-3:].sum()
    return float(f[corner].sum() / total), float(top / total), float(f.max() / f.mean()), \
        int(corner.sum())


MEASURE_THRESHOLDS = (0.0, 0.2, 0.5, 1.0, 1.5, 2.0)


def low_rho_measures(snap, friction: str) -> dict:
    """Np, image B0, network B0 at :data:`MEASURE_THRESHOLDS` and P(F̄) of one snapshot."""
    from forcetopo.measures import snapshot_measures

    m = snapshot_measures(snap, friction=friction, thresholds=np.array(MEASURE_THRESHOLDS))
    out = {}
    for k, t in enumerate(MEASURE_THRESHOLDS):
        out[f"np_{t:g}"] = int(m["np"][k])
        out[f"b0_{t:g}"] = int(m["b0"][k])
        out[f"b0net_{t:g}"] = int(m["b0_network"][k])
    for k, v in enumerate(np.asarray(m["pdf"])):
        out[f"pdf_{k}"] = float(v)
    return out


def run_one(preset: str, rows: str, *, n: int, vc: float, seed: int, rho_max: float,
            workdir: Path, measures_below: float = 0.0) -> tuple[list[dict], float, float]:
    """Compress one packing; returns the per-snapshot rows, max bulk-wall overlap, CPU s."""
    cfg = build_config(preset=preset, overrides={"n": n, "vc": vc, "seed": seed,
                                                 "wall_rows": rows, "rho_max": rho_max,
                                                 "checkpoint_every": 0})
    out = workdir / f"{preset}-{rows}-{n}-{vc:g}-{seed}.h5"
    c0 = time.process_time()
    simulate(cfg, out, overwrite=True, progress=False, flush_seconds=3600.0)
    cpu = time.process_time() - c0
    _, attrs = read_run_attrs(out)
    friction = "static" if cfg.kt > 0.0 and cfg.mu > 0.0 else "kinetic"
    rows_out = []
    for snap in iter_snapshots(out):
        share, top3, fmax, ncorner = snapshot_shares(snap)
        row = {"preset": preset, "wall_rows": rows, "n": n, "vc": vc, "seed": seed,
               "rho_target": round(float(snap.rho_target), 4), "share": share,
               "top3": top3, "Fmax": fmax, "corner_disks": ncorner}
        if snap.rho_target < measures_below:
            row.update(low_rho_measures(snap, friction))
        rows_out.append(row)
    out.unlink()
    return rows_out, float(attrs.get("max_wall_overlap", np.nan)), cpu


def plot(table: list[dict], path: Path) -> None:
    """Share on two-wall disks against rho: one panel per preset, one line per wall model
    (median over seeds, band min-max)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    presets = list(dict.fromkeys(r["preset"] for r in table))
    models = list(dict.fromkeys(r["wall_rows"] for r in table))
    fig, axes = plt.subplots(1, len(presets), figsize=(3.2 * len(presets), 3.0), sharey=True,
                             squeeze=False)
    for ax, preset in zip(axes[0], presets):
        for model in models:
            sel = [r for r in table if r["preset"] == preset and r["wall_rows"] == model]
            rho = sorted({r["rho_target"] for r in sel})
            s = [[100 * r["share"] for r in sel if r["rho_target"] == x] for x in rho]
            med = [np.median(v) for v in s]
            line, = ax.plot(rho, med, label=model, lw=1.2)
            if max(len(v) for v in s) > 1:
                ax.fill_between(rho, [min(v) for v in s], [max(v) for v in s], alpha=0.2,
                                color=line.get_color(), lw=0)
        ax.axhline(5.0, color="k", lw=0.6, ls=":")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_title(preset, fontsize=9)
        ax.set_xlabel(r"$\rho$")
    axes[0, 0].set_ylabel(r"share of $\Sigma F$ on two-wall disks [%]")
    axes[0, -1].legend(fontsize=8)
    fig.suptitle(_runs_title(table, "median, band: min-max"), fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)


def _runs_title(rows: list[dict], what: str) -> str:
    """``N = ..., vc = ..., seeds ... (what)``: the runs behind a figure's rows."""
    n = sorted({r["n"] for r in rows})
    vc = sorted({r["vc"] for r in rows})
    seeds = sorted({r["seed"] for r in rows})
    return (f"N = {', '.join(map(str, n))}, vc = {', '.join(f'{v:g}' for v in vc)}, "
            f"seeds {', '.join(map(str, seeds))} ({what})")


def plot_measures(table: list[dict], path: Path) -> None:
    """Below jamming, per preset (rows of panels): P(F̄) at the lowest rho, Np(F̄ > 0.2)
    and Np(F̄ > 1) against rho, image B0 at F̄ = 0.2 and 1 against rho; one line per wall
    model (mean over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from forcetopo.measures.table import DEFAULT_FORCE_BINS

    sel = [r for r in table if "np_0" in r]
    presets = list(dict.fromkeys(r["preset"] for r in sel))
    models = list(dict.fromkeys(r["wall_rows"] for r in sel))
    fig, axes = plt.subplots(len(presets), 3, figsize=(10, 2.6 * len(presets)), squeeze=False)
    centres = 0.5 * (DEFAULT_FORCE_BINS[1:] + DEFAULT_FORCE_BINS[:-1])
    styles = {"0.2": "-", "1": "--"}
    for row, preset in zip(axes, presets):
        for model in models:
            mine = [r for r in sel if r["preset"] == preset and r["wall_rows"] == model]
            rho = sorted({r["rho_target"] for r in mine})
            low = [r for r in mine if r["rho_target"] == 0.70] or \
                [r for r in mine if r["rho_target"] == rho[0]]
            pdf = np.mean([[r[f"pdf_{k}"] for k in range(len(centres))] for r in low], axis=0)
            pdf = pdf.reshape(-1, 4).mean(axis=1)  # bins of 0.2 for the figure
            mid = centres.reshape(-1, 4).mean(axis=1)
            line, = row[0].semilogy(mid, np.where(pdf > 0, pdf, np.nan), "o-", ms=2,
                                    label=model)
            c = line.get_color()
            for t, ls in styles.items():
                np_ = [np.mean([r[f"np_{t}"] for r in mine if r["rho_target"] == x]) for x in rho]
                b0 = [np.mean([r[f"b0_{t}"] for r in mine if r["rho_target"] == x]) for x in rho]
                row[1].plot(rho, np_, ls, color=c, label=f"{model}, F̄ > {t}")
                row[2].plot(rho, b0, ls, color=c, label=f"{model}, F̄ = {t}")
        row[0].set_title(f"{preset}: P(F̄) at ρ = 0.70", fontsize=9)
        row[0].set_xlabel("F̄")
        row[1].set_title(f"{preset}: Np", fontsize=9)
        row[2].set_title(f"{preset}: B0 (image)", fontsize=9)
        for ax in row[1:]:
            ax.set_xlabel(r"$\rho$")
        row[0].legend(fontsize=7)
        row[1].legend(fontsize=6)
    fig.suptitle(_runs_title(sel, "mean over seeds"), fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def read_table(path: Path) -> list[dict]:
    """The rows of a ``--csv`` file, numbers as numbers (empty cells left out)."""
    out = []
    with path.open(newline="") as fh:
        for row in csv.DictReader(fh):
            rec = {}
            for k, v in row.items():
                if v == "":
                    continue
                if k in ("preset", "wall_rows"):
                    rec[k] = v
                else:
                    x = float(v)
                    rec[k] = int(x) if k in ("n", "seed") else x
            out.append(rec)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--presets", nargs="+", choices=list(PRESETS), default=list(PRESETS))
    p.add_argument("--rows", nargs="+", choices=WALL_ROWS, default=list(WALL_ROWS))
    p.add_argument("--n", type=int, default=400)
    p.add_argument("--vc", type=float, default=2.5e-4)
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument("--rho-max", type=float, default=0.90)
    p.add_argument("--report", type=float, nargs="+", default=list(REPORT),
                   help="rho targets printed (all snapshots go to --csv)")
    p.add_argument("--csv", type=Path, help="write every snapshot's numbers here")
    p.add_argument("--plot", type=Path, help="write the figure of share against rho here")
    p.add_argument("--measures", type=float, default=0.0, metavar="RHO",
                   help="also compute Np, B0 and P(F) for the snapshots below RHO (to --csv)")
    p.add_argument("--measures-plot", type=Path, help="figure of those measures")
    p.add_argument("--replot", type=Path, metavar="CSV",
                   help="only redraw --plot / --measures-plot from a --csv of an earlier run")
    args = p.parse_args(argv)
    if args.replot:
        table = read_table(args.replot)
        if args.plot:
            plot(table, args.plot)
        if args.measures_plot:
            plot_measures(table, args.measures_plot)
        return 0
    for var in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS"):
        if os.environ.get(var) != "1":
            print(f"note: {var} is not 1", file=sys.stderr)
    table = []
    head = "preset        rows    seed  " + "  ".join(f"{r:5.3f}" for r in args.report)
    print(f"share of sum(F) on two-wall disks [%] at rho; N = {args.n}, vc = {args.vc:g}")
    print(head + "   | max share rho>=0.62 | top3 at 0.62 | max wall ov % | CPU s")
    with tempfile.TemporaryDirectory() as tmp:
        for preset in args.presets:
            for rows in args.rows:
                for seed in args.seeds:
                    got, ov, cpu = run_one(preset, rows, n=args.n, vc=args.vc, seed=seed,
                                           rho_max=args.rho_max, workdir=Path(tmp),
                                           measures_below=args.measures)
                    table += got
                    by = {r["rho_target"]: r for r in got}
                    cells = "  ".join(f"{100 * by[r]['share']:5.1f}" if r in by else "    -"
                                      for r in args.report)
                    worst = max(r["share"] for r in got)
                    top3 = by.get(0.62, {}).get("top3", np.nan)
                    print(f"{preset:13s} {rows:7s} {seed:4d}  {cells}   | {100 * worst:19.1f} "
                          f"| {100 * top3:12.1f} | {100 * ov:13.1f} | {cpu:5.0f}", flush=True)
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            names = list(dict.fromkeys(k for r in table for k in r))
            w = csv.DictWriter(fh, fieldnames=names, restval="")
            w.writeheader()
            w.writerows(table)
    if args.plot:
        plot(table, args.plot)
    if args.measures_plot:
        plot_measures(table, args.measures_plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
