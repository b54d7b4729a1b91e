"""Overhead of the run driver over bare engine stepping (run by hand, prints figures).

    python benchmarks/driver.py [--n 2000] [--vc 2e-3] [--repeats 3]

Runs the same compression (0.60 -> 0.90, 57 snapshots, 450-step exposures) through
``forcetopo.simulate.simulate`` (health checks, progress off, one crash-safe file rewrite per
snapshot, checkpoints) and by stepping the Engine through the same schedule with nothing else,
alternating the two, and prints the medians and their ratio. The machine is shared: compare
the ratio, not the absolute times.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from forcetopo.simulate import SimulationConfig, simulate
from forcetopo.simulate.run import make_engine, prepare_initial
from forcetopo.simulate.schedule import build_events, disk_area


def bare(config: SimulationConfig) -> float:
    start = prepare_initial(config)
    engine = make_engine(start.config, start.state)
    events = build_events(start.config, walls0=start.state.walls,
                          area=disk_area(start.state.radii), moving=True)
    t0 = time.perf_counter()
    for ev in events:
        if engine.step < ev.window_start:
            engine.run(ev.window_start - engine.step)
        if engine.step == ev.window_start:
            engine.reset_accumulator()
        engine.run(ev.step - engine.step, accumulate=True)
        engine.averaged_force()
    return time.perf_counter() - t0


def driven(config: SimulationConfig, path: Path) -> tuple[float, int]:
    t0 = time.perf_counter()
    summary = simulate(config, path, overwrite=True, progress=False)
    return time.perf_counter() - t0, summary.step


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=2000)
    p.add_argument("--vc", type=float, default=2e-3)
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    config = SimulationConfig(n=args.n, vc=args.vc)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "run.h5"
        driven(config.replace(rho_max=0.62), path)  # load the compiled kernels
        times_d, times_b = [], []
        for _ in range(args.repeats):
            td, steps = driven(config, path)
            times_d.append(td)
            times_b.append(bare(config))
            print(f"driver {td:.2f} s   bare engine {times_b[-1]:.2f} s", flush=True)
        size = path.stat().st_size / 1e6
    d, b = statistics.median(times_d), statistics.median(times_b)
    print(f"N={args.n}, vc={args.vc:g}: {steps:,} steps, file {size:.1f} MB")
    print(f"median driver {d:.2f} s, bare engine {b:.2f} s, driver/bare = {d / b:.3f} "
          f"({args.n * steps / d:.3g} vs {args.n * steps / b:.3g} particle-steps/s)")


if __name__ == "__main__":
    main()
