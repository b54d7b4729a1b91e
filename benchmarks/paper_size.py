"""The paper's size check, N = 40,000: memory, checkpoint size and the cost of one compression.

Run by hand (never from the test suite)::

    python benchmarks/paper_size.py --json paper_size.json    # N = 40,000 against N = 2000
    python benchmarks/paper_size.py --from-json paper_size.json  # the table again

(about 8 minutes of CPU; 25 minutes of wall time on a loaded 2-core machine).

A full N = 40,000 compression 0.60 -> 0.90 at the paper's vc = 2.5e-5 is about 42 million
steps (tens of core-hours), so it is extrapolated from short runs, each measured at N = 40,000
and at N = 2000 in the same run (alternating, so that the load of a shared machine hits both):

1. **Cost per step** of the engine at three packing fractions: the rho0 = 0.60 lattice the
   compression starts from, and states compressed to 0.75 (below jamming) and 0.85 (dense)
   with the walls at ``--prep-vc`` (the states are cached in ``--workdir``, shared with
   ``benchmarks/dem.py``), each run ``--steps`` steps at the paper's vc (median of
   ``--repeats``).
2. **The full compression** [s]: the wall travel of 0.60 -> 0.90 at vc = 2.5e-5 gives the step
   count; the cost per step is interpolated linearly in rho between the measured states and
   integrated over the steps (``dem.full_compression_seconds``'s rule). For the large system
   it is the peer's cost per step times N / N_peer times the same-run per-particle-step ratio
   (:func:`extend`: its own 0.75 state is inhomogeneous, so its own integral is an upper
   bound).
3. **A run through the driver** (``forcetopo.simulate.simulate`` from the dense state,
   ``--run-steps`` steps with the exposure-averaged snapshot at the end), in a child process:
   its peak RSS (``os.wait4``), the run file's size, the checkpoint's size (the
   ``/checkpoint`` datasets), the size of one snapshot, the driver's cost per step against the
   bare engine's, and the measures of that (dense) snapshot (``snapshot_measures``, what an
   ensemble realization does per snapshot) times the number of snapshots of a full run.

Prints a table and, with ``--json``, writes every number. The numbers enter the cost model of
the ``paper`` budget (``forcetopo.ensemble.heartbeat.expected_seconds``); see
``docs/benchmarks.md`` ("The paper's size").
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402  (prepare_states, steps_to_reach, engine_from: the same states)

from forcetopo.simulate.initial import square_lattice  # noqa: E402

VC_PAPER = dem.VC_PAPER
RP = 0.2
SEED = 0


log = dem.log


def lattice_state(n: int) -> dict:
    lattice, _ = square_lattice(n, rp=RP, rho0=0.60, v_init=1e-3, rng=SEED)
    return {"positions": lattice.positions, "radii": lattice.radii,
            "velocities": lattice.velocities, "angular_velocities": lattice.angular_velocities,
            "walls": lattice.walls, "rho": np.float64(0.60)}


def states_for(n: int, *, prep_vc: float, workdir: Path) -> dict[float, dict]:
    out = {0.60: lattice_state(n)}
    for rho in (0.75, 0.85):  # one call each: a cached 0.85 (dem.py's) is reused alone
        out.update(dem.prepare_states(n, [rho], kt=0.0, rp=RP, seed=SEED, prep_vc=prep_vc,
                                      workdir=workdir, reuse=True))
    return out


def seconds_per_step(state: dict, steps: int) -> float:
    engine = dem.engine_from(state, kt=0.0, wall_speed=VC_PAPER)
    engine.run(5)  # compiled kernels, neighbour list built
    t0 = time.perf_counter()
    engine.run(steps)
    return (time.perf_counter() - t0) / steps


def full_protocol(n: int) -> tuple[int, float, float]:
    """Steps of 0.60 -> 0.90 at VC_PAPER, the disk area and the lattice's side."""
    lat = lattice_state(n)
    area = float(np.sum(np.pi * lat["radii"] ** 2))
    total = dem.steps_to_reach(0.90, area=area, walls=lat["walls"], vc=VC_PAPER, dt=dem.DT)
    return total, area, dem.inner_side(lat["walls"])


