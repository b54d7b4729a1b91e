"""The run driver: schedule, exposure averaging, determinism, resume, health checks, bad input.

Small systems with fast walls keep this to a few seconds (the Numba kernels are cached).
"""

import math
import os
import signal

import h5py
import numpy as np
import pytest

from forcetopo.errors import ForcetopoError, FormatError, InputError, SimulationError
from forcetopo.io import read_checkpoint, read_run, read_snapshot, reseal
from forcetopo.simulate import run as run_module
from forcetopo.simulate.config import SimulationConfig
from forcetopo.simulate.initial import InitialState
from forcetopo.simulate.run import make_engine, prepare_initial, resume_run, simulate
from forcetopo.simulate.schedule import build_events, disk_area, packing_fraction_at

FIELDS = ("positions", "radii", "velocities", "angular_velocities", "force", "force_instant",
          "contacts", "contact_normal_force", "contact_tangential_force", "wall_positions")

SMALL = SimulationConfig(n=49, vc=4e-3, rho_max=0.70, rho_step=0.01, exposure=120, seed=2,
                         v_init=0.05, check_every=250)


def _assert_runs_identical(a, b):
    assert len(a.snapshots) == len(b.snapshots)
    for x, y in zip(a.snapshots, b.snapshots):
        for name in ("rho", "step", "time", "exposure_steps", "kind"):
            assert getattr(x, name) == getattr(y, name), name
        for name in FIELDS:
            u, v = getattr(x, name), getattr(y, name)
            assert u.dtype == v.dtype and u.shape == v.shape, name
            assert np.array_equal(u, v), f"{name} differs at step {x.step}"


def test_walls_move_at_vc_and_rho_follows_the_schedule(tmp_path):
    cfg = SMALL.replace(every_steps=700)
    summary = simulate(cfg, tmp_path / "run.h5", progress=False)
    assert summary.complete
    run = read_run(tmp_path / "run.h5")
    walls0 = np.asarray(run.attrs["initial_wall_positions"])
    area = run.attrs["disk_area"]
    assert area == pytest.approx(np.sum(np.pi * run.snapshots[0].radii ** 2), rel=1e-14)
    kinds = {s.kind for s in run.snapshots}
    assert kinds == {"rho", "every"}
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    for s in run.snapshots:
        expected = walls0 + sign * cfg.vc * cfg.dt * s.step
        assert np.allclose(s.wall_positions, expected, rtol=0, atol=1e-12)
        kw = dict(walls0=walls0, area=area, vc=cfg.vc, dt=cfg.dt)
        assert s.rho == pytest.approx(packing_fraction_at(s.step, **kw), rel=1e-12)
        assert s.time == pytest.approx(s.step * cfg.dt, rel=1e-15)
        if s.kind == "rho":
            # the first step at or above the target: within one step of it
            assert s.rho >= s.rho_target - 1e-12
            assert packing_fraction_at(s.step - 1, **kw) < s.rho_target
        if s.kind == "every":
            assert s.step % 700 == 0
    targets = [s.rho_target for s in run.snapshots if s.kind == "rho"]
    assert targets == pytest.approx([0.62, 0.63, 0.64, 0.65, 0.66, 0.67, 0.68, 0.69, 0.70])
    assert run.attrs["rho_start"] == pytest.approx(0.6, rel=1e-12)


