"""``forcetopo demo``: a small compression run end to end, then a description of its output."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

#: The demo system: the paper's poly-kinetic disks, fewer of them, walls 4x faster.
DEMO_N = 400
DEMO_VC = 1e-4


def add_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    """Declare ``forcetopo demo``."""
    p = subparsers.add_parser(
        "demo",
        parents=list(parents),
        help="run a small compression (about a minute) and describe its output",
        description=(
            f"Compress {DEMO_N} poly-kinetic disks from rho=0.60 to 0.90 with walls at "
            f"vc={DEMO_VC:g} (the paper: 2.5e-5) and write force snapshots to DIR/demo.h5 "
            "(replacing the file of an earlier demo there)."
        ),
    )
    p.add_argument("--out", default="forcetopo-demo", metavar="DIR",
                   help="directory for the output (default ./forcetopo-demo; created)")
    p.add_argument("--n", type=int, default=DEMO_N, help=f"number of disks (default {DEMO_N})")
    p.add_argument("--vc", type=float, default=DEMO_VC, help=f"wall speed (default {DEMO_VC:g})")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--quiet", "-q", action="store_true", help="no progress bar")

    return p


def run(args: argparse.Namespace) -> int:
    """Run ``forcetopo demo``."""
    import numpy as np

    from ..errors import InputError
    from ..io.hdf5 import read_run_attrs, read_snapshot, snapshot_table
    from ..simulate.config import build_config
    from ..simulate.run import simulate

    out_dir = Path(args.out)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {str(out_dir)!r} is a file; give a directory")
    config = build_config(preset="poly-kinetic",
                          overrides={"n": args.n, "vc": args.vc, "seed": args.seed})
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "demo.h5"
    replaced = path.exists()
    print(f"forcetopo demo: compressing {config.n} poly-kinetic disks (rp={config.rp}, kt=0, "
          f"mu={config.mu}, e_n={config.e_n}) at vc={config.vc:g}; the first run also compiles "
          "the kernels (cached afterwards)...", file=sys.stderr)
    t0 = time.perf_counter()
    summary = simulate(config, path, overwrite=True, progress=False if args.quiet else None)
    wall = time.perf_counter() - t0
    if summary.status != "complete":
        print(f"Interrupted at step {summary.step:,}; the snapshots so far are in {path} "
              f"(continue with: forcetopo simulate --resume {path})", file=sys.stderr)
        return 143 if summary.signal == "SIGTERM" else 130
    _, attrs = read_run_attrs(path)
    table = snapshot_table(path)
    last = read_snapshot(path, -1)
    rhos = [row["rho"] for row in table]
    pairs = last.contacts
    bulk = pairs[:, 1] >= 0
    z = (2 * np.count_nonzero(bulk) + np.count_nonzero(~bulk)) / last.n
    i, j = pairs[bulk, 0], pairs[bulk, 1]
    gap = np.hypot(*(last.positions[i] - last.positions[j]).T)
    overlap = last.radii[i] + last.radii[j] - gap
    fbar = last.normalized_force
    size_mb = path.stat().st_size / 1e6
    lines = [
        f"Ran {summary.step:,} steps (dt={config.dt:g} tau_c) in {wall:.0f} s, "
        f"rho {attrs['rho_start']:.3f} -> {rhos[-1]:.3f}.",
        f"Output: {path.resolve()} ({size_mb:.1f} MB, HDF5; layout in docs/file-format.md"
        + ("; replaced the earlier demo's file)" if replaced else ")"),
        f"  {len(table)} snapshots /snapshots/00000../{len(table) - 1:05d} at rho = "
        f"{rhos[0]:.3f}, {rhos[1]:.3f}, ..., {rhos[-1]:.3f}, each with positions, radii, "
        "velocities, angular_velocities, force (per-disk sum of |F_n|, averaged over "
        f"{config.exposure} steps), force_instant, contacts, contact_normal_force, "
        "contact_tangential_force, wall_positions; parameters in the root attribute 'config'.",
        f"  Last snapshot (rho={last.rho:.3f}): {pairs.shape[0]} contacts, Z={z:.2f} per disk, "
        f"<F>={last.force.mean():.3g}, max F/<F>={fbar.max():.2f}, mean overlap "
        f"{100 * overlap.mean() if overlap.size else 0:.1f}% of d_ave "
        f"(max {100 * overlap.max() if overlap.size else 0:.1f}%).",
        f"Read it in Python: from forcetopo.io import read_run; run = read_run({str(path)!r})",
    ]
    print("\n".join(lines))
    return 0