def integrate(cost_by_rho: dict[float, float], n: int) -> tuple[int, float]:
    """Steps and seconds of the full compression, cost per step linear in rho between the
    measured states (constant beyond them)."""
    total, area, side0 = full_protocol(n)
    rhos = np.array(sorted(cost_by_rho))
    cost = np.array([cost_by_rho[r] for r in rhos])
    k = np.arange(0, total, 1000, dtype=np.float64)
    side = side0 - 2.0 * VC_PAPER * dem.DT * k
    return total, float(np.interp(area / side**2, rhos, cost).sum() * 1000.0)


# ---------------------------------------------------------------------------- child: a run
def child_run(n: int, steps: int, workdir: Path, prep_vc: float) -> dict:
    """simulate() from the dense state for ``steps`` steps, then the measures of its last
    snapshot; sizes and times as a dict (the parent adds the peak RSS)."""
    import h5py

    from forcetopo.ensemble.run import measure_parameters
    from forcetopo.io import read_run
    from forcetopo.measures import CompressionDiagrams, snapshot_measures
    from forcetopo.simulate import build_config, simulate
    from forcetopo.simulate.initial import InitialState

    state = dem.prepare_states(n, [0.85], kt=0.0, rp=RP, seed=SEED, prep_vc=prep_vc,
                               workdir=workdir, reuse=True)[0.85]
    init = InitialState(np.asarray(state["positions"]), np.asarray(state["radii"]),
                        np.asarray(state["velocities"]), np.asarray(state["angular_velocities"]),
                        walls=np.asarray(state["walls"]), source="benchmark")
    config = build_config(preset="poly-kinetic",
                          overrides={"n": n, "vc": VC_PAPER, "steps": steps,
                                     "every_steps": max(1, steps // 2), "rho_min": 0.899, "rho_max": 0.90})
    out = workdir / f"paper_size_n{n}.h5"
    warm = build_config(preset="poly-kinetic", overrides={"n": 100, "steps": 20,
                                                          "every_steps": 20})
    simulate(warm, out, overwrite=True, progress=False)  # imports and compiled kernels
    t0 = time.perf_counter()
    simulate(config, out, init=init, allow_overlap=True, overwrite=True, progress=False)
    run_seconds = time.perf_counter() - t0
    with h5py.File(out, "r") as f:
        checkpoint = 0

        def add(name, obj):
            nonlocal checkpoint
            if isinstance(obj, h5py.Dataset):
                checkpoint += obj.id.get_storage_size()
        if "checkpoint" in f:
            f["checkpoint"].visititems(add)
        snap_bytes = []
        for g in f["snapshots"].values():
            size = 0

            def add_snap(name, obj):
                nonlocal size
                if isinstance(obj, h5py.Dataset):
                    size += obj.id.get_storage_size()
            g.visititems(add_snap)
            snap_bytes.append(size)
    run = read_run(out)
    snap = run.snapshots[-1]
    p = measure_parameters()
    kwargs = dict(friction="kinetic", thresholds=np.asarray(p["thresholds"], dtype=np.float64),
                  resolution=float(p["resolution"]), min_hole_area=p["min_hole_area"],
                  force_bins=np.asarray(p["force_bins"], dtype=np.float64),
                  r_bins=np.asarray(p["r_bins"], dtype=np.float64))
    snapshot_measures(snap, compression=CompressionDiagrams(), **kwargs)  # warm (compiles)
    compression = CompressionDiagrams()
    snapshot_measures(run.snapshots[0], compression=compression, **kwargs)
    t1 = time.perf_counter()  # the second snapshot of a compression: with its rate of change
    snapshot_measures(snap, compression=compression, **kwargs)
    measure_seconds = time.perf_counter() - t1
    result = {"n": n, "steps": steps, "run_seconds": run_seconds,
              "file_bytes": out.stat().st_size, "checkpoint_bytes": checkpoint,
              "snapshot_bytes": max(snap_bytes) if snap_bytes else 0,
              "snapshots_in_file": len(snap_bytes), "measure_seconds": measure_seconds}
    out.unlink()
    return result


def run_child(n: int, steps: int, workdir: Path, prep_vc: float) -> dict:
    """:func:`child_run` in a fresh process; adds its peak RSS [bytes] (``os.wait4``)."""
    cmd = [sys.executable, __file__, "--child", str(n), "--run-steps", str(steps),
           "--workdir", str(workdir), "--prep-vc", str(prep_vc)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE)
    data = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"child N={n} failed (exit {proc.returncode})")
    result = json.loads(data)
    result["peak_rss_bytes"] = int(usage.ru_maxrss) * 1024  # Linux: kB
    return result


# ---------------------------------------------------------------------------- report
def extend(report: dict) -> None:
    """The estimates derived from the measured numbers (also for ``--from-json``).

    ``scaled``: the peer's cost per step at each state times N / N_peer times the same-run
    per-particle-step ratio, interpolated linearly in rho between the lattice (0.60) and the
    dense state (0.85). The large system's own 0.75 state, compressed at ``--prep-vc``, is
    inhomogeneous (a dense layer along the walls: more contacts than the peer's at the same
    rho), so its own integral (``full_engine_seconds``) is an upper bound.
    """
    big, peer = str(report["large_n"]), str(report["peer_n"])
    sizes = {str(k): v for k, v in report["sizes"].items()}
    report["sizes"] = sizes
    ratio = report["ratio_per_particle_step"]
    k = int(big) / int(peer)
    r = lambda rho: float(np.interp(rho, [0.60, 0.85], [ratio["0.60"], ratio["0.85"]]))  # noqa
    cost = {float(rho): v * k * r(float(rho))
            for rho, v in sizes[peer]["seconds_per_step"].items()}
    _, scaled = integrate(cost, int(big))
    b, p = sizes[big], sizes[peer]
    b["full_engine_seconds_scaled"] = scaled
    b["realization_seconds_scaled"] = scaled + b["measures_seconds_full"]
    report["engine_ratio"] = scaled / p["full_engine_seconds"]
    report["measures_ratio"] = b["measures_seconds_full"] / p["measures_seconds_full"]
    report["realization_ratio"] = b["realization_seconds_scaled"] / p["realization_seconds"]
    report["realization_ratio_upper"] = b["realization_seconds"] / p["realization_seconds"]


def print_report(report: dict) -> None:
    big, peer = report["large_n"], report["peer_n"]
    print(f"# paper_size: N = {big:,} against N = {peer:,} (same run), vc = {VC_PAPER:g}, "
          f"load {report['machine']['load'][0]:.1f}, {report['started']}")
    print("| N | ms/step 0.60 | 0.75 | 0.85 | full steps | compression | measures (57 snapshots) "
          "| peak RSS | run file | checkpoint | snapshot | driver/engine |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n in (peer, big):
        s = report["sizes"][str(n)]
        ms = [1e3 * s["seconds_per_step"][k] for k in ("0.60", "0.75", "0.85")]
        comp = s.get("full_engine_seconds_scaled", s["full_engine_seconds"])
        print(f"| {n:,} | {ms[0]:.3f} | {ms[1]:.3f} | {ms[2]:.3f} | {s['full_steps']:,} | "
              f"{comp / 3600:.2f} h | {s['measures_seconds_full'] / 60:.1f} min | "
              f"{s['peak_rss_bytes'] / 1e6:.0f} MB | {s['file_bytes'] / 1e6:.1f} MB | "
              f"{s['checkpoint_bytes'] / 1e6:.1f} MB | {s['snapshot_bytes'] / 1e6:.2f} MB | "
              f"{s['driver_over_engine_dense']:.2f} |")
    print("per-particle-step cost, N = {:,} over N = {:,} (same-run median): {}".format(
        big, peer, ", ".join(f"rho {k}: {v:.2f}" for k, v in
                             report["ratio_per_particle_step"].items())))
    print(f"same-run ratios N = {big:,} / N = {peer:,}: compression {report['engine_ratio']:.1f}"
          f" (N^1.5: {(big / peer) ** 1.5:.1f}), measures {report['measures_ratio']:.1f}, "
          f"realization {report['realization_ratio']:.1f} (upper bound from the large "
          f"system's own 0.75 state: {report['realization_ratio_upper']:.1f})")


# ---------------------------------------------------------------------------- main
def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=40_000, help="the large size (default 40,000)")
    p.add_argument("--peer-n", type=int, default=2000, help="the same-run reference size")
    p.add_argument("--steps", type=int, default=2000,
                   help="timed engine steps per state at --n (the peer runs 20x as many)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--run-steps", type=int, default=1000,
                   help="steps of the driver run (child process) at --n")
    p.add_argument("--prep-vc", type=float, default=1e-2,
                   help="wall speed that prepares the 0.75 and 0.85 states [d_ave/tau_c]")
    p.add_argument("--workdir", type=Path, default=dem.WORKDIR)
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--from-json", type=Path, default=None,
                   help="print the table of an earlier --json file (nothing is run)")
    p.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.from_json is not None:
        report = json.loads(args.from_json.read_text())
        ns = sorted(int(k) for k in report["sizes"])
        report.setdefault("large_n", ns[-1])
        report.setdefault("peer_n", ns[0])
        extend(report)
        print_report(report)
        return 0
    args.workdir.mkdir(parents=True, exist_ok=True)
    if args.child is not None:
        print(json.dumps(child_run(args.child, args.run_steps, args.workdir, args.prep_vc)))
        return 0
    t_start = time.time()
    sizes = (args.peer_n, args.n)
    steps = {args.n: args.steps, args.peer_n: max(args.steps, args.steps * args.n // args.peer_n
                                                   // 1)}
    states = {n: states_for(n, prep_vc=args.prep_vc, workdir=args.workdir) for n in sizes}
    timings = {n: {rho: [] for rho in states[n]} for n in sizes}
    for rep in range(args.repeats):
        for rho in states[args.n]:
            for n in sizes:  # alternate the sizes at each state
                s = seconds_per_step(states[n][rho], steps[n])
                timings[n][rho].append(s)
                log(f"repeat {rep}: N={n} rho={rho:.2f}: {1e3 * s:.3f} ms/step "
                    f"({n / s:.3g} particle-steps/s)")
    cost = {n: {rho: statistics.median(v) for rho, v in timings[n].items()} for n in sizes}
    ratio = {rho: statistics.median(b / (a * args.n / args.peer_n) for a, b in
                                    zip(timings[args.peer_n][rho], timings[args.n][rho]))
             for rho in states[args.n]}
    full = {n: integrate(cost[n], n) for n in sizes}
    runs = {n: run_child(n, args.run_steps if n == args.n else
                         args.run_steps * args.n // args.peer_n, args.workdir, args.prep_vc)
            for n in sizes}
    from forcetopo import defaults
    from forcetopo.ensemble.heartbeat import expected_seconds

    sim = defaults.SIMULATION
    snapshots = int(round((sim["rho_max"] - sim["rho_min"]) / sim["rho_step"])) + 1
    report = {"command": " ".join(["python", "benchmarks/paper_size.py", *sys.argv[1:]]),
              "machine": {"cpu": platform.processor(), "cores": os.cpu_count(),
                          "load": os.getloadavg()},
              "started": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(t_start)),
              "sizes": {}}
    for n in sizes:
        total, seconds = full[n]
        r = runs[n]
        engine_step = cost[n][0.85]
        driver_step = r["run_seconds"] / r["steps"]
        measures = snapshots * r["measure_seconds"]
        report["sizes"][n] = {
            "seconds_per_step": {f"{rho:.2f}": v for rho, v in cost[n].items()},
            "particle_steps_per_second": {f"{rho:.2f}": n / v for rho, v in cost[n].items()},
            "full_steps": total, "full_engine_seconds": seconds,
            "driver_over_engine_dense": driver_step / engine_step,
            "measures_seconds_full": measures, "snapshots_full": snapshots,
            "realization_seconds": seconds + measures,
            "model_seconds": expected_seconds({"n": n, "vc": VC_PAPER}),
            **r}
    report["ratio_per_particle_step"] = {f"{rho:.2f}": v for rho, v in ratio.items()}
    report["large_n"], report["peer_n"] = args.n, args.peer_n
    report["elapsed_seconds"] = time.time() - t_start
    extend(report)
    print_report(report)
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
