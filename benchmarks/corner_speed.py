"""Engine speed with rigid and affine wall rows, against the engine before ``wall_rows``.

Run by hand (never from the test suite)::

    git worktree add --detach corner-base a34e889    # the engine before wall_rows
    python benchmarks/corner_speed.py --base corner-base

It prepares one dense packing (the paper's lattice of ``--n`` disks compressed to ``--rho``
with static friction at ``--prep-vc``; cached in ``--workdir``) and starts three engines on it,
each in its own process, with the walls at the paper's ``vc``: ``base`` (the tree given by
``--base``), ``rigid`` and ``affine`` (this tree). They then step ``--chunk`` steps in turn,
``--rounds`` times, so that all three see the same load of the shared machine; it prints
particle-steps per second (bulk disks x steps / seconds of the stepping loop) and the median
over rounds of each engine's speed relative to ``base`` in the same round.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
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
rows = sys.argv[2]
kw = {} if rows == "base" else {"wall_rows": rows}
eng = Engine(a["positions"], a["radii"], velocities=a["velocities"],
             angular_velocities=a["angular_velocities"], kn=KN_DEFAULT, kt=0.8 * KN_DEFAULT,
             e_n=0.5, mu=0.5, dt=0.02, walls=a["walls"], wall_speed=2.5e-5, **kw)
eng.run(500)  # compile / load the cache, settle the list
print("ready", flush=True)
for line in sys.stdin:
    steps = int(line)
    t = time.perf_counter()
    eng.run(steps)
    print(json.dumps({"seconds": time.perf_counter() - t, "rebuilds": eng.n_rebuilds}),
          flush=True)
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


def start_child(tree: Path, state: Path, rows: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(tree))
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(state), rows], env=env,
                             cwd=str(tree), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                             text=True)
    assert child.stdout.readline().strip() == "ready"
    return child


def step_child(child: subprocess.Popen, steps: int) -> float:
    child.stdin.write(f"{steps}\n")
    child.stdin.flush()
    return json.loads(child.stdout.readline())["seconds"]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--base", type=Path, required=True, help="work tree of the earlier engine")
    p.add_argument("--n", type=int, default=2000)
    p.add_argument("--rho", type=float, default=0.85)
    p.add_argument("--chunk", type=int, default=2000, help="steps per timed chunk")
    p.add_argument("--rounds", type=int, default=40)
    p.add_argument("--prep-vc", type=float, default=1e-3)
    p.add_argument("--workdir", type=Path,
                   default=Path(tempfile.gettempdir()) / "forcetopo-bench-corner")
    args = p.parse_args(argv)
    state = prepare(args.n, args.rho, args.prep_vc, args.workdir)
    names = ("base", "rigid", "affine")
    trees = {"base": args.base, "rigid": HERE, "affine": HERE}
    children = {name: start_child(trees[name], state, name) for name in names}
    seconds: dict[str, list[float]] = {name: [] for name in names}
    try:
        for r in range(args.rounds):
            order = names[r % 3:] + names[:r % 3]
            for name in order:
                seconds[name].append(step_child(children[name], args.chunk))
    finally:
        for child in children.values():
            child.stdin.close()
            child.wait()
    rate = {name: [args.n * args.chunk / t for t in v] for name, v in seconds.items()}
    print(f"N={args.n}, rho={args.rho}, static friction, {args.rounds} rounds of {args.chunk} "
          "steps, the three engines side by side in turn:")
    for name in names:
        ratios = [b / t for b, t in zip(seconds["base"], seconds[name])]
        print(f"  {name:6s} median {statistics.median(rate[name]):.4e}, best "
              f"{max(rate[name]):.4e} particle-steps/s; speed / base per round: median "
              f"{statistics.median(ratios):.3f} (quartiles "
              f"{statistics.quantiles(ratios, n=4)[0]:.3f}..{statistics.quantiles(ratios, n=4)[2]:.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
