"""The DEM engine's machinery: naive twin, neighbour list and springs, bookkeeping, state."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import SimulationError
from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import KN_DEFAULT

_spec = importlib.util.spec_from_file_location(
    "dem_naive", Path(__file__).parent / "reference" / "dem_naive.py")
dem_naive = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dem_naive)

KT = 0.8 * KN_DEFAULT


def random_gas(n, side, rng, *, gap=0.1, rp=0.2, vscale=0.3, wscale=0.5):
    """n disks at random without overlap in [0, side]^2 (inner tangent lines of the walls);
    ``wscale=None``: no angular velocities (None, and no random numbers drawn for them)."""
    r = 0.5 * (1 + rp * (rng.random(n) - 0.5))
    pos = []
    while len(pos) < n:
        i = len(pos)
        p = rng.uniform(r[i], side - r[i], 2)
        if all(math.hypot(*(p - q)) > r[i] + r[k] + gap for k, q in enumerate(pos)):
            pos.append(p)
    vel = rng.normal(scale=vscale, size=(n, 2))
    om = None if wscale is None else rng.normal(scale=wscale, size=n)
    walls = np.array([-0.5, side + 0.5, -0.5, side + 0.5])
    return np.array(pos), r, vel, om, walls


def lattice_packing(n_side, rho0, rng, *, rp=0.2, vscale=0.05):
    n = n_side * n_side
    r = 0.5 * (1 + rp * (rng.random(n) - 0.5))
    side = math.sqrt(np.pi * np.sum(r * r) / rho0)
    a = side / n_side
    k = np.arange(n)
    pos = np.stack([(k % n_side + 0.5) * a, (k // n_side + 0.5) * a], axis=1)
    vel = rng.normal(scale=vscale, size=(n, 2))
    walls = np.array([-0.5, side + 0.5, -0.5, side + 0.5])
    return pos, r, vel, walls


def params(**kw):
    p = dict(kn=KN_DEFAULT, kt=KT, e_n=0.5, mu=0.5, dt=0.02)
    p.update(kw)
    return p


# ----------------------------------------------------------------------------- naive twin
@pytest.mark.parametrize("kt", [KT, 0.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_trajectory_matches_naive_twin(kt, seed):
    """Forces, torques, springs, walls and the Gear integrator against an O(N^2) Python twin,
    with a tiny skin so that the list is rebuilt and the disks re-sorted many times."""
    rng = np.random.default_rng(seed)
    pos, r, vel, om, walls = random_gas(14, 6.0, rng)
    kw = params(kt=kt, walls=walls, wall_speed=0.01, velocities=vel, angular_velocities=om)
    eng = Engine(pos, r, skin=0.03, **kw)
    ref = dem_naive.NaiveDEM(pos, r, **kw)
    wall_contacts = 0
    bulk_contacts = 0
    for _ in range(8):
        eng.run(25)
        ref.run(25)
        wall_contacts += sum(j >= 14 for _, j in ref.springs)
        bulk_contacts += sum(j < 14 for _, j in ref.springs)
        np.testing.assert_allclose(eng.positions, ref.positions, rtol=0, atol=1e-10)
        np.testing.assert_allclose(eng.velocities, ref.velocities, rtol=0, atol=1e-10)
        np.testing.assert_allclose(eng.angular_velocities, ref.angular_velocities, rtol=0,
                                   atol=1e-10)
        np.testing.assert_allclose(eng.instant_force(), ref.fn_sum, rtol=0, atol=1e-10)
    assert wall_contacts > 0 and bulk_contacts > 0  # both kinds of contact were exercised
    assert eng.n_rebuilds > 50
    assert np.any(eng.order != np.arange(14))  # the engine really re-sorted


def test_forces_match_naive_on_dense_random_configuration():
    """One evaluation on overlapping random disks (walls included): per-disk forces, torques
    and per-contact forces."""
    rng = np.random.default_rng(7)
    n = 40
    side = 5.0
    pos = rng.uniform(0.3, side - 0.3, (n, 2))
    r = rng.uniform(0.4, 0.6, n)
    vel = rng.normal(scale=0.5, size=(n, 2))
    om = rng.normal(scale=1.0, size=n)
    walls = [-0.3, side + 0.3, -0.3, side + 0.3]
    kw = params(walls=walls, wall_speed=0.001, velocities=vel, angular_velocities=om)
    eng = Engine(pos, r, **kw)
    ref = dem_naive.NaiveDEM(pos, r, **kw)
    f, t = eng.forces()
    np.testing.assert_allclose(f, ref.force[:, :2], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(t, ref.force[:, 2], rtol=1e-12, atol=1e-12)
    pairs, fn, ft = eng.contacts()
    bulk = pairs[:, 1] >= 0
    expected = {k: v for k, v in ref.contact_forces.items() if k[1] < n}
    got = {tuple(p): (a, b) for p, a, b in zip(pairs[bulk], fn[bulk], ft[bulk])}
    assert set(got) == set(expected)
    for k, (a, b) in got.items():
        assert a == pytest.approx(expected[k][0], abs=1e-12)
        assert b == pytest.approx(expected[k][1], abs=1e-12)
    assert np.count_nonzero(~bulk) == sum(k[1] >= n for k in ref.contact_forces)
    # and after some steps, with springs loaded
    eng.run(5)
    ref.run(5)
    f, t = eng.forces()
    np.testing.assert_allclose(f, ref.force[:, :2], rtol=0, atol=1e-9)
    np.testing.assert_allclose(t, ref.force[:, 2], rtol=0, atol=1e-9)


# ----------------------------------------------------------------------- springs and list
def _compressed_packing(kt, skin, seed=3, steps=3000):
    rng = np.random.default_rng(seed)
    pos, r, vel, walls = lattice_packing(8, 0.80, rng)
    eng = Engine(pos, r, velocities=vel, walls=walls, wall_speed=2e-3, skin=skin,
                 **params(kt=kt))
    return eng


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_multi_step_kernels_give_the_bits_of_the_scalar_kernel(kt):
    """``run(1)`` evaluates every force with the scalar kernel (the last step of a call);
    ``run(n)`` switches between the compacting and the dense three-pass kernels by the
    contact fraction, keeps the radii rows of its scratch across steps and rebuilds the list
    in between: the same bits after a compression from a loose to a dense packing."""
    def packing():
        rng = np.random.default_rng(3)
        pos, r, vel, walls = lattice_packing(8, 0.80, rng)
        return Engine(pos, r, velocities=vel, walls=walls, wall_speed=1e-2, skin=0.1,
                      **params(kt=kt))

    def contact_fraction(eng):
        return eng.contacts()[0].shape[0] / eng.nstart[eng.n]

    scalar = packing()
    multi = packing()
    fractions = []
    for s in range(1200):
        scalar.run(1, accumulate=(s // 300) % 2 == 0)
        fractions.append(contact_fraction(scalar))
    for k in range(4):
        multi.run(300, accumulate=k % 2 == 0)
    # the dense kernel is chosen above a contact fraction of 0.6: both kernels ran
    assert min(fractions) < 0.5 and max(fractions[-300:]) > 0.7
    assert multi.n_rebuilds > 3
    for name in ("g", "xi", "accum"):
        np.testing.assert_array_equal(getattr(scalar, name), getattr(multi, name), err_msg=name)


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_near_entries_miss_no_contact_in_a_fast_gas(kt):
    """In a loose packing the compacting kernel tests only the list entries near contact,
    refreshed by a displacement bound: in a fast gas (disks cross the near margin in a few
    steps, so the entries are refreshed every few steps and collisions start between
    refreshes) ``run(n)`` gives the bits of ``run(1)``, whose scalar kernel tests every
    entry at every step."""
    def gas():
        rng = np.random.default_rng(11)
        pos, r, vel, walls = lattice_packing(10, 0.55, rng, vscale=0.3)
        return Engine(pos, r, velocities=vel, walls=walls, wall_speed=1e-3, skin=0.4,
                      **params(kt=kt))

    scalar, multi = gas(), gas()
    collisions = 0
    for s in range(600):
        scalar.run(1, accumulate=s >= 300)
        collisions += scalar.contacts()[0].shape[0]
        assert scalar.contacts()[0].shape[0] < 0.45 * scalar.nstart[scalar.n]  # compacting
    multi.run(300)
    multi.run(300, accumulate=True)
    assert collisions > 600 and multi.n_rebuilds > 5
    for name in ("g", "xi", "accum"):
        np.testing.assert_array_equal(getattr(scalar, name), getattr(multi, name), err_msg=name)


def test_springs_survive_rebuilds_and_resorting():
    """A compressed packing with long-lived contacts, once with a skin so small that the list
    is rebuilt (and the disks re-sorted) almost every step, once with a skin so large that it
    is never rebuilt: same trajectory. Dropping or mis-assigning springs at a rebuild would
    change the tangential forces at once."""
    often = _compressed_packing(KT, 1e-4)
    never = _compressed_packing(KT, 3.0)
    often.run(1500)
    never.run(1500)
    assert never.n_rebuilds == 1
    assert often.n_rebuilds > 1000
    pairs, fn, ft = often.contacts()
    assert len(pairs) > 60 and np.count_nonzero(ft > 1e-3) > 30  # loaded springs exist
    np.testing.assert_allclose(often.positions, never.positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(often.angular_velocities, never.angular_velocities, rtol=0,
                               atol=1e-8)
    p2, fn2, ft2 = never.contacts()
    np.testing.assert_array_equal(pairs, p2)
    np.testing.assert_allclose(ft, ft2, rtol=0, atol=1e-8)


def test_rebuild_carries_every_spring_bit_for_bit():
    """A rebuild that re-sorts the disks gives every entry of the new list the spring of its
    pair in the old list, bit for bit, with the sign flipped where owner and partner swapped
    (a spring is oriented as owner relative to partner), and (0.0, 0.0) to pairs that had no
    entry or a spring of two zeros: checked against a dictionary of the old list's springs
    keyed by the pair's original (or wall) ids, signed zeros included."""
    from forcetopo.simulate import _kernels as K

    eng = _compressed_packing(KT, 0.05)
    eng.run(400)
    n = eng.n
    m = int(eng.nstart[n])
    sid = lambda j: int(eng.order[j]) if j < n else int(j)  # noqa: E731  (stable id)
    old_nz = np.flatnonzero((eng.xi[0, :m] != 0.0) | (eng.xi[1, :m] != 0.0))
    assert len(old_nz) > 40
    # signed zeros in stored springs: one component -0.0, and a spring of two zeros (-0.0, 0.0)
    eng.xi[1, old_nz[0]] = -0.0
    eng.xi[:, old_nz[1]] = (-0.0, 0.0)
    old = {}
    owner = np.repeat(np.arange(n), np.diff(eng.nstart[:n + 1]))
    for k in range(m):
        old[(sid(owner[k]), sid(int(eng.nj[k])))] = eng.xi[:, k].copy()
    order_before = eng.order.copy()
    eng.g[0:2, 0, :n] += np.random.default_rng(5).normal(scale=0.1, size=(2, n))  # re-sort
    lines = K.wall_lines(eng.wall0, eng.wall_speed, eng.time)
    nj, xi, mb, rec, sstart = K.rebuild(n, eng.g, eng.rad_all, eng.inv_m, eng.inv_i,
                                        eng.order, eng.accum, eng.nstart, eng.nj, eng.xi,
                                        eng.mb, eng.rec, eng.ref, eng.par, lines, eng.wlo,
                                        eng.woff, eng._rmax, True)
    assert not np.array_equal(eng.order, order_before)  # the disks were re-sorted
    m2 = int(eng.nstart[n])
    owner2 = np.repeat(np.arange(n), np.diff(eng.nstart[:n + 1]))
    carried = flipped = 0
    for k in range(m2):
        a, b = sid(owner2[k]), sid(int(nj[k]))
        want = np.zeros(2)
        if (a, b) in old:
            want = old[(a, b)]
        elif (b, a) in old:
            want = -old[(b, a)]
            flipped += 1
        if want[0] == 0.0 and want[1] == 0.0:
            want = np.zeros(2)
        else:
            carried += 1
        assert xi[:, k].view(np.int64).tolist() == want.view(np.int64).tolist(), k
    assert carried > 30 and flipped > 0  # (40 and 3 here)


