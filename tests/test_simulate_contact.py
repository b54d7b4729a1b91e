"""The pair contact law (``simulate/_contact.py``) against the naive reference twin's pair
force, written independently with numpy vectors (``tests/reference/dem_naive.py``)."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.simulate import _contact as C
from forcetopo.simulate import _kernels as K
from forcetopo.simulate.model import KN_DEFAULT, damping_from_restitution

_spec = importlib.util.spec_from_file_location(
    "dem_naive", Path(__file__).parent / "reference" / "dem_naive.py")
dem_naive = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(dem_naive)

DT = 0.02


def _pair(rng, *, wall):
    """A random overlapping pair: positions, velocities, spins, radii, masses, a spring."""
    ri = rng.uniform(0.4, 0.6)
    rj = 0.5 if wall else rng.uniform(0.4, 0.6)
    ang = rng.uniform(0, 2 * math.pi)
    dist = (ri + rj) * rng.uniform(0.9, 0.999)
    xi_pos = rng.normal(size=2)
    xj_pos = xi_pos - dist * np.array([math.cos(ang), math.sin(ang)])
    vi, vj = rng.normal(scale=0.3, size=(2, 2))
    wi, wj = rng.normal(scale=0.5, size=2)
    if wall:
        wj = 0.0
    mi = (2 * ri) ** 2
    mj = math.inf if wall else (2 * rj) ** 2
    spring = rng.normal(scale=0.05, size=2)
    return xi_pos, xj_pos, vi, vj, wi, wj, ri, rj, mi, mj, spring


@pytest.mark.parametrize("kt_over_kn, mu", [(0.8, 0.5), (0.0, 0.5), (0.8, 0.05), (0.0, 0.05)])
def test_pair_force_matches_the_naive_twin(kt_over_kn, mu):
    """Force, torques, normal force and spring of random pairs (bulk and wall, sticking and
    sliding) as the reference computes them from the model's formulas."""
    kn, kt = KN_DEFAULT, kt_over_kn * KN_DEFAULT
    gamma_n = damping_from_restitution(0.5, kn)
    par = np.zeros(K.NPAR)
    C.pack_law(par, kn=kn, kt=kt, gamma_n=gamma_n, mu=mu, dt=DT)
    law = C.law(par)
    rng = np.random.default_rng(3)
    kinds = {True: 0, False: 0}
    for trial in range(200):
        xi_pos, xj_pos, vi, vj, wi, wj, ri, rj, mi, mj, spring = _pair(rng, wall=trial % 4 == 0)
        ref = dem_naive.pair_force(xi_pos, xj_pos, vi, vj, wi, wj, ri, rj, mi, mj, spring, kn,
                                   kt, gamma_n, 0.5 * gamma_n, mu, DT, True)
        f_ref, ti_ref, tj_ref, s_ref, fn_ref, ft_ref = ref
        mbar = mi if math.isinf(mj) else mi * mj / (mi + mj)
        d = xi_pos - xj_pos
        dv = (vi - vj) * DT
        out = C.pair_force(d[0], d[1], dv[0], dv[1], wi * DT, wj * DT, ri, rj, mbar,
                           spring[0], spring[1], law, kt > 0.0, True, 1.0, True)
        contact, capped, fx, fy, ti, tj, fn, ov, ftx, fty, sx, sy = out
        assert contact
        kinds[bool(capped)] += 1
        scale = 1e-12 * (1.0 + abs(fn_ref))
        np.testing.assert_allclose([fx, fy], f_ref, rtol=0, atol=scale)
        np.testing.assert_allclose([-ti, -tj], [ti_ref, tj_ref], rtol=0, atol=scale)
        assert fn == pytest.approx(fn_ref, rel=1e-12)
        assert math.hypot(ftx, fty) == pytest.approx(ft_ref, rel=1e-12, abs=1e-15)
        assert ov == pytest.approx(ri + rj - math.hypot(*d), rel=1e-12)
        if kt > 0.0:
            np.testing.assert_allclose([sx, sy], s_ref, rtol=0, atol=1e-12)
        else:
            assert sx == 0.0 and sy == 0.0
        # without the cap: the trial force, capped exactly where the Coulomb limit is passed
        trial_out = C.pair_force(d[0], d[1], dv[0], dv[1], wi * DT, wj * DT, ri, rj, mbar,
                                 spring[0], spring[1], law, kt > 0.0, True, 1.0, False)
        assert trial_out[1] == capped
        ft_trial = math.hypot(trial_out[8], trial_out[9])
        assert (ft_trial > mu * abs(fn)) == capped
        if capped:
            assert ft_trial > math.hypot(ftx, fty)
    assert kinds[True] > 5 and kinds[False] > 5  # both sliding and sticking pairs were seen


def test_pair_force_reports_a_gap_as_no_contact():
    par = np.zeros(K.NPAR)
    C.pack_law(par, kn=KN_DEFAULT, kt=0.0, gamma_n=1.0, mu=0.5, dt=DT)
    out = C.pair_force(1.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.5, 0.0, 0.0, C.law(par),
                       False, True, 1.0, True)
    assert not out[0] and out[7] < 0.0
