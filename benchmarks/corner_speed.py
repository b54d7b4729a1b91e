"""Engine speed with rigid and affine wall rows, against the engine before ``wall_rows``.

Run by hand (never from the test suite)::

    git worktree add --detach /tmp/corner-base a34e889    # the engine before wall_rows
    python benchmarks/corner_speed.py --base /tmp/corner-base

It prepares one dense packing (the paper's lattice of ``--n`` disks compressed to ``--rho``
with static friction at ``--prep-vc``; cached in ``--workdir``), then times ``--steps`` steps
from that packing with the walls at the paper's ``vc`` in fresh subprocesses, alternating
the variants in every repeat: ``base`` (the tree given by ``--base``), ``rigid`` and
``affine`` (this tree). It prints particle-steps per second (bulk disks x steps / seconds of
the stepping loop), the medians over ``--repeats`` and the ratios to ``base``. The machine is
shared and noisy: trust medians and ratios within one run, not single figures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
import numpy as np
from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import KN_DEFAULT
a = np.load(sys.argv[1], allow_pickle=False)
steps, rows = int(sys.argv[2]), sys.argv[3]
kw = {} if rows == "base" else {"wall_rows": rows}
eng = Engine(a["positions"], a["radii"], velocities=a["velocities"],
             angular_velocities=a["angular_velocities"], kn=KN_DEFAULT, kt=0.8 * KN_DEFAULT,
             e_n=0.5, mu=0.5, dt=0.02, walls=a["walls"], wall_speed=2.5e-5, **kw)
eng.run(500)  # compile / load the cache, settle the list
t = time.perf_counter()
eng.run(steps)
dt = time.perf_counter() - t
print(json.dumps({"rate": eng.n * steps / dt, "rebuilds": eng.n_rebuilds}))
"""


def prepare(n: int, rho: float, prep_vc: float, workdir: Path) -> Path:
    """A static-friction packing at ``rho`` (cached)."""
    path = workdir / f"corner_speed_n{n}_rho{rho}.npz"
    if path.exists():
        return path
    sys.path.insert(0, str(HERE))
    from forcetopo.simulate.engine import Engine
    from forcetopo.simulate.initial import square_lattice
    from forcetopo.simulate.model import KN_DEFAULT

    state, _ = square_lattice(n, rp=0.2, rho0=0.60, v_init=1e-3, rng=0)
    eng = Engine(state.positions, state.radii, velocities=state.velocities,
                 kn=KN_DEFAULT, kt=0.8 * KN_DEFAULT, e_n=0.5, mu=0.5, dt=0.02,
                 walls=state.walls, wall_speed=prep_vc)
    while eng.packing_fraction() < rho:
        eng.run(1000)
    workdir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, positions=eng.positions, radii=eng.radii, velocities=eng.velocities,
             angular_velocities=eng.angular_velocities, walls=eng.wall_positions)
    os.replace(tmp, path)
    print(f"prepared {path} at rho={eng.packing_fraction():.4f}", file=sys.stderr)
    return path


def time_variant(tree: Path, state: Path, steps: int, rows: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(state), str(steps), rows],
                         env=env, cwd=str(tree), capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--base", type=Path, required=True, help="work tree of the earlier engine")
    p.add_argument("--n", type=int, default=2000)
    p.add_argument("--rho", type=float, default=0.85)
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--prep-vc", type=float, default=1e-3)
    p.add_argument("--workdir", type=Path, default=Path("/tmp/forcetopo-bench-corner"))
    args = p.parse_args(argv)
    state = prepare(args.n, args.rho, args.prep_vc, args.workdir)
    variants = (("base", args.base, "base"), ("rigid", HERE, "rigid"), ("affine", HERE, "affine"))
    rates: dict[str, list[float]] = {name: [] for name, _, _ in variants}
    for r in range(args.repeats):
        order = variants if r % 2 == 0 else variants[::-1]
        for name, tree, rows in order:
            res = time_variant(tree, state, args.steps, rows)
            rates[name].append(res["rate"])
            print(f"repeat {r}: {name:6s} {res['rate']:.3e} particle-steps/s "
                  f"({res['rebuilds']} rebuilds)", file=sys.stderr)
    med = {name: statistics.median(v) for name, v in rates.items()}
    print(f"N={args.n}, rho={args.rho}, static friction, {args.steps} steps, "
          f"{args.repeats} repeats (medians):")
    for name in rates:
        print(f"  {name:6s} {med[name]:.4e} particle-steps/s  ratio to base "
              f"{med[name] / med['base']:.3f}  (runs: "
              + ", ".join(f"{x:.3e}" for x in rates[name]) + ")")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
