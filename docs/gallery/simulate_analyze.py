"""Simulate a compression, then analyze it: Betti curves and the paper's measures.

A packing of bidisperse disks is compressed by four walls (``forcetopo.simulate``); every
packing-fraction snapshot gets its force image, its Betti numbers B0 and B1 at every force
threshold F̄ = F/<F> (``forcetopo.homology``) and the coordination number Z
(``forcetopo.measures``). Writes ``OUT/measures.csv`` (one row per snapshot) and
``OUT/betti.png`` (B0/N and B1/N against F̄ at each ρ).

    python docs/gallery/simulate_analyze.py OUT            # N = 400: 5 s of CPU
    python docs/gallery/simulate_analyze.py OUT --quick    # N = 64: 4 s (compiling mostly)
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

import forcetopo
from forcetopo.simulate import simulate


def main(out: str | Path, *, quick: bool = False) -> list[dict]:
    """Run the example into ``out``; returns the rows of ``measures.csv``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # the paper's poly-kinetic system (rp = 0.2, kinetic friction), fewer disks, faster walls
    config = forcetopo.build_config(preset="poly-kinetic", overrides={
        "n": 64 if quick else 400, "vc": 4e-3 if quick else 1e-3,
        "rho_max": 0.80 if quick else 0.86, "rho_step": 0.02, "seed": 1})
    run_file = out / "run.h5"
    simulate(config, run_file, overwrite=True, progress=False)

    run = forcetopo.read_run(run_file)
    friction = forcetopo.friction_of(run.config)
    thresholds = np.linspace(0.0, 3.0, 61)          # F̄ = F/<F> [1]
    rows, curves = [], []
    for snap in run.snapshots:
        m = forcetopo.snapshot_measures(snap, friction=friction, thresholds=thresholds)
        n = int(m["n"])
        at_1 = int(np.argmin(np.abs(thresholds - 1.0)))
        rows.append({"rho": float(m["rho"]), "z": float(m["z"]),
                     "b0_per_n_at_fbar_1": float(m["b0"][at_1]) / n,
                     "b1_per_n_at_fbar_1": float(m["b1"][at_1]) / n})
        curves.append((float(m["rho"]), m["b0"] / n, m["b1"] / n))

    with open(out / "measures.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(9, 3.5), sharex=True)
    for rho, b0, b1 in curves:
        ax0.plot(thresholds, b0, label=f"ρ = {rho:.3f}")
        ax1.plot(thresholds, b1)
    ax0.set(xlabel="F̄ = F/<F>", ylabel="B0/N")
    ax1.set(xlabel="F̄ = F/<F>", ylabel="B1/N")
    ax0.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "betti.png", dpi=100)
    plt.close(fig)
    for r in rows:
        print(f"rho {r['rho']:.3f}  Z {r['z']:.2f}  B0/N(F̄=1) {r['b0_per_n_at_fbar_1']:.3f}")
    return rows


if __name__ == "__main__":
    from _command_line import run_from_command_line

    run_from_command_line(main, __doc__, "a tiny system, a few seconds")