def test_dropping_springs_would_be_detected():
    """The comparison above can fail: a run whose springs are zeroed at one moment leaves the
    never-rebuilt trajectory."""
    a = _compressed_packing(KT, 3.0)
    b = _compressed_packing(KT, 3.0)
    a.run(700)
    b.run(700)
    b.xi[:] = 0.0
    a.run(800)
    b.run(800)
    assert np.abs(a.positions - b.positions).max() > 1e-6


def test_sustained_contact_keeps_its_spring():
    """Two disks squeezed side by side between the left and right walls and sheared against
    each other keep one loaded contact, while fast disks elsewhere force many rebuilds: the
    contact's tangential force history equals that of a run that never rebuilds."""
    # wall disks sit at integer y (see the layout in engine.py): the pair sits in a valley
    # between two of them on each side
    pair = [[0.34, 3.5], [1.31, 3.5]]
    gas_rng = np.random.default_rng(11)
    gas = [[0.5 + 0.9 * (k % 2), 7.0 + 1.3 * k] for k in range(5)]
    pos = np.array(pair + gas)
    r = np.full(len(pos), 0.5)
    r[2:] = 0.42
    vel = np.zeros((len(pos), 2))
    vel[0, 1], vel[1, 1] = 0.1, -0.1
    vel[2:] = gas_rng.normal(scale=1.0, size=(5, 2))
    walls = [-0.5, 2.15, -0.5, 14.5]
    hist = {}
    for skin in (0.005, 5.0):
        eng = Engine(pos, r, velocities=vel, walls=walls, skin=skin, **params())
        ft_hist = []
        for _ in range(60):
            eng.run(10)
            pairs, fn, ft = eng.contacts()
            rows = [k for k, p in enumerate(pairs) if tuple(p) == (0, 1)]
            assert len(rows) == 1  # the contact never opens
            ft_hist.append(ft[rows[0]])
        hist[skin] = (eng, np.array(ft_hist))
    assert hist[0.005][0].n_rebuilds > 100 and hist[5.0][0].n_rebuilds == 1
    assert np.all(hist[5.0][1][5:] > 1e-4)  # the spring is loaded
    np.testing.assert_allclose(hist[0.005][1], hist[5.0][1], rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(hist[0.005][0].positions, hist[5.0][0].positions, atol=1e-10)


# ----------------------------------------------------------------------------- bookkeeping
def test_walls_move_at_vc():
    rng = np.random.default_rng(0)
    pos, r, vel, om, walls = random_gas(6, 6.0, rng)
    vc = 0.01
    eng = Engine(pos, r, walls=walls, wall_speed=vc, **params())
    d0 = eng.wall_disks()
    eng.run(1000)
    t = 1000 * 0.02
    np.testing.assert_allclose(eng.wall_positions,
                               walls + np.array([1, -1, 1, -1]) * vc * t, rtol=0, atol=1e-12)
    d1 = eng.wall_disks()
    nw = len(d0) // 4
    shift = d1 - d0
    np.testing.assert_allclose(shift[:nw], [[vc * t, 0]] * nw, atol=1e-12)  # left
    np.testing.assert_allclose(shift[-nw:], [[0, -vc * t]] * nw, atol=1e-12)  # top
    # rows of touching unit disks spanning the box
    left = d0[:nw]
    np.testing.assert_allclose(np.diff(left[:, 1]), 1.0)
    assert left[0, 1] < walls[2] and left[-1, 1] > walls[3]


def test_set_wall_speed_keeps_walls_in_place():
    rng = np.random.default_rng(0)
    pos, r, vel, om, walls = random_gas(6, 6.0, rng)
    eng = Engine(pos, r, walls=walls, wall_speed=0.01, **params())
    eng.run(100)
    w = eng.wall_positions
    eng.set_wall_speed(0.002)
    np.testing.assert_allclose(eng.wall_positions, w, atol=1e-14)
    eng.run(100)
    np.testing.assert_allclose(eng.wall_positions, w + np.array([1, -1, 1, -1]) * 0.002 * 2.0,
                               atol=1e-12)


def test_packing_fraction_by_hand():
    # 3 x 2 disks of diameter 1 between walls whose inner tangent lines bound a 4 x 3 box
    pos = [[0.5 + i, 0.5 + j] for i in range(3) for j in range(2)]
    r = [0.5, 0.4, 0.5, 0.45, 0.5, 0.3]
    walls = [-0.5, 4.5, -0.5, 3.5]
    eng = Engine(pos, r, walls=walls, wall_speed=0.01, **params())
    area = math.pi * (3 * 0.25 + 0.16 + 0.2025 + 0.09)
    assert eng.packing_fraction() == pytest.approx(area / (4 * 3), rel=1e-14)
    eng.run(100)  # each wall moved 0.02 inward
    assert eng.packing_fraction() == pytest.approx(area / (3.96 * 2.96), rel=1e-12)
    assert math.isnan(Engine(pos, r, **params()).packing_fraction())


def test_contacts_in_original_order_with_wall_ids():
    # disk 0 touches the top wall, 1 the right wall, 2 and 4 touch each other,
    # 3 sits in the bottom-left corner touching both walls; 5 is free.
    # (wall disks sit at integer coordinates along the walls for this box)
    pos = [[3.0, 5.52], [5.52, 3.0], [2.0, 2.0], [0.38, 0.38], [2.95, 2.0], [4.0, 4.0]]
    r = [0.5, 0.5, 0.5, 0.5, 0.48, 0.4]
    walls = [-0.5, 6.5, -0.5, 6.5]
    eng = Engine(pos, r, walls=walls, **params())
    pairs, fn, ft = eng.contacts()
    got = {tuple(p) for p in pairs}
    assert got == {(0, -4), (1, -2), (2, 4), (3, -1), (3, -3)}
    assert np.all(fn > 0)
    assert pairs.dtype == np.int64
    # the overlap of 2 and 4: 0.98 - 0.95
    k = [tuple(p) for p in pairs].index((2, 4))
    assert fn[k] == pytest.approx(KN_DEFAULT * 0.03, rel=1e-12)
    f = eng.instant_force()
    assert f[5] == 0 and f[2] == pytest.approx(fn[k]) and f[3] > 0
    assert eng.coordination() == pytest.approx((2 * 1 + 4) / 6)
    assert eng.max_overlap_fraction() == pytest.approx(1 - math.hypot(0.88, 0.38))
    assert fn[[tuple(p) for p in pairs].index((0, -4))] == pytest.approx(KN_DEFAULT * 0.02)


def test_accumulator_is_the_time_average():
    eng = _compressed_packing(KT, 0.3, seed=2)
    eng.run(500)
    total = np.zeros(eng.n)
    for _ in range(20):
        eng.run(1, accumulate=True)
        total += eng.instant_force()
    assert eng.accumulated_steps == 20
    np.testing.assert_allclose(eng.averaged_force(), total / 20, rtol=1e-13)
    eng.reset_accumulator()
    eng.run(7, accumulate=True)
    assert eng.accumulated_steps == 7
    assert np.all(np.isfinite(eng.averaged_force()))


def test_arrays_in_original_order():
    rng = np.random.default_rng(4)
    pos, r, vel, om, walls = random_gas(30, 9.0, rng)
    eng = Engine(pos, r, velocities=vel, angular_velocities=om, walls=walls, **params())
    assert np.any(eng.order != np.arange(30))  # sorted internally from the start
    np.testing.assert_array_equal(eng.positions, pos)
    np.testing.assert_array_equal(eng.radii, r)
    np.testing.assert_allclose(eng.velocities, vel, rtol=1e-15)
    np.testing.assert_allclose(eng.angular_velocities, om, rtol=1e-15)


def test_kinetic_energy():
    v = np.array([[0.3, -0.1], [0.0, 0.2]])
    w = np.array([1.0, -2.0])
    r = np.array([0.5, 0.4])
    eng = Engine([[0, 0], [3, 0]], r, velocities=v, angular_velocities=w, **params())
    m = (2 * r) ** 2
    expected = 0.5 * np.sum(m * np.sum(v * v, axis=1)) + 0.5 * np.sum(0.5 * m * r**2 * w**2)
    assert eng.kinetic_energy() == pytest.approx(expected, rel=1e-14)


def test_check_health():
    eng = Engine([[0, 0], [0.5, 0]], [0.5, 0.5], **params())  # 50% overlap
    with pytest.raises(SimulationError, match="dt=0.02.*kn=4.93.*vc=0"):
        eng.check_health()
    eng = Engine([[0, 0], [0.9, 0]], [0.5, 0.5], **params())
    eng.check_health()
    eng.g[0, 1, 0] = np.nan
    with pytest.raises(SimulationError, match="non-finite"):
        eng.check_health()


# ------------------------------------------------------------------ determinism and state
def _run_dense(eng, steps):
    for k in range(steps // 100):
        eng.run(100, accumulate=(k % 2 == 1))
    return eng


def _snapshot(eng):
    pairs, fn, ft = eng.contacts()
    return [eng.positions, eng.velocities, eng.angular_velocities, eng.instant_force(),
            eng.averaged_force(), pairs, fn, ft, eng.wall_positions,
            np.array([eng.step, eng.accumulated_steps, eng.time])]


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_determinism(kt):
    a = _run_dense(_compressed_packing(kt, 0.1), 1200)
    b = _run_dense(_compressed_packing(kt, 0.1), 1200)
    for x, y in zip(_snapshot(a), _snapshot(b)):
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_state_roundtrip_is_bit_identical(kt, tmp_path):
    full = _run_dense(_compressed_packing(kt, 0.1), 1200)
    half = _run_dense(_compressed_packing(kt, 0.1), 500)
    half.run(100, accumulate=True)
    state = half.get_state()
    assert all(isinstance(v, np.ndarray) and v.dtype.kind in "fiu" for v in state.values())
    np.savez(tmp_path / "s.npz", **state)
    with np.load(tmp_path / "s.npz", allow_pickle=False) as f:
        resumed = Engine.from_state(dict(f))
    # the original keeps running too: the state is a copy
    half.run(50)
    for k in range(6, 12):
        resumed.run(100, accumulate=(k % 2 == 1))
    assert resumed.step == full.step
    for x, y in zip(_snapshot(full), _snapshot(resumed)):
        np.testing.assert_array_equal(x, y)


def _lattice_engine(threads):
    """An engine on a 14 x 14 lattice packing at packing fraction 0.80 (seed 5) with moving
    walls, run on ``threads`` threads."""
    rng = np.random.default_rng(5)
    pos, r, vel, walls = lattice_packing(14, 0.80, rng)
    return Engine(pos, r, velocities=vel, walls=walls, wall_speed=2e-3, skin=0.1,
                  threads=threads, **params())


@pytest.mark.parametrize("threads", [2, 3])
def test_threaded_sweep_gives_the_serial_bits(threads, monkeypatch):
    """The threaded sweep (each thread completes the forces of its own stripes, pulling the
    contributions of the stripe below in the order of the serial kernel) gives the serial
    bits for any thread count: positions, springs, accumulator, contacts, across rebuilds
    and a state round trip."""
    import forcetopo.simulate.engine as E

    serial = _run_dense(_lattice_engine(1), 900)
    monkeypatch.setattr(E, "MIN_THREADED_N", 0)
    monkeypatch.setattr(E, "MIN_THREADED_CONTACT_FRACTION", 0.0)
    monkeypatch.setattr(E, "TIMED_STRETCHES", False)  # the sweep even where it is slower
    par = _run_dense(_lattice_engine(threads), 400)
    par = Engine.from_state(par.get_state(), threads=threads)
    par.run(1)
    par.run(99)
    for k in range(5, 9):
        par.run(100, accumulate=(k % 2 == 1))
    assert par.step == serial.step and par.n_rebuilds > 3
    assert par._threaded_steps > 400  # since the round trip: the threaded path ran
    for x, y in zip(_snapshot(serial), _snapshot(par)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(serial.get_state()["xi"], par.get_state()["xi"])


@pytest.mark.parametrize("threads", [2, 3])
def test_threaded_sweep_gives_the_serial_bits_whatever_the_stripe_shares(threads,
                                                                         monkeypatch):
    """The bits do not depend on which thread computes which stripes: every call of the
    threaded sweep gets stripe bounds drawn at random (each thread two stripes or more, the
    shares as lopsided as the list allows), and the run equals the serial one."""
    import forcetopo.simulate.engine as E

    serial = _run_dense(_lattice_engine(1), 600)
    monkeypatch.setattr(E, "MIN_THREADED_N", 0)
    monkeypatch.setattr(E, "MIN_THREADED_CONTACT_FRACTION", 0.0)
    monkeypatch.setattr(E, "TIMED_STRETCHES", False)
    rng = np.random.default_rng(11)
    drawn = []

    def random_shares(nstart, sstart, k, cost=None):
        ns = sstart.shape[0] - 1
        if ns < 2 * k:
            return None
        cuts = np.sort(rng.choice(ns - 2 * k + 1, size=k - 1, replace=True))
        bounds = np.concatenate(([0], cuts + 2 * np.arange(1, k), [ns])).astype(np.int64)
        assert np.all(np.diff(bounds) >= 2)
        drawn.append(tuple(bounds))
        return bounds

    monkeypatch.setattr(E, "_share_stripes", random_shares)
    par = _run_dense(_lattice_engine(threads), 600)
    assert par.step == serial.step and par.n_rebuilds > 2
    assert par._threaded_steps > 300 and len(set(drawn)) > 2
    for x, y in zip(_snapshot(serial), _snapshot(par)):
        np.testing.assert_array_equal(x, y)
    np.testing.assert_array_equal(serial.get_state()["xi"], par.get_state()["xi"])


@pytest.mark.parametrize("threads_cost, most", [(4.0, "serial"), (0.5, "threads")])
def test_threaded_runs_take_the_faster_of_threads_and_one_thread(threads_cost, most,
                                                                 monkeypatch):
    """A threaded run is timed in stretches and keeps to whichever of the threaded sweep and
    one thread was faster (here on a fake clock: a threaded step costs ``threads_cost`` one
    -thread steps), retrying the slower one now and then; the serial bits either way."""
    import forcetopo.simulate.engine as E

    serial = _run_dense(_lattice_engine(1), 1500)
    monkeypatch.setattr(E, "MIN_THREADED_N", 0)
    monkeypatch.setattr(E, "MIN_THREADED_CONTACT_FRACTION", 0.0)
    monkeypatch.setattr(E, "THREAD_STRETCH_STEPS", 10)
    monkeypatch.setattr(E, "THREAD_PROBE_STEPS", 5)
    clock = [0.0]
    monkeypatch.setattr(E.time, "perf_counter", lambda: clock[0])
    eng = _lattice_engine(2)
    run_threaded, run_serial = eng._run_threaded, eng._run_serial
    counts = {"threads": 0, "serial": 0}

    def threaded(nsteps, accumulate):
        counts["threads"] += 1
        clock[0] += threads_cost * nsteps
        return run_threaded(nsteps, accumulate)

    def serial_stretch(nsteps, accumulate, *args, **kwargs):
        if not kwargs.get("record", True):  # a stretch of _run_timed
            counts["serial"] += 1
            clock[0] += nsteps
        return run_serial(nsteps, accumulate, *args, **kwargs)

    eng._run_threaded, eng._run_serial = threaded, serial_stretch
    _run_dense(eng, 1500)
    other = "threads" if most == "serial" else "serial"
    assert counts[most] > 4 * counts[other] and counts[other] >= 2  # retried, then kept away
    for x, y in zip(_snapshot(serial), _snapshot(eng)):
        np.testing.assert_array_equal(x, y)


def test_barrier_holds_a_thread_until_a_late_partner_arrives():
    """A thread that waits past its spins and yields (it naps) still passes only when its
    partner has arrived, and sees what the partner wrote before arriving."""
    import threading
    import time

    import numba

    from forcetopo.simulate._barrier import SPINS, YIELDS, barrier

    @numba.njit(nogil=True)
    def late(sync, flag, rounds):
        for b in range(1, rounds + 1):
            flag[0] = b
            barrier(sync, 2 * (2 * b - 1))
            barrier(sync, 4 * b)  # the partner read flag[0] in between

    @numba.njit(nogil=True)
    def early(sync, flag, seen, rounds):
        for b in range(1, rounds + 1):
            barrier(sync, 2 * (2 * b - 1))
            seen[b - 1] = flag[0]
            barrier(sync, 4 * b)

    assert SPINS > 0 and YIELDS > 0
    rounds = 3
    late(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64), 0)  # compile
    early(np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64),
          np.zeros(1, dtype=np.int64), 0)
    sync = np.zeros(1, dtype=np.int64)
    flag = np.zeros(1, dtype=np.int64)
    seen = np.full(rounds, -1, dtype=np.int64)
    other = threading.Thread(target=early, args=(sync, flag, seen, rounds))
    other.start()
    time.sleep(0.05)  # far beyond the spins and yields: the early thread is napping
    late(sync, flag, rounds)
    other.join(timeout=30)
    assert not other.is_alive()
    np.testing.assert_array_equal(seen, np.arange(1, rounds + 1))
    assert sync[0] == 4 * rounds


def test_flag_wait_holds_a_thread_until_the_flag_is_published():
    """A thread waiting for a flag (past its spins and yields: it naps) passes only once the
    partner has published that value, and then sees what the partner wrote before."""
    import threading
    import time

    import numba

    from forcetopo.simulate._barrier import publish, wait_for

    @numba.njit(nogil=True)
    def late(sync, data, rounds):
        for b in range(1, rounds + 1):
            data[b - 1] = 10 * b
            publish(sync, 8, b)

    @numba.njit(nogil=True)
    def early(sync, data, seen, rounds):
        for b in range(1, rounds + 1):
            wait_for(sync, 8, b)
            seen[b - 1] = data[b - 1]

    rounds = 200
    sync = np.zeros(16, dtype=np.int64)
    data = np.zeros(rounds, dtype=np.int64)
    seen = np.full(rounds, -1, dtype=np.int64)
    late(np.zeros(16, dtype=np.int64), np.zeros(rounds, dtype=np.int64), 0)  # compile
    early(sync, data, seen, 0)
    other = threading.Thread(target=early, args=(sync, data, seen, rounds))
    other.start()
    time.sleep(0.05)  # far beyond the spins and yields: the waiting thread is napping
    assert other.is_alive() and seen[0] == -1
    late(sync, data, rounds)
    other.join(timeout=30)
    assert not other.is_alive()
    np.testing.assert_array_equal(seen, 10 * np.arange(1, rounds + 1))
    assert sync[8] == rounds and sync[0] == 0


@pytest.mark.parametrize("dearer, factor", [(1, 1.5), (0, 2.0)])
def test_stripe_shares_follow_the_work_each_thread_measured(dearer, factor):
    """The stripes are shared by list entries and disks, then by the cost per unit each
    thread measured: with one half of the stripes ``factor`` times as costly per unit (the
    truth of this synthetic case), a few stretches bring the threads' work within about one
    stripe's work of equal, where equal units were ``factor`` apart."""
    from forcetopo.simulate.engine import _share_stripes, _stripe_cost

    ns = 40
    sstart = np.arange(ns + 1) * 10  # 10 disks a stripe, 10 entries a disk
    nstart = np.arange(sstart[-1] + 1) * 10
    units = np.diff(nstart[sstart] + sstart).astype(float)
    half = np.arange(ns) >= ns // 2
    truth = np.where(half if dearer == 1 else ~half, factor, 1.0)
    cost = None
    for stretch in range(8):
        bounds = _share_stripes(nstart, sstart, 2, cost)
        busy = np.array([(units * truth)[bounds[t]:bounds[t + 1]].sum() for t in range(2)])
        if stretch == 0:
            assert max(busy) / min(busy) > factor * 0.9  # equal units, unequal work
        cost = _stripe_cost(cost, nstart, sstart, bounds, busy)
    assert abs(busy[0] - busy[1]) <= (units * truth).max() * 1.01
    assert np.all(np.diff(bounds) >= 2)
    # costs so uneven that one thread would get a single stripe: shared by entries instead
    few = np.arange(7) * 10
    steep = np.array([4.0, 0.25, 0.25, 0.25, 0.25, 0.25])
    np.testing.assert_array_equal(_share_stripes(np.arange(61) * 10, few, 2, steep),
                                  _share_stripes(np.arange(61) * 10, few, 2))
    assert np.all(np.diff(_share_stripes(np.arange(61) * 10, few, 2, steep)) >= 2)


def test_threads_are_not_used_where_they_do_not_help():
    """Below MIN_THREADED_N, threads > 1 run on one thread, with a warning; same bits."""
    serial = _run_dense(_compressed_packing(KT, 0.1), 300)
    rng = np.random.default_rng(3)
    pos, r, vel, walls = lattice_packing(8, 0.80, rng)
    below = r"threads=2 is not used for 64 disks .* running on one thread"
    with pytest.warns(RuntimeWarning, match=below):
        two = Engine(pos, r, velocities=vel, walls=walls, wall_speed=2e-3, skin=0.1,
                     threads=2, **params())
    _run_dense(two, 300)
    assert two._threaded_steps == 0
    for x, y in zip(_snapshot(serial), _snapshot(two)):
        np.testing.assert_array_equal(x, y)


def test_threads_are_used_from_min_threaded_n_on_in_dense_packings(monkeypatch):
    """From MIN_THREADED_N disks on, threads > 1 run the threaded sweep (no warning) where
    the contact fraction of the last step exceeds MIN_THREADED_CONTACT_FRACTION, else one
    thread; the serial bits either way."""
    import warnings

    import forcetopo.simulate.engine as E

    side = math.ceil(math.sqrt(E.MIN_THREADED_N))
    monkeypatch.setattr(E, "TIMED_STRETCHES", False)  # the sweep wherever it is offered
    runs = []
    for threads, fraction in ((1, 0.0), (2, 1.0), (2, 0.0)):
        monkeypatch.setattr(E, "MIN_THREADED_CONTACT_FRACTION", fraction)
        rng = np.random.default_rng(8)
        pos, r, vel, walls = lattice_packing(side, 0.80, rng)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            eng = Engine(pos, r, velocities=vel, walls=walls, wall_speed=2e-3, threads=threads,
                         **params())
        eng.run(30, accumulate=True)
        runs.append(eng)
    assert [e._threaded_steps > 0 for e in runs] == [False, False, True]
    for x, y, z in zip(_snapshot(runs[0]), _snapshot(runs[1]), _snapshot(runs[2])):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)


