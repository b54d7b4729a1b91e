"""Benchmark of the DEM engine against LAMMPS on the same states, with a physics cross-check.

Run by hand (never from the test suite)::

    python benchmarks/dem.py                       # full run: N = 2000 and 8000, 20,000 steps
    python benchmarks/dem.py --n 2000 --steps 2000 --repeats 1   # quick look

For each N it prepares packings at rho ~ 0.65, 0.85 and 0.90 with forcetopo's Engine (the
paper's square lattice at rho0 = 0.60 inside four walls, compressed at a faster wall speed,
``--prep-vc``, so that preparation takes minutes rather than the 9.4 million steps of the
paper's speed; the states are cached in ``--workdir``). From each state it then times
``--steps`` steps of forcetopo (one thread) and of LAMMPS (``lmp``, one core) with the walls
moving at the paper's ``vc``, alternating the two in every repeat, and prints particle-steps
per second (bulk disks x steps / wall-clock seconds of the stepping loop, set-up excluded for
both), the medians over ``--repeats`` and the ratio. It then compares the two final states
(overlaps, coordination), checks the head-on restitution of both codes, estimates the time of
a full N = 2000 compression 0.60 -> 0.90 at the paper's ``vc``, and measures the ``--threads``
speed-up at N = 40,000 if the engine runs multi-threaded.

LAMMPS (Debian: ``apt-get install lammps``) is a benchmark-only peer; see
``lammps_input.py`` for the mapping of the model onto LAMMPS commands.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import lammps_input as li  # noqa: E402

from forcetopo.errors import SimulationError  # noqa: E402
from forcetopo.simulate.engine import Engine  # noqa: E402
from forcetopo.simulate.initial import square_lattice  # noqa: E402
from forcetopo.simulate.model import KN_DEFAULT, collision_time, damping_from_restitution  # noqa: E402

#: The paper's wall speed [d_ave / tau_c] and time step [tau_c].
VC_PAPER = 2.5e-5
DT = 0.02
E_N = 0.5
MU = 0.5

FRICTION_KT = {"kinetic": 0.0, "static": 0.8 * KN_DEFAULT}


#: Where the prepared states are cached (shared with ``paper_size.py``).
WORKDIR = Path(tempfile.gettempdir()) / "forcetopo-bench-dem"


def log(msg: str) -> None:
    """Progress and diagnostics go to stderr."""
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------- states
def check_finite(engine: Engine, what: str) -> None:
    """Stop on non-finite values; only warn about other failures of the health check.

    With static friction a disk wedged in a corner pocket between two wall rows is crushed as
    the walls advance (the same happens in LAMMPS); the health check exempts such disks'
    wall contacts from its 40% overlap limit (``docs/model.md``, "Walls"), and any other
    overlap warning here leaves the states fine for timing.
    """
    try:
        engine.check_health()
    except SimulationError as exc:
        if "non-finite" in str(exc):
            raise
        log(f"  warning ({what}): {exc}")


def inner_side(walls) -> float:
    """Side of the inner box (between the walls' inner tangent lines) [d_ave]; square box."""
    return float(walls[1] - walls[0] - 1.0)


def steps_to_reach(rho: float, *, area: float, walls, vc: float, dt: float) -> int:
    """Steps for walls moving inward at ``vc`` to bring a square box to packing fraction ``rho``."""
    target = math.sqrt(area / rho)
    return max(0, int(math.ceil((inner_side(walls) - target) / (2.0 * vc * dt))))


def engine_from(state: dict, *, kt: float, wall_speed: float, skin: float | None = None) -> Engine:
    """A fresh Engine (zero springs) on ``state``."""
    kwargs = {} if skin is None else {"skin": skin}
    return Engine(
        state["positions"], state["radii"], velocities=state["velocities"],
        angular_velocities=state["angular_velocities"], kn=KN_DEFAULT, kt=kt, e_n=E_N, mu=MU,
        dt=DT, walls=state["walls"], wall_speed=wall_speed, **kwargs,
    )


def lattice_engine(n: int, *, rp: float, seed: int, kt: float, wall_speed: float):
    """The benchmark's start: N disks on a square lattice at packing fraction 0.60 (radius
    spread ``rp``, initial speeds 1e-3) and an engine on them compressing at ``wall_speed``
    [d_ave/tau_c]; returns the lattice, the engine and the disks' total area."""
    lattice, _ = square_lattice(n, rp=rp, rho0=0.60, v_init=1e-3, rng=seed)
    engine = Engine(
        lattice.positions, lattice.radii, velocities=lattice.velocities,
        angular_velocities=lattice.angular_velocities, kn=KN_DEFAULT, kt=kt, e_n=E_N, mu=MU,
        dt=DT, walls=lattice.walls, wall_speed=wall_speed,
    )
    return lattice, engine, float(np.sum(np.pi * lattice.radii**2))


def snapshot_of(engine: Engine) -> dict:
    return {
        "positions": engine.positions,
        "radii": engine.radii,
        "velocities": engine.velocities,
        "angular_velocities": engine.angular_velocities,
        "walls": engine.wall_positions,
        "rho": np.float64(engine.packing_fraction()),
    }


def prepare_states(n: int, rhos, *, kt: float, rp: float, seed: int, prep_vc: float,
                   workdir: Path, reuse: bool) -> dict[float, dict]:
    """Compress the paper's lattice (rho0 = 0.60) with forcetopo's Engine; cache as .npz.

    The states are prepared with the friction model (``kt``) they are benchmarked with: with
    static friction the packing jams at a lower packing fraction than with kinetic friction.
    """
    rhos = sorted(rhos)
    paths = {rho: workdir / f"state_n{n}_rho{rho:.3f}_kt{kt:.4f}_rp{rp}_seed{seed}_vc{prep_vc:g}.npz"
             for rho in rhos}
    if reuse and all(p.exists() for p in paths.values()):
        out = {}
        for rho, p in paths.items():
            with np.load(p, allow_pickle=False) as z:
                out[rho] = {k: z[k] for k in z.files}
        log(f"N={n}: reusing cached states {', '.join(str(p.name) for p in paths.values())}")
        return out
    lattice, engine, area = lattice_engine(n, rp=rp, seed=seed, kt=kt, wall_speed=prep_vc)
    out = {}
    t0 = time.perf_counter()
    for rho in rhos:
        total = steps_to_reach(rho, area=area, walls=lattice.walls, vc=prep_vc, dt=DT)
        while engine.step < total:
            chunk = min(50_000, total - engine.step)
            engine.run(chunk)
            check_finite(engine, f"preparing N={n}")
            rate = n * engine.step / (time.perf_counter() - t0)
            log(f"  prepare N={n}: step {engine.step}/{total} rho={engine.packing_fraction():.4f} "
                f"({rate:.3g} particle-steps/s)")
        state = snapshot_of(engine)
        out[rho] = state
        tmp = paths[rho].with_suffix(".tmp.npz")
        np.savez(tmp, **state)
        os.replace(tmp, paths[rho])
        log(f"N={n}: state at rho={float(state['rho']):.4f} after {engine.step} steps "
            f"(vc={prep_vc:g}), Z={engine.coordination():.3f}, "
            f"max overlap {100 * engine.max_overlap_fraction():.1f}% of the smaller diameter")
    return out


# ---------------------------------------------------------------------------- geometry
def contact_overlaps(positions, radii, wall_disks) -> tuple[np.ndarray, np.ndarray]:
    """Overlaps of bulk-bulk and bulk-wall contacts from geometry alone [d_ave]."""
    from scipy.spatial import cKDTree

    positions = np.asarray(positions, np.float64)
    radii = np.asarray(radii, np.float64)
    rmax = float(radii.max())
    tree = cKDTree(positions)
    pairs = tree.query_pairs(2.0 * rmax, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    ov = radii[i] + radii[j] - np.hypot(*(positions[i] - positions[j]).T)
    bulk = ov[ov > 0.0]
    wall = np.zeros(0)
    if len(wall_disks):
        wtree = cKDTree(np.asarray(wall_disks, np.float64))
        hits = wtree.query_ball_point(positions, rmax + 0.5)
        ii = np.repeat(np.arange(len(positions)), [len(h) for h in hits])
        jj = np.fromiter((k for h in hits for k in h), dtype=np.int64, count=len(ii))
        if len(ii):
            wov = radii[ii] + 0.5 - np.hypot(*(positions[ii] - wall_disks[jj]).T)
            wall = wov[wov > 0.0]
    return bulk, wall


def overlap_stats(positions, radii, wall_disks) -> dict[str, float]:
    """Mean, 99th percentile and max contact overlap [% of d_ave] and coordination Z.

    The maximum is also given separately over bulk-bulk and bulk-wall contacts.
    """
    bulk, wall = contact_overlaps(positions, radii, wall_disks)
    allov = np.concatenate([bulk, wall])
    n = len(radii)
    return {
        "mean_pct": 100 * float(allov.mean()) if allov.size else 0.0,
        "p99_pct": 100 * float(np.percentile(allov, 99)) if allov.size else 0.0,
        "max_pct": 100 * float(allov.max()) if allov.size else 0.0,
        "max_bulk_pct": 100 * float(bulk.max()) if bulk.size else 0.0,
        "max_wall_pct": 100 * float(wall.max()) if wall.size else 0.0,
        "Z": (2 * bulk.size + wall.size) / n,
        "contacts": int(allov.size),
    }


# ---------------------------------------------------------------------------- timing
def time_forcetopo(state: dict, *, kt: float, nsteps: int,
                   skin: float | None) -> tuple[float, float, Engine]:
    """Wall-clock and CPU seconds of ``nsteps`` steps of a fresh Engine on ``state``."""
    engine = engine_from(state, kt=kt, wall_speed=VC_PAPER, skin=skin)
    t0 = time.perf_counter()
    c0 = time.process_time()
    engine.run(nsteps)
    cpu = time.process_time() - c0
    elapsed = time.perf_counter() - t0
    check_finite(engine, "timed run")
    return elapsed, cpu, engine


def lammps_files(state: dict, *, kt: float, nsteps: int, workdir: Path, tag: str,
                 skin: float) -> tuple[Path, dict]:
    """Write data file and input script for ``state``; returns the input path and ID ranges."""
    rows = li.wall_disk_rows(state["walls"])
    data = workdir / f"{tag}.data"
    ids = li.write_data_file(
        data, state["positions"], state["radii"], velocities=state["velocities"],
        angular_velocities=state["angular_velocities"], wall_rows=rows,
    )
    law = li.ContactLaw.from_restitution(kn=KN_DEFAULT, kt=kt, e_n=E_N, mu=MU, dt=DT)
    script = workdir / f"{tag}.in"
    li.write_input_script(
        script, data_file=data.name, law=law, runs=[(nsteps, f"{tag}.final.dump")],
        id_ranges=ids, wall_speed=VC_PAPER, skin=skin,
    )
    return script, ids


def time_lammps(script: Path, *, lmp: str) -> li.LammpsRun:
    runs = li.run_lammps(script.name, log_file=script.with_suffix(".log").name, lmp=lmp,
                         cwd=script.parent)
    return runs[-1]


# ---------------------------------------------------------------------------- collisions
def head_on_forcetopo(v0: float = 0.1) -> tuple[float, float]:
    """Restitution and contact duration of a head-on collision of two unit disks (no walls)."""
    gap = 0.02
    pos = np.array([[-0.5 - gap / 2, 0.0], [0.5 + gap / 2, 0.0]])
    vel = np.array([[v0 / 2, 0.0], [-v0 / 2, 0.0]])
    engine = Engine(pos, np.array([0.5, 0.5]), velocities=vel, kn=KN_DEFAULT, kt=0.0, e_n=E_N,
                    mu=MU, dt=DT, walls=None)
    times, gaps = [], []
    nsteps = int(round(3.0 / DT))
    for _ in range(nsteps):
        engine.run(1)
        p = engine.positions
        times.append(engine.time)
        gaps.append(p[1, 0] - p[0, 0] - 1.0)
    v = engine.velocities
    return (v[1, 0] - v[0, 0]) / v0, _contact_duration(np.array(times), np.array(gaps))


def head_on_lammps(workdir: Path, *, lmp: str, v0: float = 0.1, dt: float = DT) -> tuple[float, float]:
    """The same collision in LAMMPS (velocity Verlet)."""
    gap = 0.02
    law = li.ContactLaw.from_restitution(kn=KN_DEFAULT, kt=0.0, e_n=E_N, mu=MU, dt=dt)
    ids = li.write_data_file(
        workdir / "headon.data", [[-0.5 - gap / 2, 0.0], [0.5 + gap / 2, 0.0]], [0.5, 0.5],
        velocities=[[v0 / 2, 0.0], [-v0 / 2, 0.0]],
    )
    nsteps = int(round(3.0 / dt))
    li.write_input_script(
        workdir / "headon.in", data_file="headon.data", law=law, runs=[(nsteps, None)],
        id_ranges=ids, trajectory_file="headon.traj", trajectory_every=1,
    )
    li.run_lammps("headon.in", log_file="headon.log", lmp=lmp, cwd=workdir)
    frames = (workdir / "headon.traj").read_text().split("ITEM: TIMESTEP\n")[1:]
    times, gaps, vrel = [], [], []
    for frame in frames:
        lines = frame.splitlines()
        rows = np.loadtxt(lines[8:10])
        rows = rows[np.argsort(rows[:, 0])]
        times.append(int(lines[0]) * dt)
        gaps.append(rows[1, 2] - rows[0, 2] - 1.0)
        vrel.append(rows[1, 4] - rows[0, 4])
    return vrel[-1] / v0, _contact_duration(np.array(times), np.array(gaps))


def _contact_duration(times: np.ndarray, gaps: np.ndarray) -> float:
    """Time between the linearly interpolated zero crossings of the gap (first contact only)."""
    inside = np.flatnonzero(gaps < 0.0)
    a, b = inside[0], inside[-1]

    def cross(k):  # zero crossing between samples k and k+1
        return times[k] + (0.0 - gaps[k]) * (times[k + 1] - times[k]) / (gaps[k + 1] - gaps[k])

    return cross(b) - cross(a - 1)


# ---------------------------------------------------------------------------- estimate
def full_compression_seconds(rates_by_rho: dict[float, float], *, n: int = 2000, rp: float,
                             seed: int) -> tuple[int, float]:
    """Steps and wall-clock time of the paper's compression 0.60 -> 0.90 at ``VC_PAPER``.

    The cost per step is interpolated linearly in rho between the measured states (constant
    beyond the measured range) and integrated over the wall travel.
    """
    lattice, rho_start = square_lattice(n, rp=rp, rho0=0.60, v_init=1e-3, rng=seed)
    area = float(np.sum(np.pi * lattice.radii**2))
    side0 = inner_side(lattice.walls)
    total = steps_to_reach(0.90, area=area, walls=lattice.walls, vc=VC_PAPER, dt=DT)
    rhos = np.array(sorted(rates_by_rho))
    sec_per_step = np.array([n / rates_by_rho[r] for r in rhos])
    k = np.arange(0, total, 1000, dtype=np.float64)
    side = side0 - 2.0 * VC_PAPER * DT * k
    cost = np.interp(area / side**2, rhos, sec_per_step)
    return total, float(cost.sum() * 1000.0)


def full_compression_run(friction: str, *, n: int, rp: float, seed: int, workdir: Path,
                         vc: float = VC_PAPER, marks=(0.85, 0.90), pin: int | None = None) -> dict:
    """Run the paper's compression 0.60 -> 0.90 at ``vc`` with forcetopo, timed (on core
    ``pin`` if given).

    Returns the wall-clock and CPU times and, at each packing fraction of ``marks``, the
    overlap statistics (the states are saved in ``workdir``).
    """
    if pin is not None:
        cores = os.sched_getaffinity(0)
        os.sched_setaffinity(0, {pin})
        try:
            return full_compression_run(friction, n=n, rp=rp, seed=seed, workdir=workdir,
                                        vc=vc, marks=marks)
        finally:
            os.sched_setaffinity(0, cores)
    kt = FRICTION_KT[friction]
    lattice, engine, area = lattice_engine(n, rp=rp, seed=seed, kt=kt, wall_speed=vc)
    out = {"code": "forcetopo", "friction": friction, "n": n, "vc": vc, "marks": {}}
    engine.run(10)  # compile outside the timing
    t0 = time.perf_counter()
    c0 = time.process_time()
    for rho in sorted(marks):
        total = steps_to_reach(rho, area=area, walls=lattice.walls, vc=vc, dt=DT)
        while engine.step < total:
            engine.run(min(100_000, total - engine.step))
            try:
                engine.check_health()  # as the driver does
            except SimulationError as exc:
                out["failed"] = {"step": engine.step, "rho": engine.packing_fraction(),
                                 "message": str(exc),
                                 **overlap_stats(engine.positions, engine.radii,
                                                 engine.wall_disks())}
                out["steps"] = engine.step
                out["seconds"] = time.perf_counter() - t0
                log(f"  full compression ({friction}) stopped: {exc}")
                return out
            elapsed = time.perf_counter() - t0
            log(f"  full compression ({friction}) N={n}: step {engine.step}/{total} "
                f"rho={engine.packing_fraction():.4f} {elapsed:.0f} s "
                f"({n * engine.step / elapsed:.3g} particle-steps/s)")
        stats = overlap_stats(engine.positions, engine.radii, engine.wall_disks())
        stats.update(rho=engine.packing_fraction(), step=engine.step,
                     seconds=time.perf_counter() - t0, Z_engine=engine.coordination(),
                     kinetic_energy=engine.kinetic_energy())
        out["marks"][rho] = stats
        np.savez(workdir / f"full_{friction}_n{n}_vc{vc:g}_rho{rho:.3f}.npz", **snapshot_of(engine))
    out["steps"] = engine.step
    out["seconds"] = time.perf_counter() - t0
    out["cpu_seconds"] = time.process_time() - c0
    return out


def lammps_compression_start(friction: str, *, n: int, rp: float, seed: int, workdir: Path,
                             lmp: str, vc: float = VC_PAPER, marks=(0.85, 0.90),
                             skin: float = 0.3, pin: int | None = None) -> dict:
    """Start the same compression in LAMMPS (from the same lattice, walls and velocities) as
    a background process (on core ``pin`` if given); :func:`lammps_compression_finish` waits
    for it. Its stepping loops are timed by LAMMPS itself (sum of the ``Loop time`` lines)."""
    kt = FRICTION_KT[friction]
    lattice, _ = square_lattice(n, rp=rp, rho0=0.60, v_init=1e-3, rng=seed)
    area = float(np.sum(np.pi * lattice.radii**2))
    tag = f"lmpfull_{friction}_n{n}_vc{vc:g}"
    ids = li.write_data_file(
        workdir / f"{tag}.data", lattice.positions, lattice.radii,
        velocities=lattice.velocities, angular_velocities=lattice.angular_velocities,
        wall_rows=li.wall_disk_rows(lattice.walls),
    )
    marks = sorted(marks)
    totals = [steps_to_reach(rho, area=area, walls=lattice.walls, vc=vc, dt=DT) for rho in marks]
    segments = [(b - a, f"{tag}_rho{rho:.3f}.dump")
                for a, b, rho in zip([0] + totals[:-1], totals, marks)]
    law = li.ContactLaw.from_restitution(kn=KN_DEFAULT, kt=kt, e_n=E_N, mu=MU, dt=DT)
    li.write_input_script(workdir / f"{tag}.in", data_file=f"{tag}.data", law=law, runs=segments,
                          id_ranges=ids, wall_speed=vc, skin=skin)
    log(f"  LAMMPS compression ({friction}) N={n} at vc={vc:g}: {totals[-1]} steps ...")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    cmd = [lmp, "-in", f"{tag}.in", "-log", f"{tag}.log", "-screen", "none", "-nocite"]
    proc = subprocess.Popen(cmd, cwd=workdir, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL,
                            preexec_fn=(lambda: os.sched_setaffinity(0, {pin})) if pin is not None
                            else None)
    return {"proc": proc, "t0": time.perf_counter(), "tag": tag, "friction": friction, "n": n,
            "vc": vc, "marks": marks, "totals": totals, "segments": segments, "area": area,
            "walls": lattice.walls, "workdir": workdir}


def lammps_compression_finish(ctx: dict) -> dict:
    """Wait for the LAMMPS compression started by :func:`lammps_compression_start`; its
    wall-clock and CPU times (the process's, from ``os.wait4``) and overlaps at the marks."""
    proc = ctx["proc"]
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - ctx["t0"]
    workdir, tag, vc = ctx["workdir"], ctx["tag"], ctx["vc"]
    text = (workdir / f"{tag}.log").read_text()
    if proc.returncode != 0:
        raise RuntimeError(f"LAMMPS failed (exit {proc.returncode}):\n"
                           + "\n".join(text.splitlines()[-15:]))
    runs = li.parse_loop_time(text)
    out = {"code": "lammps", "friction": ctx["friction"], "n": ctx["n"], "vc": vc, "marks": {},
           "steps": sum(r.steps for r in runs), "seconds": sum(r.loop_time for r in runs),
           "process_seconds": wall,
           # CPU time of the whole LAMMPS process (set-up included: well under a second)
           "cpu_seconds": usage.ru_utime + usage.ru_stime}
    marks, totals, segments = ctx["marks"], ctx["totals"], ctx["segments"]
    area, walls = ctx["area"], ctx["walls"]
    elapsed = 0.0
    for rho, total, run, (_, dump_name) in zip(marks, totals, runs, segments):
        elapsed += run.loop_time
        dump = li.read_dump(workdir / dump_name)
        bulk = dump["type"] == li.BULK_TYPE
        pos = np.column_stack([dump["x"][bulk], dump["y"][bulk]])
        wall_pos = np.column_stack([dump["x"][~bulk], dump["y"][~bulk]])
        stats = overlap_stats(pos, dump["radius"][bulk], wall_pos)
        side = inner_side(walls) - 2.0 * vc * DT * total
        stats.update(rho=area / side**2, step=total, seconds=elapsed)
        out["marks"][rho] = stats
    return out


def compare_from_state(state: dict, *, friction: str, nsteps: int, segments: int,
                       workdir: Path, lmp: str, skin: float) -> list[dict]:
    """Run forcetopo and LAMMPS from ``state`` (walls at the paper's vc) and compare the
    overlap statistics after each of ``segments`` equal segments of ``nsteps`` steps."""
    kt = FRICTION_KT[friction]
    seg = max(1, nsteps // segments)
    engine = engine_from(state, kt=kt, wall_speed=VC_PAPER)
    out = []
    tag = f"compare_{friction}"
    data = workdir / f"{tag}.data"
    ids = li.write_data_file(data, state["positions"], state["radii"],
                             velocities=state["velocities"],
                             angular_velocities=state["angular_velocities"],
                             wall_rows=li.wall_disk_rows(state["walls"]))
    law = li.ContactLaw.from_restitution(kn=KN_DEFAULT, kt=kt, e_n=E_N, mu=MU, dt=DT)
    runs = [(seg, f"{tag}_{k}.dump") for k in range(segments)]
    li.write_input_script(workdir / f"{tag}.in", data_file=data.name, law=law, runs=runs,
                          id_ranges=ids, wall_speed=VC_PAPER, skin=skin)
    li.run_lammps(f"{tag}.in", log_file=f"{tag}.log", lmp=lmp, cwd=workdir)
    for k in range(segments):
        engine.run(seg)
        s_f = overlap_stats(engine.positions, engine.radii, engine.wall_disks())
        dump = li.read_dump(workdir / runs[k][1])
        bulk = dump["type"] == li.BULK_TYPE
        s_l = overlap_stats(np.column_stack([dump["x"][bulk], dump["y"][bulk]]),
                            dump["radius"][bulk],
                            np.column_stack([dump["x"][~bulk], dump["y"][~bulk]]))
        out.append({"step": (k + 1) * seg, "rho": engine.packing_fraction(),
                    "forcetopo": s_f, "lammps": s_l})
    return out


# ---------------------------------------------------------------------------- threads
def threads_speedup(nthreads: int, *, n: int, nsteps: int, repeats: int, rp: float, seed: int,
                    rho: float, prep_vc: float, workdir: Path, reuse: bool) -> list[dict] | None:
    """Speed-up of ``nthreads`` over one thread (kinetic friction) at ``n`` disks.

    Measured on the rho0 = 0.60 lattice and on a state compressed to ``rho`` at ``prep_vc``;
    1-thread and k-thread runs alternate, medians are reported. None if the Engine has no
    ``threads`` option.
    """
    if "threads" not in inspect.signature(Engine.__init__).parameters:
        return None
    lattice, _ = square_lattice(n, rp=rp, rho0=0.60, v_init=1e-3, rng=seed)
    states = {0.60: {"positions": lattice.positions, "radii": lattice.radii,
                     "velocities": lattice.velocities,
                     "angular_velocities": lattice.angular_velocities, "walls": lattice.walls,
                     "rho": np.float64(0.60)}}
    states.update(prepare_states(n, [rho], kt=0.0, rp=rp, seed=seed, prep_vc=prep_vc,
                                 workdir=workdir, reuse=reuse))

    def rate(state, threads: int) -> float:
        engine = Engine(state["positions"], state["radii"], velocities=state["velocities"],
                        angular_velocities=state["angular_velocities"], kn=KN_DEFAULT, kt=0.0,
                        e_n=E_N, mu=MU, dt=DT, walls=state["walls"], wall_speed=VC_PAPER,
                        threads=threads)
        engine.run(5)  # compile the parallel kernels outside the timing
        t0 = time.perf_counter()
        engine.run(nsteps)
        return n * nsteps / (time.perf_counter() - t0)

    out = []
    for key, state in states.items():
        one, many = [], []
        for _ in range(repeats):
            one.append(rate(state, 1))
            many.append(rate(state, nthreads))
        out.append({"n": n, "rho": float(state["rho"]), "steps": nsteps, "threads": nthreads,
                    "rate_1": statistics.median(one), "rate_k": statistics.median(many),
                    "speedup": statistics.median(m / o for m, o in zip(many, one))})
        log(f"  threads N={n} rho={float(state['rho']):.3f}: 1 thread {one}, "
            f"{nthreads} threads {many}")
    return out


# ---------------------------------------------------------------------------- main
def machine_info(lmp: str) -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    version = "not found"
    if shutil.which(lmp):
        out = subprocess.run([lmp, "-h"], capture_output=True, text=True).stdout
        line = next((ln for ln in out.splitlines() if "Simulator" in ln), "")
        version = line.split("Simulator -", 1)[-1].strip() or "unknown"
    try:
        load = os.getloadavg()
    except OSError:
        load = (float("nan"),) * 3
    return {"nproc": os.cpu_count(), "cpu": cpu, "python": platform.python_version(),
            "lammps": version, "loadavg": [round(v, 2) for v in load]}


def parse_args(argv=None) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, nargs="+", default=[2000, 8000], help="bulk disk counts")
    p.add_argument("--rho", type=float, nargs="+", default=[0.65, 0.85, 0.90],
                   help="packing fractions of the benchmark states")
    p.add_argument("--steps", type=int, default=20_000, help="timed steps per run")
    p.add_argument("--repeats", type=int, default=3, help="repeats; medians are reported")
    p.add_argument("--friction", nargs="+", choices=sorted(FRICTION_KT),
                   default=["kinetic", "static"], help="friction models to time")
    p.add_argument("--rp", type=float, default=0.2, help="polydispersity")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--prep-vc", type=float, default=1e-3,
                   help="wall speed used to prepare the states [d_ave/tau_c]")
    p.add_argument("--skin", type=float, default=None,
                   help="forcetopo neighbour skin (default: the engine's)")
    p.add_argument("--lammps-skin", type=float, default=0.3, help="LAMMPS neighbour skin")
    p.add_argument("--lmp", default="lmp", help="LAMMPS binary")
    p.add_argument("--skip-lammps", action="store_true")
    p.add_argument("--threads", type=int, default=2, help="threads for the speed-up figure")
    p.add_argument("--threads-n", type=int, default=40_000)
    p.add_argument("--threads-steps", type=int, default=2000)
    p.add_argument("--threads-rho", type=float, default=0.85,
                   help="packing fraction of the dense N=--threads-n state")
    p.add_argument("--threads-prep-vc", type=float, default=1e-2,
                   help="wall speed used to prepare that state [d_ave/tau_c]")
    p.add_argument("--workdir", type=Path, default=WORKDIR)
    p.add_argument("--no-reuse", action="store_true", help="re-prepare cached states")
    p.add_argument("--json", type=Path, default=None, help="also write all figures as JSON")
    p.add_argument("--full-compression", nargs="+", choices=sorted(FRICTION_KT), default=None,
                   help="instead of the benchmark, time a full N=2000 compression "
                        "0.60 -> 0.90 (default at the paper's vc=2.5e-5: minutes per model)")
    p.add_argument("--compression-vc", type=float, default=VC_PAPER,
                   help="wall speed of --full-compression [d_ave/tau_c]")
    p.add_argument("--compare-from", type=Path, default=None,
                   help="instead of the benchmark, run both codes from this state (.npz written "
                        "by this script) for --steps steps in --segments segments and compare "
                        "overlaps after each (first --friction model)")
    p.add_argument("--segments", type=int, default=5)
    p.add_argument("--codes", nargs="+", choices=["forcetopo", "lammps"],
                   default=["forcetopo", "lammps"],
                   help="which codes run --full-compression (both: started together)")
    p.add_argument("--pin", action="store_true",
                   help="--full-compression: forcetopo on core 0, LAMMPS on core 1")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    if args.compare_from is not None:
        with np.load(args.compare_from, allow_pickle=False) as z:
            state = {k: z[k] for k in z.files}
        friction = args.friction[0]
        rows = compare_from_state(state, friction=friction, nsteps=args.steps,
                                  segments=args.segments, workdir=args.workdir, lmp=args.lmp,
                                  skin=args.lammps_skin)
        print(f"from {args.compare_from.name} ({friction}), walls at vc={VC_PAPER:g}; "
              "overlaps in % of d_ave (max split bulk-bulk / bulk-wall):")
        for r in rows:
            for code in ("forcetopo", "lammps"):
                st = r[code]
                print(f"  step {r['step']:>8} rho={r['rho']:.4f} {code:>9}: mean "
                      f"{st['mean_pct']:.3f} p99 {st['p99_pct']:.3f} max {st['max_pct']:.3f} "
                      f"({st['max_bulk_pct']:.3f} / {st['max_wall_pct']:.3f}) Z={st['Z']:.3f}")
        if args.json:
            args.json.write_text(json.dumps(rows, indent=1, default=float))
        return 0
    if args.full_compression:
        results = []
        info = machine_info(args.lmp)
        print(f"machine: {info['nproc']} cores, {info['cpu']}, load {info['loadavg']}; "
              f"LAMMPS: {info['lammps']}", flush=True)
        for friction in args.full_compression:
            # both codes started together (LAMMPS in the background, forcetopo here), so that
            # the load of the machine is the same for both
            pins = (1, 0) if args.pin else (None, None)
            ctx = (lammps_compression_start(friction, n=2000, rp=args.rp, seed=args.seed,
                                            workdir=args.workdir, lmp=args.lmp,
                                            vc=args.compression_vc, skin=args.lammps_skin,
                                            pin=pins[0])
                   if "lammps" in args.codes else None)
            pair = []
            if "forcetopo" in args.codes:
                pair.append(full_compression_run(friction, n=2000, rp=args.rp, seed=args.seed,
                                                 workdir=args.workdir, vc=args.compression_vc,
                                                 pin=pins[1]))
            if ctx is not None:
                pair.append(lammps_compression_finish(ctx))
            for res in pair:
                code = res["code"]
                results.append(res)
                print(f"{code}: compression N=2000 0.60->0.90 at vc={res['vc']:g} ({friction}): "
                      f"{res['steps']} steps in {res['seconds'] / 60:.2f} min "
                      f"({2000 * res['steps'] / res['seconds']:.3e} particle-steps/s), CPU "
                      f"{res['cpu_seconds'] / 60:.2f} min", flush=True)
                for rho, st in res["marks"].items():
                    print(f"  at rho={st['rho']:.4f}: overlap mean {st['mean_pct']:.2f}% p99 "
                          f"{st['p99_pct']:.2f}% max {st['max_pct']:.2f}% of d_ave (bulk-bulk "
                          f"{st['max_bulk_pct']:.2f}%, bulk-wall {st['max_wall_pct']:.2f}%), "
                          f"Z={st['Z']:.3f}", flush=True)
                if "failed" in res:
                    st = res["failed"]
                    print(f"  STOPPED at step {st['step']} rho={st['rho']:.4f}: {st['message']}; "
                          f"overlap mean {st['mean_pct']:.2f}% p99 {st['p99_pct']:.2f}% max "
                          f"{st['max_pct']:.2f}%", flush=True)
            if len(pair) == 2:
                ft, lm = pair
                print(f"LAMMPS / forcetopo ({friction}, started together): CPU time "
                      f"{lm['cpu_seconds'] / ft['cpu_seconds']:.2f}x, wall-clock time "
                      f"{lm['process_seconds'] / ft['seconds']:.2f}x (LAMMPS process / "
                      f"forcetopo stepping; LAMMPS loop {lm['seconds'] / 60:.2f} min)",
                      flush=True)
            if args.json:
                args.json.write_text(json.dumps(results, indent=1, default=float))
        return 0
    have_lammps = not args.skip_lammps and shutil.which(args.lmp) is not None
    if not args.skip_lammps and not have_lammps:
        log(f"'{args.lmp}' not found: install LAMMPS with `apt-get install lammps`; "
            "timing forcetopo only")
    info = machine_info(args.lmp)
    report: dict = {"machine": info, "args": {k: str(v) for k, v in vars(args).items()},
                    "runs": [], "crosscheck": [], "head_on": {}}
    print(f"machine: {info['nproc']} cores, {info['cpu']}, load {info['loadavg']}, "
          f"python {info['python']}; LAMMPS: {info['lammps']}")
    print(f"timed: {args.steps} steps per run, median of {args.repeats} repeats, walls at "
          f"vc={VC_PAPER:g}, dt={DT}; states prepared at vc={args.prep_vc:g}")

    # head-on collision (physics of both codes at dt = 0.02)
    e_ft, t_ft = head_on_forcetopo()
    gamma_n = damping_from_restitution(E_N, KN_DEFAULT)
    t_exact = collision_time(KN_DEFAULT, gamma_n)
    report["head_on"] = {"analytic": {"e": E_N, "duration": t_exact},
                         "forcetopo": {"e": e_ft, "duration": t_ft}}
    line = (f"head-on collision, two unit disks, dt={DT}: analytic e={E_N} t_c={t_exact:.5f}; "
            f"forcetopo e={e_ft:.5f} t_c={t_ft:.5f}")
    if have_lammps:
        e_l, t_l = head_on_lammps(args.workdir, lmp=args.lmp)
        report["head_on"]["lammps"] = {"e": e_l, "duration": t_l}
        line += f"; LAMMPS e={e_l:.5f} t_c={t_l:.5f}"
    print(line)

    header = (f"{'N':>6} {'rho':>6} {'friction':>8} | {'forcetopo':>14} {'LAMMPS':>12} "
              f"{'ratio':>6} | per-repeat ratios | wall-clock ratio   (particle-steps per "
              "CPU second, ratio on CPU time; medians)")
    rows = []
    for n in args.n:
        for friction in args.friction:
            kt = FRICTION_KT[friction]
            states = prepare_states(n, args.rho, kt=kt, rp=args.rp, seed=args.seed,
                                    prep_vc=args.prep_vc, workdir=args.workdir,
                                    reuse=not args.no_reuse)
            # compile / warm up outside the timed runs
            warm = engine_from(states[min(states)], kt=kt, wall_speed=VC_PAPER, skin=args.skin)
            warm.run(20)
            for rho, state in states.items():
                tag = f"n{n}_rho{rho:.3f}_{friction}"
                script, _ = (lammps_files(state, kt=kt, nsteps=args.steps, workdir=args.workdir,
                                          tag=tag, skin=args.lammps_skin)
                             if have_lammps else (None, None))
                # rates per CPU second of the stepping loops (what each code costs, whatever
                # else runs on the machine), and per wall-clock second
                ft_rates, lm_rates, ratios = [], [], []
                ft_wall, lm_wall, wall_ratios = [], [], []
                final_ft = None
                for rep in range(args.repeats):
                    elapsed, cpu, engine = time_forcetopo(state, kt=kt, nsteps=args.steps,
                                                          skin=args.skin)
                    ft_rates.append(n * args.steps / cpu)
                    ft_wall.append(n * args.steps / elapsed)
                    if final_ft is None:
                        final_ft = engine
                    if have_lammps:
                        run = time_lammps(script, lmp=args.lmp)
                        lm_rates.append(n * run.steps / run.cpu_time)
                        lm_wall.append(n * run.steps / run.loop_time)
                        ratios.append(ft_rates[-1] / lm_rates[-1])
                        wall_ratios.append(ft_wall[-1] / lm_wall[-1])
                    log(f"  {tag} repeat {rep + 1}: forcetopo {ft_rates[-1]:.3g} ps/CPU-s"
                        + (f", LAMMPS {lm_rates[-1]:.3g} ps/CPU-s" if lm_rates else ""))
                ft = statistics.median(ft_rates)
                lm = statistics.median(lm_rates) if lm_rates else float("nan")
                entry = {"n": n, "rho": float(state["rho"]), "rho_target": rho,
                         "friction": friction, "forcetopo": ft_rates, "lammps": lm_rates,
                         "forcetopo_median": ft, "lammps_median": lm,
                         "ratio_median": statistics.median(ratios) if ratios else float("nan"),
                         "forcetopo_wall": ft_wall, "lammps_wall": lm_wall,
                         "wall_ratio_median": (statistics.median(wall_ratios) if wall_ratios
                                               else float("nan")),
                         "neighbour_rebuilds": final_ft.n_rebuilds}
                report["runs"].append(entry)
                rows.append(f"{n:>6} {float(state['rho']):>6.3f} {friction:>8} | {ft:>14.3e} "
                            f"{lm:>12.3e} {entry['ratio_median']:>6.2f} | "
                            + " ".join(f"{r:.2f}" for r in ratios)
                            + f" | {entry['wall_ratio_median']:.2f}")
                # physics cross-check on the final states of the same number of steps
                if have_lammps:
                    dump = li.read_dump(args.workdir / f"{tag}.final.dump")
                    bulk = dump["type"] == li.BULK_TYPE
                    lpos = np.column_stack([dump["x"][bulk], dump["y"][bulk]])
                    lwall = np.column_stack([dump["x"][~bulk], dump["y"][~bulk]])
                    s_l = overlap_stats(lpos, dump["radius"][bulk], lwall)
                    s_f = overlap_stats(final_ft.positions, final_ft.radii, final_ft.wall_disks())
                    wall_gap = float(np.abs(lwall - final_ft.wall_disks()).max())
                    disp = np.hypot(*(lpos - final_ft.positions).T)
                    report["crosscheck"].append({
                        "n": n, "rho": float(state["rho"]), "friction": friction,
                        "steps": args.steps, "forcetopo": s_f, "lammps": s_l,
                        "forcetopo_Z_engine": final_ft.coordination(),
                        "wall_disk_mismatch": wall_gap,
                        "position_difference_mean": float(disp.mean()),
                        "position_difference_max": float(disp.max()),
                    })
    print(header)
    for row in rows:
        print(row)

    if report["crosscheck"]:
        print("cross-check after the same steps from the same state "
              "(overlaps in % of d_ave over all contacts, wall contacts included):")
        print(f"{'N':>6} {'rho':>6} {'friction':>8} | {'code':>9} {'mean':>6} {'p99':>6} "
              f"{'max':>6} {'maxbb':>6} {'maxbw':>6} {'Z':>6} | mean/max |dx| between codes")
        for c in report["crosscheck"]:
            for code in ("forcetopo", "lammps"):
                s = c[code]
                tail = (f"| {c['position_difference_mean']:.2e} / {c['position_difference_max']:.2e}"
                        if code == "lammps" else f"| engine Z={c['forcetopo_Z_engine']:.3f}")
                print(f"{c['n']:>6} {c['rho']:>6.3f} {c['friction']:>8} | {code:>9} "
                      f"{s['mean_pct']:>6.2f} {s['p99_pct']:>6.2f} {s['max_pct']:>6.2f} "
                      f"{s['max_bulk_pct']:>6.2f} {s['max_wall_pct']:>6.2f} {s['Z']:>6.3f} {tail}")

    # full compression estimate from the N = 2000 rates (kinetic friction: the paper's default)
    for friction in args.friction:
        rates = {e["rho"]: e["forcetopo_median"] for e in report["runs"]
                 if e["n"] == 2000 and e["friction"] == friction}
        if len(rates) >= 2:
            total, seconds = full_compression_seconds(rates, rp=args.rp, seed=args.seed)
            report.setdefault("full_compression", {})[friction] = {"steps": total,
                                                                   "seconds": seconds}
            print(f"full N=2000 compression 0.60->0.90 at vc={VC_PAPER:g} ({friction}): "
                  f"{total} steps, estimated {seconds / 60:.1f} min at the measured rates "
                  f"(target <= 8 min)")
            lm_rates = {e["rho"]: e["lammps_median"] for e in report["runs"]
                        if e["n"] == 2000 and e["friction"] == friction
                        and math.isfinite(e["lammps_median"])}
            if len(lm_rates) == len(rates):
                _, lm_seconds = full_compression_seconds(lm_rates, rp=args.rp, seed=args.seed)
                report["full_compression"][friction]["lammps_seconds"] = lm_seconds
                print(f"  LAMMPS at its measured rates: {lm_seconds / 60:.1f} min, "
                      f"{lm_seconds / seconds:.2f}x forcetopo's (CPU time; the rates "
                      f"interpolated in rho between the states timed)")

    if args.threads > 1 and args.threads_n > 0:
        sp = threads_speedup(args.threads, n=args.threads_n, nsteps=args.threads_steps,
                             repeats=args.repeats, rp=args.rp, seed=args.seed,
                             rho=args.threads_rho, prep_vc=args.threads_prep_vc,
                             workdir=args.workdir, reuse=not args.no_reuse)
        report["threads"] = sp
        if sp is None:
            print(f"threads: Engine has no 'threads' option; no {args.threads}-thread figure")
        else:
            for t in sp:
                print(f"threads: N={t['n']} rho={t['rho']:.3f} kinetic, {t['steps']} steps: "
                      f"1 thread {t['rate_1']:.3e} ps/s, {t['threads']} threads "
                      f"{t['rate_k']:.3e} ps/s, speed-up {t['speedup']:.2f} (median)")
    if args.json:
        args.json.write_text(json.dumps(report, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