def test_averaged_force_is_the_mean_of_instant_forces_over_the_window(tmp_path):
    # every-K snapshots (some inside packing-fraction windows) share the accumulator
    cfg = SMALL.replace(rho_max=0.66, every_steps=150)
    simulate(cfg, tmp_path / "run.h5", progress=False)
    run = read_run(tmp_path / "run.h5")
    # the same run stepped by hand, one step at a time, keeping every instant force
    start = prepare_initial(cfg)
    cfg2, state = start.config, start.state
    engine = make_engine(cfg2, state)
    events = build_events(cfg2, walls0=state.walls, area=disk_area(state.radii), moving=True)
    assert {e.kind for e in events} == {"rho", "every"}
    shared = [e for e in events if e.kind == "every" and e.exposure_steps < cfg.exposure
              and any(r.window_start == e.window_start for r in events if r.kind == "rho")]
    assert shared  # the case of a shared window is exercised
    instant = [None]
    positions = {}
    for step in range(1, events[-1].step + 1):
        engine.run(1)
        instant.append(engine.instant_force())
        positions[step] = engine.positions
    assert len(run.snapshots) == len(events)
    checked = 0
    for ev, snap in zip(events, run.snapshots):
        assert snap.step == ev.step and snap.exposure_steps == ev.exposure_steps
        window = np.array(instant[ev.window_start + 1 : ev.step + 1])
        assert len(window) == ev.exposure_steps
        mean = window.mean(axis=0)
        assert np.allclose(snap.force, mean, rtol=1e-12, atol=1e-15)
        assert np.array_equal(snap.force_instant, instant[ev.step])
        # chunked and step-by-step integration agree bit for bit
        assert np.array_equal(snap.positions, positions[ev.step])
        checked += np.count_nonzero(mean)
    assert checked > 0  # some disks carried force: the comparison was not 0 == 0
    # a snapshot's force differs from its instant force when contacts fluctuate
    last = run.snapshots[-1]
    assert not np.array_equal(last.force, last.force_instant)
    rho_exposures = [s.exposure_steps for s in run.snapshots if s.kind == "rho"]
    assert rho_exposures[0] == cfg.exposure


def test_batched_writes_give_the_same_file_with_fewer_rewrites(tmp_path, monkeypatch):
    cfg = SMALL.replace(checkpoint_every=1000)
    simulate(cfg, tmp_path / "each.h5", progress=False, flush_seconds=0)
    calls = []
    original = run_module.update_run_file

    def counting(path, **kw):
        calls.append(len(kw.get("snapshots", ())))
        return original(path, **kw)

    monkeypatch.setattr(run_module, "update_run_file", counting)
    summary = simulate(cfg, tmp_path / "batched.h5", progress=False, flush_seconds=math.inf)
    # one rewrite per 1000 steps and the final one (the file is created with its checkpoint)
    assert len(calls) == (summary.step - 1) // 1000 + 1
    assert sum(calls) == summary.snapshots == len(read_run(tmp_path / "each.h5").snapshots)
    _assert_runs_identical(read_run(tmp_path / "each.h5"), read_run(tmp_path / "batched.h5"))


def test_determinism_for_a_seed(tmp_path):
    simulate(SMALL, tmp_path / "a.h5", progress=False)
    simulate(SMALL, tmp_path / "b.h5", progress=False)
    _assert_runs_identical(read_run(tmp_path / "a.h5"), read_run(tmp_path / "b.h5"))
    simulate(SMALL.replace(seed=3), tmp_path / "c.h5", progress=False)
    assert not np.array_equal(read_snapshot(tmp_path / "a.h5", 0).radii,
                              read_snapshot(tmp_path / "c.h5", 0).radii)


def _interrupt_on_checkpoint(monkeypatch, nth, *, repeat=False, sig=signal.SIGTERM, times=1):
    """Send ``sig`` (``times`` times) to this process right after the nth (every nth) rewrite
    with a checkpoint and no status change."""
    original = run_module.update_run_file
    calls = {"n": 0}

    def wrapper(path, **kw):
        out = original(path, **kw)
        if kw.get("checkpoint") is not None and "status" not in (kw.get("attrs") or {}):
            calls["n"] += 1
            if calls["n"] == nth or (repeat and calls["n"] % nth == 0):
                for _ in range(times):
                    signal.raise_signal(sig)
        return out

    monkeypatch.setattr(run_module, "update_run_file", wrapper)


