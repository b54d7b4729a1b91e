"""Corner crush of static-friction compressions: rigid against affine wall rows (the default).

Run by hand (never from the test suite)::

    python benchmarks/corner_crush.py                        # the table of docs/model.md
    python benchmarks/corner_crush.py --cases poly-static:400:1e-3:1   # the 2-s reproducer

Each case ``preset:N:vc:seed`` compresses the paper's lattice with the given preset through the
engine (``forcetopo.simulate.run.make_engine``) with both wall-row models, to ``--rho-max``.
Every ``--check`` steps it records the largest overlaps by kind
(:meth:`~forcetopo.simulate.engine.Engine.overlap_fractions`: bulk-bulk, bulk-wall of disks
touching one wall, and bulk-wall of disks wedged in a corner pocket, touching two walls). At
the packing fractions of ``--report`` it prints the largest of each so far and, of the current
contacts, the mean and 99th percentile overlap and the coordination. The last column is the
wall time. One case at a time (one core).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from forcetopo.simulate.config import build_config  # noqa: E402
from forcetopo.simulate.run import make_engine, prepare_initial  # noqa: E402

DEFAULT_CASES = (
    "poly-static:400:2.5e-5:1", "poly-static:400:2.5e-5:2", "poly-static:400:2.5e-5:3",
    "mono-static:400:2.5e-5:1", "poly-kinetic:400:2.5e-5:1", "poly-static:400:1e-3:1",
)


def contact_overlaps(engine) -> np.ndarray:
    """Overlaps of the current contacts as fractions of the smaller diameter."""
    owner, j, m = engine._entry_pairs()
    ov = engine.rec[0, :m]
    on = ov > 0.0
    d = 2.0 * np.minimum(engine.rad_all[owner[on]], engine.rad_all[j[on]])
    return ov[on] / d


def run_case(case: str, rows: str, *, rho_max: float, report, check: int) -> list[str]:
    preset, n, vc, seed = case.split(":")
    cfg = build_config(preset=preset, overrides={"n": int(n), "vc": float(vc), "seed": int(seed),
                                                 "wall_rows": rows})
    start = prepare_initial(cfg)
    eng = make_engine(start.config, start.state)
    worst = np.zeros(3)
    lines = []
    t0 = time.perf_counter()
    targets = sorted(r for r in report if r <= rho_max + 1e-12)
    k = 0
    while k < len(targets):
        eng.run(check)
        ov = eng.check_health()
        worst = np.maximum(worst, ov)
        if eng.packing_fraction() >= targets[k]:
            fr = contact_overlaps(eng)
            mean = fr.mean() if fr.size else 0.0
            p99 = np.percentile(fr, 99) if fr.size else 0.0
            lines.append(
                f"{case:26s} {rows:6s} {eng.packing_fraction():.3f} "
                f"{100 * worst[0]:7.1f} {100 * worst[1]:7.1f} {100 * worst[2]:7.1f} "
                f"{100 * mean:6.2f} {100 * p99:6.2f} {eng.coordination():5.2f} "
                f"{time.perf_counter() - t0:7.0f}")
            print(lines[-1], flush=True)
            k += 1
    return lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cases", nargs="+", default=list(DEFAULT_CASES),
                   help="preset:N:vc:seed (default: the table of docs/model.md)")
    p.add_argument("--rows", nargs="+", choices=("rigid", "affine"), default=["rigid", "affine"])
    p.add_argument("--rho-max", type=float, default=0.90)
    p.add_argument("--report", type=float, nargs="+", default=[0.85, 0.87, 0.90])
    p.add_argument("--check", type=int, default=1000, help="steps between overlap checks")
    args = p.parse_args(argv)
    print("case                       rows   rho     max%: bulk    wall  corner  "
          "mean%   p99%     Z  wall_s")
    for case in args.cases:
        for rows in args.rows:
            run_case(case, rows, rho_max=args.rho_max, report=args.report, check=args.check)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
