"""Wall rows: rigid rows, the default affine rows, corner pockets and the corner health check.

Physics is checked against formulas and the naive twin (``tests/reference/dem_naive.py``):
wall-disk positions and velocities, trajectories, neighbour-list completeness against brute
force, the Verlet rebuild bound, bit-identical resume; and the corner crush of rigid rows with
static friction (``docs/model.md``, "Walls") against the health check.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest

from forcetopo.errors import InputError, SimulationError
from forcetopo.io import read_run
from forcetopo.simulate import _kernels as K
from forcetopo.simulate import engine as engine_module
from forcetopo.simulate.config import SimulationConfig, build_config
from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import KN_DEFAULT
from forcetopo.simulate.run import CornerCrushWarning, make_engine, prepare_initial, resume_run, simulate

from test_simulate_engine import lattice_packing as lattice
from test_simulate_engine import random_gas as _random_gas
from test_simulate_run import _interrupt_on_checkpoint

_spec = importlib.util.spec_from_file_location(
    "dem_naive", Path(__file__).parent / "reference" / "dem_naive.py")
dem_naive = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dem_naive)

DATA = Path(__file__).parent / "data"
KT = 0.8 * KN_DEFAULT


def params(**kw):
    p = dict(kn=KN_DEFAULT, kt=KT, e_n=0.5, mu=0.5, dt=0.02)
    p.update(kw)
    return p


def random_gas(n, side, rng, **kw):
    """:func:`test_simulate_engine.random_gas` without angular velocities."""
    pos, r, vel, _, walls = _random_gas(n, side, rng, wscale=None, **kw)
    return pos, r, vel, walls


# ------------------------------------------------------------------ wall-disk kinematics
@pytest.mark.parametrize("rows", ["rigid", "affine"])
def test_wall_disks_follow_the_formula(rows):
    """Positions and velocities of every wall disk against the closed form of the naive twin
    (affine: each row contracts about its side's midpoint with the perpendicular side)."""
    rng = np.random.default_rng(0)
    pos, r, vel, walls = random_gas(6, 7.3, rng)
    vc = 0.01
    eng = Engine(pos, r, walls=walls, wall_speed=vc, wall_rows=rows, **params())
    layout = dem_naive.wall_layout(walls)
    assert eng.wall_rows == rows
    for steps in (0, 700, 3000):
        eng.run(steps)
        t = eng.time
        want_pos, want_vel = dem_naive.wall_disk_state(walls, vc, t, layout, rows)
        np.testing.assert_allclose(eng.wall_disks(), want_pos, rtol=0, atol=1e-12)
        np.testing.assert_allclose(eng.wall_disk_velocities(), want_vel, rtol=0, atol=1e-13)
    # spacing along each row: 1 (rigid) or L(t) / L(0) (affine); rows reach past the corners
    xl, xr, yb, yt = eng.wall_positions
    nw = len(layout) // 4
    left = eng.wall_disks()[:nw]
    bottom = eng.wall_disks()[2 * nw:3 * nw]
    s = (yt - yb) / (walls[3] - walls[2]) if rows == "affine" else 1.0
    assert s < 0.99 or rows == "rigid"
    np.testing.assert_allclose(np.diff(left[:, 1]), s, atol=1e-12)
    np.testing.assert_allclose(np.diff(bottom[:, 0]), s, atol=1e-12)
    assert left[0, 1] <= yb - s + 1e-12 and left[-1, 1] >= yt + s - 1e-12
    assert bottom[0, 0] <= xl - s + 1e-12 and bottom[-1, 0] >= xr + s - 1e-12


def test_affine_rows_follow_the_box_across_a_wall_speed_change():
    """After set_wall_speed the rows stay where they were and keep spacing L(t) / L(0)."""
    rng = np.random.default_rng(2)
    pos, r, _, walls = random_gas(5, 6.0, rng)
    eng = Engine(pos, r, walls=walls, wall_speed=0.01, wall_rows="affine", **params())
    eng.run(500)
    before = eng.wall_disks()
    eng.set_wall_speed(0.003)
    np.testing.assert_allclose(eng.wall_disks(), before, rtol=0, atol=1e-12)
    eng.run(800)
    xl, xr, yb, yt = eng.wall_positions
    assert yt - yb == pytest.approx(walls[3] - walls[2] - 2 * (0.01 * 10 + 0.003 * 16), abs=1e-12)
    nw = len(eng.wall_disks()) // 4
    s = (yt - yb) / (walls[3] - walls[2])
    np.testing.assert_allclose(np.diff(eng.wall_disks()[:nw, 1]), s, atol=1e-12)
    v = eng.wall_disk_velocities()[:nw, 1]
    k = np.arange(nw) - 0.5 * (nw - 1)
    np.testing.assert_allclose(v, -k * 2 * 0.003 / (walls[3] - walls[2]), rtol=0, atol=1e-14)


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_affine_trajectory_matches_naive_twin(kt):
    """Forces (with the rows' along-wall velocity in the relative contact velocity), springs
    and integration with affine rows against the O(N^2) twin, with frequent rebuilds."""
    rng = np.random.default_rng(3)
    pos, r, vel, walls = random_gas(14, 5.0, rng, vscale=0.5)
    kw = params(kt=kt, walls=walls, wall_speed=0.05, velocities=vel, wall_rows="affine")
    eng = Engine(pos, r, skin=0.03, **kw)
    ref = dem_naive.NaiveDEM(pos, r, **kw)
    rigid = Engine(pos, r, skin=0.03, **dict(kw, wall_rows="rigid"))
    wall_contacts = 0
    for _ in range(10):
        eng.run(30)
        ref.run(30)
        rigid.run(30)
        wall_contacts += sum(j >= 14 for _, j in ref.springs)
        np.testing.assert_allclose(eng.positions, ref.positions, rtol=0, atol=1e-10)
        np.testing.assert_allclose(eng.velocities, ref.velocities, rtol=0, atol=1e-10)
        np.testing.assert_allclose(eng.angular_velocities, ref.angular_velocities, rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(eng.instant_force(), ref.fn_sum, rtol=0, atol=1e-10)
    assert wall_contacts > 10 and eng.n_rebuilds > 20
    # the along-wall motion mattered: rigid rows give a different trajectory
    assert np.max(np.abs(rigid.positions - eng.positions)) > 1e-4


def _list_pairs(eng):
    """Neighbour-list entries as a set of (original bulk id, original bulk id or wall-disk
    index + N)."""
    n = eng.n
    owner, j, _ = eng._entry_pairs()
    a = eng.order[owner]
    b = np.where(j < n, eng.order[np.minimum(j, n - 1)], j)
    out = set()
    for x, y in zip(a.tolist(), b.tolist()):
        out.add((min(x, y), max(x, y)) if y < n else (x, y))
    return out


def _brute_force_contacts(eng):
    """Overlapping pairs from the current positions, all pairs checked."""
    n = eng.n
    p = np.vstack([eng.positions, eng.wall_disks()])
    r = np.concatenate([eng.radii, np.full(len(p) - n, 0.5)])
    d = np.hypot(p[:n, None, 0] - p[None, :, 0], p[:n, None, 1] - p[None, :, 1])
    ii, jj = np.nonzero(d < r[:n, None] + r[None, :])
    return {(i, j) for i, j in zip(ii.tolist(), jj.tolist()) if i < j}


def test_neighbour_list_is_complete_with_affine_rows():
    """Every overlapping pair (bulk-bulk and bulk-wall, found by brute force) is in the list
    at every checked step, down to a row spacing of 0.75, with few rebuilds (large skin)."""
    rng = np.random.default_rng(7)
    pos, r, vel, walls = lattice(6, 0.62, rng, vscale=0.1)
    eng = Engine(pos, r, velocities=vel, walls=walls, wall_speed=0.02, wall_rows="affine",
                 skin=0.35, **params())
    l0 = walls[3] - walls[2]
    corner_contacts = 0
    checked = 0
    while True:
        eng.run(13)
        xl, xr, yb, yt = eng.wall_positions
        if (yt - yb) / l0 < 0.75:
            break
        found = _brute_force_contacts(eng)
        missing = found - _list_pairs(eng)
        assert not missing, f"contacts missing from the list at step {eng.step}: {missing}"
        checked += len(found)
        wd = eng.wall_disks()
        for i, j in found:
            if j >= eng.n:
                x, y = wd[j - eng.n]
                mid = 0.5 * (walls[0] + walls[1])
                corner_contacts += max(abs(x - mid), abs(y - mid)) > 0.35 * (yt - yb)
    assert checked > 1000 and corner_contacts > 20
    assert eng.n_rebuilds < eng.step / 20


def test_rebuild_bound_covers_the_fastest_wall_disk():
    """Disks at rest (no contacts): only the walls trigger rebuilds. Between two rebuilds no
    wall disk may move more than half the skin; the end disks of affine rows move faster than
    vc, so a bound of vc alone would break this."""
    walls = np.array([-0.5, 6.5, -0.5, 6.5])
    pos = np.array([[2.5, 2.5], [3.5, 3.5], [2.5, 3.6], [3.6, 2.4]])  # apart, far from walls
    r = np.full(4, 0.45)
    vc, skin = 0.01, 0.2
    eng = Engine(pos, r, walls=walls, wall_speed=vc, wall_rows="affine", skin=skin, **params())
    layout = dem_naive.wall_layout(walls)
    speed = np.hypot(*eng.wall_disk_velocities().T)
    assert speed.max() > 1.5 * vc  # sqrt(1 + (2 m / L)**2) vc with m = 5, L = 7
    assert eng.par[K.P_WALL_VFAC] * vc == pytest.approx(speed.max(), rel=1e-12)
    worst = 0.0
    for _ in range(1500):
        eng.run(1)
        at_rebuild, _ = dem_naive.wall_disk_state(walls, vc, eng.tref[0], layout, "affine")
        moved = np.hypot(*(eng.wall_disks() - at_rebuild).T).max()
        worst = max(worst, moved)
        assert moved <= 0.5 * skin + 1e-12
    assert eng.n_rebuilds >= 4 and worst > 0.45 * skin  # the bound was approached


# ------------------------------------------------------------------ state and resume
@pytest.mark.parametrize("rows", ["rigid", "affine"])
def test_state_roundtrip_is_bit_identical(rows, tmp_path):
    rng = np.random.default_rng(5)
    pos, r, vel, walls = lattice(6, 0.70, rng)
    eng = Engine(pos, r, velocities=vel, walls=walls, wall_speed=5e-3, wall_rows=rows,
                 **params())
    eng.run(1500)
    np.savez(tmp_path / "s.npz", **eng.get_state())
    with np.load(tmp_path / "s.npz", allow_pickle=False) as f:
        again = Engine.from_state(dict(f))
    assert again.wall_rows == rows
    eng.run(1500, accumulate=True)
    again.run(1500, accumulate=True)
    for name in ("g", "xi", "accum", "nj", "order"):
        assert np.array_equal(getattr(eng, name), getattr(again, name)), name


def test_threads_give_the_same_bits_with_affine_rows(monkeypatch):
    rng = np.random.default_rng(6)
    pos, r, vel, walls = lattice(6, 0.70, rng)
    kw = dict(velocities=vel, walls=walls, wall_speed=5e-3, wall_rows="affine", **params())
    serial = Engine(pos, r, **kw)
    monkeypatch.setattr(engine_module, "MIN_THREADED_N", 0)  # use the threaded sweep
    monkeypatch.setattr(engine_module, "MIN_THREADED_CONTACT_FRACTION", 0.0)
    monkeypatch.setattr(engine_module, "TIMED_STRETCHES", False)
    threaded = Engine(pos, r, threads=2, **kw)
    for eng in (serial, threaded):
        eng.run(1200, accumulate=True)
    assert threaded._threaded_steps > 600
    assert np.array_equal(serial.g, threaded.g) and np.array_equal(serial.accum, threaded.accum)


def _assert_the_stored_bits(eng, ref, prefix):
    """3000 steps, then 3000 with the force averaged: positions, velocities, angular
    velocities and averaged force bit for bit as stored under ``prefix/`` in ``ref``."""
    eng.run(3000)
    eng.run(3000, accumulate=True)
    for key in ("positions", "velocities", "angular_velocities", "averaged_force"):
        got = eng.averaged_force() if key == "averaged_force" else getattr(eng, key)
        assert np.array_equal(got, ref[f"{prefix}/{key}"]), key


def _fixture():
    with np.load(DATA / "engine_rigid_rows_v1.npz", allow_pickle=False) as f:
        return dict(f)


@pytest.mark.parametrize("name", ["kinetic", "static"])
def test_rigid_rows_reproduce_the_engine_before_wall_rows(name):
    """Rigid rows (the default before affine rows) give the bits of the engine before
    ``wall_rows`` existed (fixture written by ``tests/data/make_engine_rigid_rows_v1.py`` at
    commit a34e889); so does the engine's own default."""
    ref = _fixture()
    preset = "poly-kinetic" if name == "kinetic" else "poly-static"
    cfg = build_config(preset=preset, overrides={"n": 64, "vc": 5e-3, "seed": 5,
                                                 "wall_rows": "rigid"})
    st = prepare_initial(cfg)
    eng = make_engine(st.config, st.state)
    assert Engine(st.state.positions, st.state.radii, walls=st.state.walls,
                  **params()).wall_rows == "rigid"
    _assert_the_stored_bits(eng, ref, name)


@pytest.mark.parametrize("name", ["kinetic", "static"])
def test_version_1_state_continues_bit_identically(name):
    """A checkpoint of the earlier engine (state version 1) is upgraded and continues with the
    same bits as the earlier engine's uninterrupted run."""
    ref = _fixture()
    prefix = f"{name}/state/"
    state = {k[len(prefix):]: v for k, v in ref.items() if k.startswith(prefix)}
    assert int(state["state_version"]) == 1 and state["par"].shape == (8,)
    eng = Engine.from_state(state)
    assert eng.wall_rows == "rigid"
    eng.run(3000, accumulate=True)
    assert np.array_equal(eng.positions, ref[f"{name}/positions"])
    assert np.array_equal(eng.averaged_force(), ref[f"{name}/averaged_force"])
    assert Engine.from_state(eng.get_state()).get_state()["state_version"] == 2


def test_unknown_state_version_is_refused():
    ref = _fixture()
    state = {k[len("kinetic/state/"):]: v for k, v in ref.items()
             if k.startswith("kinetic/state/")}
    state["state_version"] = np.array(9)
    with pytest.raises(ValueError, match="version 9 is not supported"):
        Engine.from_state(state)


def test_resume_with_affine_rows_is_bit_identical(tmp_path, monkeypatch):
    cfg = SimulationConfig(n=64, vc=4e-3, rho_max=0.80, rho_step=0.02, exposure=100, seed=4,
                           kt=KT, check_every=200, checkpoint_every=400, wall_rows="affine")
    simulate(cfg, tmp_path / "full.h5", progress=False)
    _interrupt_on_checkpoint(monkeypatch, 3)  # SIGTERM after the third checkpoint
    part = simulate(cfg, tmp_path / "part.h5", progress=False, flush_seconds=math.inf)
    monkeypatch.undo()
    assert part.status == "interrupted"
    assert resume_run(tmp_path / "part.h5", progress=False).complete
    a, b = read_run(tmp_path / "full.h5"), read_run(tmp_path / "part.h5")
    assert a.config["wall_rows"] == b.config["wall_rows"] == "affine"
    assert len(a.snapshots) == len(b.snapshots) > 3
    for x, y in zip(a.snapshots, b.snapshots):
        for name in ("positions", "velocities", "force", "contacts", "contact_normal_force"):
            assert np.array_equal(getattr(x, name), getattr(y, name)), name
    assert a.attrs["max_wall_overlap"] == b.attrs["max_wall_overlap"] > 0.0


def test_init_from_an_affine_snapshot_starts_touching_rows_at_its_walls(tmp_path):
    """``--init run.h5`` (walls of the snapshot): the new run's affine map starts from the
    snapshot's walls, i.e. rows of touching disks there (documented in docs/simulate.md)."""
    cfg = SimulationConfig(n=49, vc=4e-3, rho_max=0.72, rho_step=0.02, exposure=50, seed=2,
                           kt=KT, wall_rows="affine")
    simulate(cfg, tmp_path / "a.h5", progress=False)
    last = read_run(tmp_path / "a.h5").snapshots[-1]
    more = cfg.replace(rho_min=0.74, rho_max=0.76)
    l0 = read_run(tmp_path / "a.h5").attrs["initial_wall_positions"]
    side, side0 = np.diff(last.wall_positions)[0], np.diff(l0)[0]
    with pytest.warns(UserWarning, match=r"affine wall rows, compressed there; .* move by up "
                      r"to (\S+) d_ave at the start; to continue that run exactly use --resume") as w:
        start = prepare_initial(more, init=str(tmp_path / "a.h5"))
    jump = float(str(w[0].message).split("up to ")[1].split(" ")[0])
    assert jump == pytest.approx((1 - side / side0) * side / 2, rel=0.05)
    eng = make_engine(start.config, start.state)
    np.testing.assert_array_equal(eng.wall_positions, last.wall_positions)
    nw = len(eng.wall_disks()) // 4
    np.testing.assert_allclose(np.diff(eng.wall_disks()[:nw, 1]), 1.0, atol=1e-12)
    with pytest.warns(UserWarning, match="affine wall rows"):
        simulate(more, tmp_path / "b.h5", init=str(tmp_path / "a.h5"), progress=False)
    run = read_run(tmp_path / "b.h5")
    simulate(cfg.replace(wall_rows="rigid"), tmp_path / "c.h5", progress=False)
    with warnings.catch_warnings():  # a snapshot of a rigid-row run: rows continue, no warning
        warnings.simplefilter("error")
        start = prepare_initial(more, init=str(tmp_path / "c.h5"))
        assert start.state.wall_reference is None
    assert run.status == "complete" and run.config["wall_rows"] == "affine"
    np.testing.assert_array_equal(run.attrs["initial_wall_positions"], last.wall_positions)


# ------------------------------------------------------------------ health check
WALLS = np.array([-0.5, 10.5, -0.5, 10.5])  # rows at integer along-wall coordinates


def _corner_disk_at_overlap(x):
    """Centre (p, p) of a unit disk overlapping the left-row disk at (-0.5, 0) and the
    bottom-row disk at (0, -0.5) by ``x`` diameters each."""
    dist = 1.0 - x
    p = (-1.0 + math.sqrt(1.0 - 8.0 * (0.25 - dist**2))) / 4.0
    return np.array([p, p])


def test_corner_pocket_overlap_is_reported_not_fatal():
    c = _corner_disk_at_overlap(0.45)
    eng = Engine([c, [5.0, 5.0]], [0.5, 0.5], walls=WALLS, **params())
    ov = eng.check_health()  # no error: the disk touches two walls
    assert ov.corner == pytest.approx(0.45, rel=1e-12)
    assert ov.bulk == 0.0 and ov.wall == 0.0
    assert eng.max_overlap_fraction() == pytest.approx(0.45, rel=1e-12)
    pairs, _, _ = eng.contacts()
    assert sorted(pairs[:, 1].tolist()) == [-3, -1]  # bottom and left wall


def test_overlap_with_one_wall_is_still_a_blow_up():
    eng = Engine([[0.05, 5.0], [5.0, 5.0]], [0.5, 0.5], walls=WALLS, **params())
    assert eng.overlap_fractions().wall == pytest.approx(0.45, rel=1e-12)
    with pytest.raises(SimulationError, match=r"overlap of 45% of a diameter with a wall disk "
                       r"at step 0 \(dt=0.02, kn=4.9348, vc=0\) \(limit 40%\); use a smaller dt"):
        eng.check_health()


def test_overlap_between_bulk_disks_is_still_a_blow_up():
    eng = Engine([[5.0, 5.0], [5.55, 5.0]], [0.5, 0.5], walls=WALLS, **params())
    with pytest.raises(SimulationError, match="45% of a diameter between bulk disks"):
        eng.check_health()


def test_escape_through_a_wall_is_a_blow_up():
    eng = Engine([[-0.7, 5.5], [5.0, 5.0]], [0.3, 0.5], walls=WALLS, **params())
    with pytest.raises(SimulationError, match=r"1 disk\(s\) \(first: 0\) escaped through a wall"):
        eng.check_health()


def test_high_friction_overlap_names_what_helps():
    eng = Engine([[5.0, 5.0], [5.5, 5.0]], [0.5, 0.5], walls=WALLS, **params(mu=10.0))
    with pytest.raises(SimulationError, match=r"with mu=10 contacts barely slide.*smaller mu "
                       r"\(paper: 0.5\) or a lower rho_max"):
        eng.check_health()


def test_too_large_a_time_step_is_still_caught():
    """A genuine blow-up (dt = 0.15, a collision in ~7 steps) with static friction and rigid
    rows stops the run, as before the corner exemption."""
    cfg = build_config(preset="poly-static", overrides={"n": 100, "vc": 1e-3})
    st = prepare_initial(cfg).state
    eng = Engine(st.positions, st.radii, velocities=st.velocities, walls=st.walls,
                 wall_speed=1e-3, **params(dt=0.15))
    with pytest.raises(SimulationError), np.errstate(all="ignore"):
        for _ in range(100):
            eng.run(100)
            eng.check_health()


def test_static_rigid_reproducer_completes_and_reports_the_crush(tmp_path):
    """The 2-second reproducer (N=400, vc=1e-3, poly-static, to rho 0.90): rigid rows
    complete and record a corner overlap of about a third of a diameter; affine rows keep the
    largest bulk-wall overlap below 15 %."""
    worst = {}
    for rows in ("rigid", "affine"):
        cfg = build_config(preset="poly-static",
                           overrides={"n": 400, "vc": 1e-3, "seed": 1, "wall_rows": rows})
        path = tmp_path / f"{rows}.h5"
        assert simulate(cfg, path, progress=False).complete
        run = read_run(path)
        assert run.snapshots[-1].rho >= 0.90
        worst[rows] = run.attrs["max_wall_overlap"]
    assert worst["rigid"] > 0.25
    assert worst["affine"] < 0.15


def test_corner_crush_beyond_the_limit_warns_once_and_completes(tmp_path):
    """N=1000 at vc=1e-3: the corner overlap passes 40 % near rho 0.85, which stopped such
    runs before; now the run completes with one warning naming --wall-rows affine."""
    cfg = build_config(preset="poly-static", overrides={
        "n": 1000, "vc": 1e-3, "rho_max": 0.86, "rho_step": 0.01, "exposure": 50,
        "wall_rows": "rigid"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert simulate(cfg, tmp_path / "r.h5", progress=False).complete
    crush = [w for w in caught if issubclass(w.category, CornerCrushWarning)]
    assert len(crush) == 1
    assert "corner pocket" in str(crush[0].message)
    assert "--wall-rows affine" in str(crush[0].message)
    assert read_run(tmp_path / "r.h5").attrs["max_wall_overlap"] > 0.4


# ------------------------------------------------------------------ configuration and CLI
def test_wall_rows_config_key(tmp_path):
    assert SimulationConfig().wall_rows == "affine"
    assert build_config(preset="poly-static").wall_rows == "affine"
    assert SimulationConfig(wall_rows="rigid").to_dict()["wall_rows"] == "rigid"
    with pytest.raises(InputError, match=r"wall_rows='slanted' is invalid: choose affine"):
        SimulationConfig(wall_rows="slanted")
    with pytest.raises(InputError, match="wall_rows must be a string"):
        SimulationConfig(wall_rows=1)
    toml = tmp_path / "c.toml"
    toml.write_text('preset = "poly-static"\nwall_rows = "rigid"\n')
    assert build_config(toml=toml).wall_rows == "rigid"
    # a stored config written before the key existed reads as rigid rows, not the default
    old = SimulationConfig().to_dict()
    del old["wall_rows"]
    assert SimulationConfig.from_dict(old).wall_rows == "rigid"
    assert SimulationConfig.from_dict(SimulationConfig().to_dict()).wall_rows == "affine"


def test_wall_rows_flag_is_recorded_in_the_file(tmp_path):
    cmd = [sys.executable, "-m", "forcetopo", "simulate", "--n", "25", "--vc", "5e-3",
           "--rho-max", "0.64", "--wall-rows", "affine", "--out", str(tmp_path / "a.h5"),
           "--quiet"]
    out = subprocess.run(cmd, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    with h5py.File(tmp_path / "a.h5") as f:
        assert json.loads(f.attrs["config"])["wall_rows"] == "affine"
        assert 0.0 <= float(f.attrs["max_wall_overlap"]) < 0.4
    bad = subprocess.run(cmd[:-4] + ["bent", "--out", str(tmp_path / "b.h5")],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "invalid choice: 'bent'" in bad.stderr


# ------------------------------------------------------------------ corner pockets (default)
def _corner_gaps(eng):
    """Distances between each wall disk of one row and each of the perpendicular row's disks
    near the four corners, both inside the box of centre lines widened by 1.5 d_ave (the disks
    that bound a corner pocket), keyed by (row a, disk, row b, disk), with the current corner
    scale ``s`` of the box."""
    xl, xr, yb, yt = eng.wall_positions
    disks = eng.wall_disks()
    nw = len(disks) // 4
    rows = [disks[w * nw:(w + 1) * nw] for w in range(4)]
    inside = [(r[:, 0] > xl - 1.5) & (r[:, 0] < xr + 1.5) & (r[:, 1] > yb - 1.5)
              & (r[:, 1] < yt + 1.5) for r in rows]
    gaps = {}
    for a in (0, 1):
        for b in (2, 3):
            for i in np.flatnonzero(inside[a]):
                for j in np.flatnonzero(inside[b]):
                    d = np.hypot(*(rows[a][i] - rows[b][j]))
                    if d < 3.0:
                        gaps[(a, i, b, j)] = d
    return gaps


@pytest.mark.parametrize("rows", ["rigid", "affine"])
def test_no_corner_pocket_closes_faster_than_the_box(rows):
    """Affine rows (the default): every distance between a disk of one row and a disk of the
    perpendicular row near a corner shrinks exactly in proportion to the box (the corner
    pocket keeps its shape), so a disk in a pocket is never squeezed by the walls' geometry.
    Rigid rows slide through each other: some such pair closes from over 1 to below 0.5 d_ave
    within one d_ave of wall travel (the corner crush)."""
    rng = np.random.default_rng(3)
    pos, r, _, walls = random_gas(6, 11.3, rng)
    vc = 0.01
    eng = Engine(pos, r, walls=walls, wall_speed=vc, wall_rows=rows, **params())
    before = _corner_gaps(eng)
    eng.run(5000)  # each wall moves by 1 d_ave
    after = _corner_gaps(eng)
    s = (eng.wall_positions[3] - eng.wall_positions[2]) / (walls[3] - walls[2])
    common = sorted(set(before) & set(after))
    assert len(common) >= 8
    ratio = np.array([after[k] / before[k] for k in common])
    if rows == "affine":
        np.testing.assert_allclose(ratio, s, rtol=1e-12)
    else:
        closing = [k for k in common if before[k] > 1.0 and after[k] < 0.5]
        assert closing and ratio.min() < 0.5 < s


def test_default_walls_keep_corner_disks_from_carrying_the_force(tmp_path):
    """A short static-friction compression below jamming (N = 400, vc = 1e-3, the default
    walls): the disks touching two walls carry at most 5 % of sum(F) in every snapshot and
    overlap a wall disk by at most 15 % of a diameter. With rigid rows the same run puts
    almost all of sum(F) on corner disks (so the check can fail)."""
    share = {}
    for rows in ("default", "rigid"):
        over = {"n": 400, "vc": 1e-3, "seed": 0, "rho_max": 0.74, "rho_step": 0.01}
        if rows == "rigid":
            over["wall_rows"] = "rigid"
        cfg = build_config(preset="poly-static", overrides=over)
        path = tmp_path / f"{rows}.h5"
        assert simulate(cfg, path, progress=False).complete
        run = read_run(path)
        worst = 0.0
        for snap in run.snapshots:
            wall = snap.contacts[:, 1] < 0
            touches = np.zeros((len(snap.force), 4), dtype=bool)
            touches[snap.contacts[wall, 0], -snap.contacts[wall, 1] - 1] = True
            corner = np.count_nonzero(touches, axis=1) >= 2
            worst = max(worst, snap.force[corner].sum() / snap.force.sum())
        share[rows] = worst
        if rows == "default":
            assert run.config["wall_rows"] == "affine"
            assert run.attrs["max_wall_overlap"] <= 0.15
    assert share["default"] <= 0.05
    assert share["rigid"] > 0.5


def test_a_run_file_without_wall_rows_reads_as_rigid_rows(tmp_path):
    """The committed sample of format 1.0 (written before wall_rows) describes and resumes as
    rigid rows, whatever the default."""
    from forcetopo.cli.simulate import describe_run
    from forcetopo.io import read_run_attrs

    config, _ = read_run_attrs(DATA / "run-v1.0.h5")
    assert "wall_rows" not in config
    assert SimulationConfig.from_dict(config).wall_rows == "rigid"
    assert "rigid wall rows" in describe_run(DATA / "run-v1.0.h5")


@pytest.mark.parametrize("preset", ["poly-kinetic", "poly-static", "mono-kinetic", "mono-static"])
def test_the_presets_on_affine_rows_keep_their_bits(preset):
    """Each preset on the default walls gives the bits stored by
    ``tests/data/make_engine_affine_presets.py`` (the engine before the contact law became one
    function): a change of the force loops that changes one bit fails here."""
    with np.load(DATA / "engine_affine_presets.npz", allow_pickle=False) as f:
        ref = dict(f)
    cfg = build_config(preset=preset, overrides={"n": 64, "vc": 5e-3, "seed": 5})
    st = prepare_initial(cfg)
    _assert_the_stored_bits(make_engine(st.config, st.state), ref, preset)