def test_state_without_derived_reduced_masses():
    """States written before the per-entry reduced masses were stored still resume exactly."""
    a = _run_dense(_compressed_packing(KT, 0.1), 300)
    state = a.get_state()
    del state["mb"]
    b = Engine.from_state(state)
    a.run(200)
    b.run(200)
    np.testing.assert_array_equal(a.positions, b.positions)


def test_engine_refuses_bad_skin_and_threads():
    with pytest.raises(ValueError, match="skin must be positive"):
        Engine([[0, 0]], [0.5], skin=0.0, **params())
    with pytest.raises(ValueError, match="threads must be at least 1"):
        Engine([[0, 0]], [0.5], threads=0, **params())
    with pytest.raises(ValueError, match="positions must have shape"):
        Engine([[0, 0, 0]], [0.5], **params())


@pytest.mark.slow
def test_long_compression_matches_naive_twin():
    """A longer run against the naive twin: 30 disks compressed by the walls to contact
    with static friction, 3000 steps, frequent rebuilds."""
    rng = np.random.default_rng(21)
    pos, r, vel, walls = lattice_packing(5, 0.55, rng, vscale=0.2)
    kw = params(walls=walls, wall_speed=2e-3, velocities=vel)
    eng = Engine(pos, r, skin=0.02, **kw)
    ref = dem_naive.NaiveDEM(pos, r, **kw)
    seen = 0
    for _ in range(30):
        eng.run(100)
        ref.run(100)
        seen += len(ref.springs)
        np.testing.assert_allclose(eng.positions, ref.positions, rtol=0, atol=1e-8)
        np.testing.assert_allclose(eng.instant_force(), ref.fn_sum, rtol=0, atol=1e-8)
    assert seen > 100 and eng.n_rebuilds > 100


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_three_pass_force_kernel_gives_the_same_bits(kt):
    """The SIMD-friendly three-pass force evaluation (used for all but the last step of a
    run) equals the recording one-pass kernel bit for bit, springs included."""
    from forcetopo.simulate import _kernels as K

    eng = _run_dense(_compressed_packing(kt, 0.1), 600)
    n, nt = eng.n, eng.g.shape[2]
    a = [eng.frc.copy(), eng.xi.copy(), eng.fn_sum.copy()]
    b = [eng.frc.copy(), eng.xi.copy(), eng.fn_sum.copy()]
    K.forces(n, nt, eng.g, a[0], eng.rad_all, eng.inv_m, eng.nstart, eng.nj, a[1], eng.mb,
             eng.rec.copy(), a[2], eng.par, eng.sstart, 1.0, True, False)
    cap = eng.nj.shape[0]
    own, rsum = np.empty(cap, dtype=np.int64), np.empty(cap)
    K.entry_owners(n, eng.nstart, eng.nj, eng.rad_all, own, rsum)
    K.forces_fast(n, nt, eng.g, b[0], eng.rad_all, eng.nstart, eng.nj, b[1], eng.mb, b[2],
                  eng.par, eng.sstart, np.empty((K.NSCRATCH, cap)),
                  np.empty(cap, dtype=np.int64), own, rsum, np.empty(cap, dtype=np.int64),
                  np.empty(eng.sstart.shape[0], dtype=np.int64), True)
    assert np.count_nonzero(a[0][:, :n]) > n
    # the bulk disks' forces and sums (the wall rows are scratch to the three passes), springs
    np.testing.assert_array_equal(a[0][:, :n], b[0][:, :n])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2][:n], b[2][:n])