@pytest.mark.parametrize("where", ["inside", "outside"])
def test_resume_is_bit_identical_to_an_uninterrupted_run(tmp_path, monkeypatch, where):
    """Interrupt at a checkpoint inside / outside an exposure window, resume, compare bits."""
    every = 97
    # springs in the state too (kt > 0), and every-K snapshots sharing exposure windows
    cfg = SMALL.replace(checkpoint_every=every, kt=0.8 * SMALL.kn, every_steps=150)
    simulate(cfg, tmp_path / "full.h5", progress=False)
    full = read_run(tmp_path / "full.h5")
    events = build_events(cfg, walls0=np.asarray(full.attrs["initial_wall_positions"]),
                          area=full.attrs["disk_area"], moving=True)

    def inside(step):
        return any(e.window_start < step < e.step for e in events)

    # with flush_seconds=inf the file is rewritten (with the snapshots held back, and a
    # checkpoint) only at every multiple of 97
    ckpt_steps = list(range(every, events[-1].step, every))
    candidates = [k for k, s in enumerate(ckpt_steps)
                  if k > 1 and inside(s) == (where == "inside")]
    nth = candidates[len(candidates) // 2] + 1
    _interrupt_on_checkpoint(monkeypatch, nth)
    summary = simulate(cfg, tmp_path / "part.h5", progress=False, flush_seconds=math.inf)
    monkeypatch.undo()
    assert summary.status == "interrupted" and summary.signal == "SIGTERM"
    stop = summary.step
    assert stop == ckpt_steps[nth - 1] and inside(stop) == (where == "inside")
    part = read_run(tmp_path / "part.h5")
    assert part.status == "interrupted" and "SIGTERM" in part.attrs["status_message"]
    assert read_checkpoint(tmp_path / "part.h5").attrs["step"] == stop
    assert 0 < len(part.snapshots) == sum(e.step <= stop for e in events) < len(events)
    resumed = resume_run(tmp_path / "part.h5", progress=False)
    assert resumed.complete and resumed.snapshots == len(events)
    _assert_runs_identical(full, read_run(tmp_path / "part.h5"))
    # resuming a complete run does nothing
    again = resume_run(tmp_path / "part.h5", progress=False)
    assert again.complete and again.snapshots == len(events)


def _two_disks(speed, gap=1.0):
    return InitialState(
        positions=np.array([[0.0, 0.0], [1.0 + gap, 0.0]]),
        radii=np.array([0.5, 0.5]),
        velocities=np.array([[speed, 0.0], [-speed, 0.0]]),
        angular_velocities=np.zeros(2),
        walls=None,
        source="two disks",
    )


def test_head_on_collision_through_the_driver_gives_e_n(tmp_path):
    csv = tmp_path / "two.csv"
    csv.write_text("x,y,r,vx,vy,omega\n0,0,0.5,0.1,0,0\n1.2,0,0.5,-0.1,0,0\n")
    cfg = SimulationConfig(n=2, steps=300, e_n=0.5)
    simulate(cfg, tmp_path / "two.h5", init=csv, walls="none", progress=False)
    run = read_run(tmp_path / "two.h5")
    assert run.config["n"] == 2 and run.attrs["walls"] == "none"
    assert math.isnan(run.attrs["rho_start"])
    (snap,) = run.snapshots
    assert snap.kind == "end" and snap.step == 300 and np.all(np.isnan(snap.wall_positions))
    # the driver passes the CSV velocities to the engine: same bits as stepping it directly
    start = prepare_initial(cfg, init=csv, walls="none")
    engine = make_engine(start.config, start.state)
    engine.run(300)
    assert np.array_equal(snap.velocities, engine.velocities)
    # and the collision is the damped one of e_n (the engine's own tests hold the tolerance)
    assert snap.velocities[1, 0] / 0.1 == pytest.approx(0.5, rel=3e-2)
    assert snap.velocities[0, 0] / -0.1 == pytest.approx(0.5, rel=3e-2)


def test_fixed_walls_with_steps(tmp_path):
    cfg = SMALL.replace(vc=0.0, steps=500, every_steps=200)
    simulate(cfg, tmp_path / "run.h5", progress=False)
    run = read_run(tmp_path / "run.h5")
    assert [(s.step, s.kind) for s in run.snapshots] == [(200, "every"), (400, "every"),
                                                         (500, "end")]
    for s in run.snapshots:
        assert np.array_equal(s.wall_positions, run.attrs["initial_wall_positions"])


def test_init_from_a_snapshot_continues_with_its_walls(tmp_path):
    simulate(SMALL.replace(rho_max=0.65), tmp_path / "a.h5", progress=False)
    last = read_snapshot(tmp_path / "a.h5")
    simulate(SMALL.replace(rho_min=0.66, rho_max=0.68), tmp_path / "b.h5",
             init=tmp_path / "a.h5", progress=False)
    b = read_run(tmp_path / "b.h5")
    assert b.attrs["walls"] == "snapshot"
    assert np.array_equal(b.attrs["initial_wall_positions"], last.wall_positions)
    assert b.attrs["rho_start"] == pytest.approx(last.rho, rel=1e-12)
    assert [s.rho_target for s in b.snapshots] == pytest.approx([0.66, 0.67, 0.68])


def test_blow_up_stops_with_a_clear_message_and_keeps_snapshots(tmp_path):
    # head-on at 6 d_ave/tau_c: the disks would pass through each other
    cfg = SimulationConfig(n=2, steps=400, every_steps=4, check_every=1)
    path = tmp_path / "boom.h5"
    with pytest.raises(SimulationError, match=r"overlap of \d+% .*dt=0.02, kn=4.9348, vc=.*snapshots written so far"):
        simulate(cfg, path, init=_two_disks(3.0), walls="none", progress=False)
    run = read_run(path)
    assert run.status == "failed" and "overlap" in run.attrs["status_message"]
    assert len(run.snapshots) >= 1 and all(s.step % 4 == 0 for s in run.snapshots)
    with pytest.raises(InputError, match=r"failed .*start a new run with a smaller dt"):
        resume_run(path, progress=False)


def test_runaway_kinetic_energy_stops_the_run(tmp_path, monkeypatch):
    monkeypatch.setattr(run_module, "_ke_limit", lambda config, ke0: 1e-3 * ke0)
    with pytest.raises(SimulationError, match=r"kinetic energy .* growing without bound \(dt=0.02, kn=4.9348, vc=0.004\)"):
        simulate(SMALL, tmp_path / "ke.h5", progress=False)
    assert read_run(tmp_path / "ke.h5").status == "failed"


def test_kinetic_energy_limit_is_far_above_a_normal_run(tmp_path):
    cfg = SMALL.replace(rho_max=0.78)
    simulate(cfg, tmp_path / "run.h5", progress=False)  # would raise if the limit were hit
    run = read_run(tmp_path / "run.h5")
    ke = max(0.5 * np.sum((2 * s.radii) ** 2 * np.sum(s.velocities**2, axis=1))
             for s in run.snapshots)
    assert ke < run_module._ke_limit(cfg, 0.0) / 100


def test_bad_input_paths(tmp_path):
    out = tmp_path / "x.h5"
    simulate(SMALL.replace(rho_max=0.62), out, progress=False)
    with pytest.raises(InputError, match=r"x.h5' exists; continue it with --resume, or pass --overwrite"):
        simulate(SMALL, out, progress=False)
    simulate(SMALL.replace(rho_max=0.62), out, overwrite=True, progress=False)
    with pytest.raises(InputError, match=r"output directory .* does not exist"):
        simulate(SMALL, tmp_path / "no" / "x.h5", progress=False)
    with pytest.raises(InputError, match=r"--walls snapshot needs --init"):
        simulate(SMALL, tmp_path / "y.h5", walls="snapshot", progress=False)
    with pytest.raises(InputError, match=r"walls='round' is not one of box, none, snapshot"):
        simulate(SMALL, tmp_path / "y.h5", walls="round", progress=False)
    csv = tmp_path / "disks.csv"
    csv.write_text("1,1,0.5\n2.5,1,0.5\n")
    with pytest.raises(InputError, match=r"has no walls: give --box .* or --walls none"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, progress=False)
    with pytest.raises(InputError, match=r"--walls box with --init needs --box"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, walls="box", progress=False)
    with pytest.raises(InputError, match=r"box must be 4 finite numbers .*, got 0,1,2$"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, box=[0, 1, 2], progress=False)
    with pytest.raises(InputError, match=r"box 5,0,0,5: need x_right - x_left > 1"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, box=[5, 0, 0, 5], progress=False)
    for mode in ("none", "snapshot"):  # a --box that would be ignored is refused
        with pytest.raises(InputError, match=rf"--box contradicts --walls {mode}: drop --box"):
            simulate(SMALL, tmp_path / "y.h5", init=csv, walls=mode, box=[-1, 5, -1, 5],
                     progress=False)
    with pytest.raises(InputError, match=r"disk 1 reaches .* past the right wall"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, box=[-0.5, 3.0, -0.5, 3.0], progress=False)
    with pytest.raises(InputError, match=r"open box \(--walls none\) has no packing-fraction"):
        simulate(SMALL, tmp_path / "y.h5", init=csv, walls="none", progress=False)
    overlapping = tmp_path / "overlap.csv"
    overlapping.write_text("1,1,0.5\n1.8,1,0.5\n")
    with pytest.raises(InputError, match=r"disks 0 and 1 overlap by 0.2 d_ave"):
        simulate(SMALL, tmp_path / "y.h5", init=overlapping, walls="none", progress=False)
    with pytest.raises(InputError, match=r"already reached at the start"):
        simulate(SMALL.replace(rho0=0.7, rho_min=0.62, rho_max=0.65), tmp_path / "y.h5",
                 progress=False)
    with pytest.raises(InputError, match=r"init file .*missing.csv' not found"):
        simulate(SMALL, tmp_path / "y.h5", init=tmp_path / "missing.csv", progress=False)
    assert not (tmp_path / "y.h5").exists()  # nothing written for refused runs
    with pytest.raises(InputError, match=r"run file .*nothing.h5' not found"):
        resume_run(tmp_path / "nothing.h5")


def test_resume_needs_a_checkpoint(tmp_path):
    path = tmp_path / "run.h5"
    _interrupt = simulate(SMALL.replace(rho_max=0.63), path, progress=False)
    assert _interrupt.complete
    with h5py.File(path, "r+") as f:
        f.attrs["status"] = "interrupted"
        del f["checkpoint"]
    with pytest.raises(FormatError, match=r"has no checkpoint to resume from"):
        resume_run(path, progress=False)


@pytest.mark.slow
def test_resume_after_several_interruptions_at_larger_n(tmp_path, monkeypatch):
    """N=400 static friction, interrupted three times, equals the uninterrupted run."""
    cfg = SimulationConfig(n=400, vc=5e-4, kt=0.8 * SimulationConfig().kn, seed=11,
                           checkpoint_every=20_000, every_steps=7_000)
    simulate(cfg, tmp_path / "full.h5", progress=False)
    path = tmp_path / "part.h5"
    _interrupt_on_checkpoint(monkeypatch, 2, repeat=True)
    summary = simulate(cfg, path, progress=False)
    steps = []
    for _ in range(3):
        steps.append(summary.step)
        assert summary.status == "interrupted"
        summary = resume_run(path, progress=False)
    monkeypatch.undo()
    assert steps == sorted(set(steps))
    summary = resume_run(path, progress=False)
    assert summary.complete
    _assert_runs_identical(read_run(tmp_path / "full.h5"), read_run(path))


def test_initial_state_objects_are_checked_strictly(tmp_path):
    state = InitialState(
        positions=np.array([[1.0, 1.0], [1.9, 1.0]]), radii=np.full(2, 0.5),
        velocities=np.zeros((2, 2)), angular_velocities=np.zeros(2),
        walls=np.array([-0.5, 4.5, -0.5, 4.5]), source="api",
    )
    with pytest.raises(InputError, match=r"disks 0 and 1 overlap by 0.1 d_ave"):
        prepare_initial(SMALL, init=state)
    start = prepare_initial(SMALL, init=state, allow_overlap=True)
    assert start.walls == "snapshot" and start.config.n == 2
    assert np.array_equal(start.state.walls, state.walls)


def test_threads_do_not_change_the_result(tmp_path):
    cfg = SMALL.replace(rho_max=0.66)
    simulate(cfg, tmp_path / "one.h5", progress=False)
    simulate(cfg, tmp_path / "two.h5", progress=False, threads=2)
    _assert_runs_identical(read_run(tmp_path / "one.h5"), read_run(tmp_path / "two.h5"))
    with pytest.raises(InputError, match=r"threads=0 is invalid"):
        simulate(cfg, tmp_path / "three.h5", progress=False, threads=0)
    with pytest.raises(InputError, match=r"threads=0 is invalid"):  # even with nothing to do
        resume_run(tmp_path / "one.h5", progress=False, threads=0)
    for bad in (-1.0, math.nan):
        with pytest.raises(InputError, match=r"flush_seconds=.* is invalid: give seconds >= 0"):
            simulate(cfg, tmp_path / "three.h5", progress=False, flush_seconds=bad)
    assert not (tmp_path / "three.h5").exists()


def test_resume_by_another_version_warns(tmp_path, monkeypatch):
    path = tmp_path / "run.h5"
    _interrupt_on_checkpoint(monkeypatch, 3)
    summary = simulate(SMALL.replace(checkpoint_every=200), path, progress=False)
    monkeypatch.undo()
    assert summary.status == "interrupted"
    with h5py.File(path, "r+") as f:
        f.attrs["forcetopo_version"] = "0.0.1"
    reseal(path)  # an edit on purpose: its strings' checksum recorded again
    with pytest.warns(UserWarning, match=r"started by forcetopo 0.0.1, this is .*bit-identical"):
        assert resume_run(path, progress=False).complete


def test_ctrl_c_once_stops_cleanly_twice_at_once(tmp_path, monkeypatch):
    cfg = SMALL.replace(checkpoint_every=300)
    simulate(cfg, tmp_path / "full.h5", progress=False)
    # once: a clean stop with a checkpoint
    _interrupt_on_checkpoint(monkeypatch, 2, sig=signal.SIGINT)
    summary = simulate(cfg, tmp_path / "once.h5", progress=False, flush_seconds=math.inf)
    monkeypatch.undo()
    assert summary.status == "interrupted" and summary.signal == "SIGINT" and summary.step == 600
    # twice: KeyboardInterrupt at once; the file is as of the last rewrite and resumes
    _interrupt_on_checkpoint(monkeypatch, 2, sig=signal.SIGINT, times=2)
    with pytest.raises(KeyboardInterrupt):
        simulate(cfg, tmp_path / "twice.h5", progress=False, flush_seconds=math.inf)
    monkeypatch.undo()
    assert read_run(tmp_path / "twice.h5").status == "running"
    assert read_checkpoint(tmp_path / "twice.h5").attrs["step"] == 600
    for name in ("once.h5", "twice.h5"):
        assert resume_run(tmp_path / name, progress=False).complete
        _assert_runs_identical(read_run(tmp_path / "full.h5"), read_run(tmp_path / name))


def test_unusable_output_paths_are_refused_before_the_run(tmp_path):
    with pytest.raises(InputError, match=r"is a directory; give a file name"):
        simulate(SMALL, tmp_path, overwrite=True, progress=False)
    (tmp_path / "file").write_text("")
    with pytest.raises(InputError, match=r"output directory .*file' does not exist"):
        simulate(SMALL, tmp_path / "file" / "x.h5", progress=False)
    if os.path.isdir("/proc/self"):  # a directory no one can create files in
        with pytest.raises(OSError) as info:  # an I/O error naming it: exit code 1
            simulate(SMALL, "/proc/x.h5", progress=False)
        assert info.value.filename == "/proc" and not isinstance(info.value, InputError)


def test_a_failed_write_mid_run_is_one_message_and_the_file_resumes(tmp_path, monkeypatch):
    cfg = SMALL.replace(checkpoint_every=300)
    simulate(cfg, tmp_path / "full.h5", progress=False)
    original = run_module.update_run_file
    calls = {"n": 0}

    def disk_full(path, **kw):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(28, "No space left on device")
        return original(path, **kw)

    monkeypatch.setattr(run_module, "update_run_file", disk_full)
    path = tmp_path / "part.h5"
    with pytest.raises(ForcetopoError, match=r"cannot write .*part.h5' at step 600 \(No space "
                       r"left on device\); the file is intact .*--resume"):
        simulate(cfg, path, progress=False, flush_seconds=math.inf)
    monkeypatch.undo()
    assert read_checkpoint(path).attrs["step"] == 300
    assert resume_run(path, progress=False).complete
    _assert_runs_identical(read_run(tmp_path / "full.h5"), read_run(path))


def test_a_run_larger_than_memory_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(run_module, "_available_memory", lambda: 10**9)
    with pytest.raises(InputError, match=r"n=1,000,000 needs about 1.2 GB of memory and 1 GB "
                       r"are available; use at most n=833,333"):
        simulate(SMALL.replace(n=1_000_000), tmp_path / "big.h5", progress=False)
    monkeypatch.undo()
    available = run_module._available_memory()
    assert available is None or available > 0


def test_refused_runs_leave_an_existing_file_untouched_even_with_overwrite(tmp_path):
    out = tmp_path / "keep.h5"
    simulate(SMALL.replace(rho_max=0.62), out, progress=False)
    before = out.read_bytes()
    bad_csv = tmp_path / "bad.csv"
    bad_csv.write_text("0,0,0.5\n0.5,0,0.5\n")
    refused = [
        dict(init=bad_csv, walls="none"),  # overlapping disks
        dict(init=tmp_path / "missing.csv", walls="none"),
        dict(walls="none"),  # no --steps
        dict(box=[5, 0, 0, 5]),
    ]
    for kwargs in refused:
        with pytest.raises(InputError):
            simulate(SMALL, out, overwrite=True, progress=False, **kwargs)
        assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "keep.h5"]
