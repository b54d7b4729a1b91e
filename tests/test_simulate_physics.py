"""Physics of the DEM engine checked against physics: binary collisions, Coulomb friction,
conservation laws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import (
    KN_DEFAULT,
    collision_time,
    damping_from_restitution,
    mass,
    moment_of_inertia,
)

KN = KN_DEFAULT
KT = 0.8 * KN
MBAR = 0.5  # reduced mass of two average disks


def _engine(pos, vel, om=None, *, kt=KT, mu=0.5, e_n=0.5, dt=0.002):
    return Engine(pos, [0.5, 0.5], velocities=vel, angular_velocities=om, kn=KN, kt=kt,
                  e_n=e_n, mu=mu, dt=dt)


def _cross(t, g, dt):
    """Time at which the gap g crosses zero between the samples t and t + dt (linear)."""
    return t + g[0] / (g[0] - g[1]) * dt


def head_on(e_n, dt, phase, v=0.5):
    """Two average disks approaching head-on; returns restitution and contact duration."""
    x0 = 1.0 + phase * dt * 2 * v  # first contact at a fraction `phase` into a step
    eng = _engine([[0.0, 0.0], [x0, 0.0]], [[v, 0.0], [-v, 0.0]], e_n=e_n, dt=dt)
    gaps = [x0 - 1.0]
    times = [0.0]
    while not (len(gaps) > 2 and gaps[-2] < 0 <= gaps[-1]):
        eng.run(1)
        p = eng.positions
        gaps.append(p[1, 0] - p[0, 0] - 1.0)
        times.append(eng.time)
        assert len(gaps) < 10 / dt
    gaps = np.array(gaps)
    k0 = np.nonzero((gaps[:-1] >= 0) & (gaps[1:] < 0))[0][0]
    t_in = _cross(times[k0], gaps[k0:k0 + 2], dt)
    t_out = _cross(times[-2], gaps[-2:], dt)
    eng.run(3)
    vel = eng.velocities
    assert len(eng.contacts()[0]) == 0
    return (vel[1, 0] - vel[0, 0]) / (2 * v), t_out - t_in


@pytest.mark.parametrize("e_n", [0.5, 0.9])
def test_head_on_restitution_and_duration(e_n):
    expected_t = collision_time(KN, damping_from_restitution(e_n, KN))
    for phase in (0.1, 0.5, 0.9):
        e, t = head_on(e_n, 0.002, phase)
        assert e == pytest.approx(e_n, rel=5e-3)
        assert t == pytest.approx(expected_t, rel=1e-3)


@pytest.mark.parametrize("e_n", [0.5, 0.9])
def test_head_on_at_production_time_step(e_n):
    """At dt = 0.02 (50 steps per collision) the duration is still exact to 1e-3; the
    restitution depends on where in a step the contact starts (the damping force switches
    on and off discontinuously, which a Gear scheme resolves only to O(dt)): within 3%."""
    expected_t = collision_time(KN, damping_from_restitution(e_n, KN))
    es = []
    for phase in np.linspace(0.05, 0.95, 7):
        e, t = head_on(e_n, 0.02, phase)
        es.append(e)
        assert t == pytest.approx(expected_t, rel=1e-2)
    assert np.allclose(es, e_n, rtol=3e-2)
    assert np.mean(es) == pytest.approx(e_n, rel=1e-2)


def _damped_oscillator_impulses(vn, e_n=0.5):
    """Integral of F_n and of |F_n| over a collision with approach speed vn (analytic x(t))."""
    gn = damping_from_restitution(e_n, KN)
    wd = math.sqrt(KN / MBAR - gn**2 / 4)
    t = np.linspace(0.0, math.pi / wd, 200001)
    x = vn / wd * np.exp(-gn * t / 2) * np.sin(wd * t)
    xdot = vn * np.exp(-gn * t / 2) * (np.cos(wd * t) - gn / (2 * wd) * np.sin(wd * t))
    f = KN * x + gn * MBAR * xdot
    return np.trapezoid(f, t), np.trapezoid(np.abs(f), t)


def _collide_track(vn, ut, spin, *, kt, mu, dt=0.002):
    """Disk 0 (left) and 1 (right) collide along x with approach speed vn, relative
    tangential (y) velocity ut and spin `spin` on disk 0. Returns start/end velocities,
    spins and the fraction of contact steps at the Coulomb cap."""
    v = np.array([[vn / 2, ut / 2], [-vn / 2, -ut / 2]])
    w = np.array([spin, 0.0])
    eng = _engine([[0.0, 0.0], [1.0 + 0.3 * dt * vn, 0.0]], v, w, kt=kt, mu=mu, dt=dt)
    capped = 0
    steps = 0
    for _ in range(int(1.6 / dt)):
        eng.run(1)
        pairs, fn, ft = eng.contacts()
        if len(pairs):
            steps += 1
            capped += bool(ft[0] >= mu * abs(fn[0]) * (1 - 1e-12))
    assert len(eng.contacts()[0]) == 0
    return v, w, eng.velocities, eng.angular_velocities, capped / steps


def _slip(v, w, r=0.5):
    """Velocity of disk 0's contact point relative to disk 1's along y (normal along x)."""
    return v[0, 1] - v[1, 1] + (w[0] + w[1]) * r


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_oblique_sliding_impulse_is_mu_times_normal_impulse(kt):
    """A spinning disk hits another head-on and slides throughout: the tangential impulse
    (from the change of spin, torque = lever arm x F_t) is mu times the impulse of |F_n|
    of the damped oscillator, and the normal impulse is mbar (1 + e_n) v_n."""
    vn = 0.02
    v0, w0, v1, w1, frac_capped = _collide_track(vn, 0.0, 2.0, kt=kt, mu=0.5)
    jn, jabs = _damped_oscillator_impulses(vn)
    assert jn == pytest.approx(MBAR * 1.5 * vn, rel=1e-6)  # check of the quadrature
    inertia = 1 / 8
    jt = inertia * (w0[0] - w1[0]) / 0.5
    assert jt == pytest.approx(0.5 * jabs, rel=1e-2)
    assert v0[0, 0] - v1[0, 0] == pytest.approx(jn, rel=1e-2)  # mass 1
    assert frac_capped > 0.95
    # friction only slows the slip, never reverses it
    assert 0 < _slip(v1, w1) < _slip(v0, w0)
    # and spins disk 1 the other way
    assert w1[1] < 0


def test_sticking_follows_the_tangential_spring():
    """Small incidence angle, no cap (mu huge): the contact-point slip is a damped linear
    oscillator of effective mass 1/(1/m_i + 1/m_j + a_i^2/I_i + a_j^2/I_j) = 1/6 over the
    normal contact time; with mu = 0.5 the contact sticks (stays inside the Coulomb cone)
    for most of the collision."""
    vn, u0 = 0.05, 0.005
    v0, w0, v1, w1, frac = _collide_track(vn, u0, 0.0, kt=KT, mu=1e6)
    assert frac == 0.0
    gn = damping_from_restitution(0.5, KN)
    t_c = collision_time(KN, gn)
    meff = 1 / 6
    sol = solve_ivp(lambda t, y: [y[1], -(KT * y[0] + gn / 2 * MBAR * y[1]) / meff],
                    [0, t_c], [0.0, u0], rtol=1e-12, atol=1e-15)
    assert _slip(v1, w1) == pytest.approx(sol.y[1, -1], abs=0.01 * u0)
    # without the rotational terms (effective mass mbar) the prediction is far off, so the
    # check above can fail
    wrong = solve_ivp(lambda t, y: [y[1], -(KT * y[0] + gn / 2 * MBAR * y[1]) / MBAR],
                      [0, t_c], [0.0, u0], rtol=1e-12, atol=1e-15)
    assert abs(_slip(v1, w1) - wrong.y[1, -1]) > 0.2 * u0

    v0, w0, v1, w1, frac = _collide_track(vn, u0, 0.0, kt=KT, mu=0.5)
    _, jabs = _damped_oscillator_impulses(vn)
    jt = (1 / 8) * abs(w0[0] - w1[0]) / 0.5
    assert jt < 0.1 * 0.5 * jabs
    assert frac < 0.2


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_coulomb_cap_never_exceeded(kt):
    rng = np.random.default_rng(8)
    n_side = 10
    n = n_side * n_side
    r = 0.5 * (1 + 0.2 * (rng.random(n) - 0.5))
    side = math.sqrt(np.pi * np.sum(r * r) / 0.78)
    a = side / n_side
    k = np.arange(n)
    pos = np.stack([(k % n_side + 0.5) * a, (k // n_side + 0.5) * a], axis=1)
    vel = rng.normal(scale=0.3, size=(n, 2))
    om = rng.normal(scale=1.0, size=n)
    eng = Engine(pos, r, velocities=vel, angular_velocities=om, kn=KN, kt=kt, e_n=0.5, mu=0.5,
                 dt=0.02, walls=[-0.5, side + 0.5, -0.5, side + 0.5], wall_speed=3e-3)
    n_contacts = 0
    n_capped = 0
    for _ in range(40):
        eng.run(50)
        pairs, fn, ft = eng.contacts()
        assert np.all(ft <= 0.5 * np.abs(fn) * (1 + 1e-12) + 1e-300)
        n_contacts += len(fn)
        n_capped += np.count_nonzero(ft >= 0.5 * np.abs(fn) * (1 - 1e-9))
    assert n_contacts > 2000 and n_capped > 10
    if kt > 0:
        assert n_capped < n_contacts  # static friction holds some contacts inside the cone


def _gas(seed=1, n=60, side=14.0):
    rng = np.random.default_rng(seed)
    r = 0.5 * (1 + 0.2 * (rng.random(n) - 0.5))
    pos = []
    while len(pos) < n:
        i = len(pos)
        p = rng.uniform(r[i], side - r[i], 2)
        if all(math.hypot(*(p - q)) > r[i] + r[k] + 0.1 for k, q in enumerate(pos)):
            pos.append(p)
    return np.array(pos), r, rng.normal(scale=0.5, size=(n, 2)), rng.normal(size=n)


def _momenta(eng):
    p, v, w, r = eng.positions, eng.velocities, eng.angular_velocities, eng.radii
    m = mass(r)
    com = (m[:, None] * p).sum(0) / m.sum()
    vcm = (m[:, None] * v).sum(0) / m.sum()
    d, u = p - com, v - vcm
    lz = np.sum(m * (d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0])) + np.sum(moment_of_inertia(r) * w)
    return lz, (m[:, None] * v).sum(0)


@pytest.mark.parametrize("kt", [KT, 0.0])
def test_angular_momentum_conserved_without_walls(kt):
    pos, r, vel, om = _gas()
    eng = Engine(pos, r, velocities=vel, angular_velocities=om, kn=KN, kt=kt, e_n=0.5, mu=0.5,
                 dt=0.02)
    l0, p0 = _momenta(eng)
    e0 = eng.kinetic_energy()
    seen = 0
    for _ in range(50):
        eng.run(100)
        seen += len(eng.contacts()[0])
    l1, p1 = _momenta(eng)
    assert seen > 20
    assert eng.kinetic_energy() < 0.95 * e0  # collisions happened, with friction and damping
    assert l1 == pytest.approx(l0, rel=1e-7)
    np.testing.assert_allclose(p1, p0, rtol=1e-12)


def _total_energy(eng):
    p, r = eng.positions, eng.radii
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    ov = np.triu(np.clip(r[:, None] + r[None, :] - d, 0, None), 1)
    return eng.kinetic_energy() + 0.5 * KN * np.sum(ov**2)


@pytest.mark.parametrize("dt, bound", [(0.02, 2e-4), (0.01, 5e-5)])
def test_energy_conserved_without_damping(dt, bound):
    pos, r, vel, om = _gas()
    eng = Engine(pos, r, velocities=vel, angular_velocities=om, kn=KN, kt=0.0, e_n=1.0, mu=0.5,
                 dt=dt)
    e0 = _total_energy(eng)
    seen = 0
    worst = 0.0
    for _ in range(50):
        eng.run(int(round(2.0 / dt)))
        seen += len(eng.contacts()[0])
        worst = max(worst, abs(_total_energy(eng) / e0 - 1))
    assert seen > 20
    assert worst < bound