@pytest.mark.parametrize("kt, mu", [(KT, 0.5), (0.0, 0.5), (KT, 0.02), (0.0, 0.002)])
def test_dense_three_pass_variant_gives_the_same_bits(kt, mu):
    """The dense kernel takes every tangential force as uncapped in its vector loop and redoes
    the capped contacts afterwards: the same bits as the scalar kernel, whether a few
    contacts slide (mu = 0.5) or most of them (small mu)."""
    from forcetopo.simulate import _kernels as K

    eng = _run_dense(_compressed_packing(kt, 0.1), 600)
    eng.par[K.P_MU] = mu
    n, nt = eng.n, eng.g.shape[2]
    a = [eng.frc.copy(), eng.xi.copy(), eng.fn_sum.copy()]
    b = [eng.frc.copy(), eng.xi.copy(), eng.fn_sum.copy()]
    rec = eng.rec.copy()
    K.forces(n, nt, eng.g, a[0], eng.rad_all, eng.inv_m, eng.nstart, eng.nj, a[1], eng.mb,
             rec, a[2], eng.par, eng.sstart, 1.0, True, True)
    m = eng.nstart[n]
    on = rec[0, :m] > 0.0
    sliding = on & (rec[2, :m] >= mu * np.abs(rec[1, :m]) * (1.0 - 1e-12))
    assert 0 < np.count_nonzero(sliding) < np.count_nonzero(on)  # both kinds present
    if mu < 0.1:
        assert np.count_nonzero(sliding) > 0.3 * np.count_nonzero(on)
    cap = eng.nj.shape[0]
    own = np.empty(cap, dtype=np.int64)
    K.entry_owners(n, eng.nstart, eng.nj, eng.rad_all, own, np.empty(cap))
    nc = K.forces_dense(n, nt, eng.g, b[0], eng.rad_all, eng.nstart, eng.nj, b[1], eng.mb,
                        b[2], eng.par, eng.sstart, np.empty((K.NSCRATCH, cap)), own, True)
    assert 0 < nc < eng.nstart[n]  # both contacts and non-contact entries were present
    # the bulk disks' forces and sums (the wall rows are the dense kernel's scratch)
    np.testing.assert_array_equal(a[0][:, :n], b[0][:, :n])
    np.testing.assert_array_equal(a[1], b[1])
    np.testing.assert_array_equal(a[2][:n], b[2][:n])
    assert np.count_nonzero(a[0][:, :n]) > n


def test_fused_corrector_and_predictor_give_the_bits_of_the_two_kernels():
    """``correct_predict`` (this step's corrector and the next step's predictor in one pass,
    all but the last step of a run) leaves every Gear value as ``correct`` followed by the
    predictor does, bit for bit, wall disks untouched."""
    from forcetopo.simulate import _kernels as K

    rng = np.random.default_rng(11)
    n, nw = 257, 9  # (not a multiple of the vector width)
    g = rng.normal(size=(3, 5, n + nw)) * np.array([1.0, 1e-2, 1e-4, 1e-6, 1e-8])[:, None]
    frc = rng.normal(size=(3, n + nw))
    inv_m = rng.uniform(0.5, 2.0, n + nw)
    inv_i = rng.uniform(1.0, 8.0, n)
    half_dt2 = 0.5 * 0.02 ** 2
    a = g.copy()
    K.correct(n, a, frc, inv_m, inv_i, half_dt2)
    K._predict_only(n, a)
    b = g.copy()
    K.correct_predict(n, b, frc, inv_m, inv_i, half_dt2)
    assert not np.array_equal(a, g)
    np.testing.assert_array_equal(a, b)
