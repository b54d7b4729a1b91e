"""forcetopo.photo.render.stress: closed forms of the diametrally loaded disk, an independent per-point
implementation, rim tractions of balanced loads, and PeGS's stored synthetic images (skipped
when ``../shared/data/photoelastic`` is absent)."""

import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.render.stress import (
    DEFAULT_CORE,
    disk_stress,
    fringe_intensity,
    principal_difference,
    stress_basis,
    stress_difference,
)
from reference.photo_stress_naive import disk_stress_naive

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
GSQ_SOLVED = sorted(DATA.glob("Gsq_Method/*/*_solved.mat"))

R = 0.005  # m
DIAMETRAL = [math.pi / 2, -math.pi / 2]  # contacts at the bottom (y down) and the top


def balanced_loads(rng, k, radius=R):
    """Random forces at k random contacts with zero net force and torque (null space of the
    balance matrix)."""
    angles = np.sort(rng.uniform(0, 2 * math.pi, k))
    c, s = np.cos(angles), np.sin(angles)
    a = np.zeros((3, 2 * k))
    a[0, :k], a[1, :k] = -c, -s          # fn part of -fn n + ft t
    a[0, k:], a[1, k:] = -s, c           # ft part
    a[2, k:] = radius                    # torque: only ft has a moment arm
    null = np.linalg.svd(a)[2][3:].T
    v = null @ rng.normal(size=null.shape[1])
    return angles, v[:k], v[k:]


# --- closed forms: a disk under two opposite point loads P -------------------------------


def loaded_diameter_difference(y, p, radius=R):
    """sigma_1 - sigma_2 on the loaded diameter: 2P/pi (1/(R - y) + 1/(R + y))."""
    return 4 * p * radius / (math.pi * (radius ** 2 - y ** 2))


def test_diametral_order_along_loaded_diameter():
    p = 2.5
    y = np.linspace(-0.95, 0.95, 41) * R
    got = stress_difference(np.zeros_like(y), y, R, DIAMETRAL, p, 0.0)
    np.testing.assert_allclose(got, loaded_diameter_difference(y, p), rtol=1e-12)
    # at the centre: 8 P / (pi D)
    np.testing.assert_allclose(got[20], 8 * p / (math.pi * 2 * R), rtol=1e-12)


def test_diametral_difference_along_unloaded_diameter():
    p = 1.3
    x = np.linspace(-0.95, 0.95, 41) * R
    got = stress_difference(x, np.zeros_like(x), R, DIAMETRAL, p, 0.0)
    want = 4 * p * R * (R ** 2 - x ** 2) / (math.pi * (R ** 2 + x ** 2) ** 2)
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_diametral_stress_components_match_the_exact_solution_up_to_isotropic_term():
    p = 1.0
    y = np.linspace(-0.9, 0.9, 19) * R
    sxx, syy, sxy = disk_stress(np.zeros_like(y), y, R, DIAMETRAL, p, 0.0)
    iso = 2 * p / (2 * math.pi * R)  # sum fn / (2 pi R)
    # exact (Timoshenko): sigma_x = 2P/(pi D), sigma_y = -2P/(pi D) (2D/(D-2y) + 2D/(D+2y) - 1)
    d = 2 * R
    np.testing.assert_allclose(sxx + iso, 2 * p / (math.pi * d), rtol=1e-12)
    want_y = -2 * p / (math.pi * d) * (2 * d / (d - 2 * y) + 2 * d / (d + 2 * y) - 1)
    np.testing.assert_allclose(syy + iso, want_y, rtol=1e-12)
    np.testing.assert_allclose(sxy, 0.0, atol=1e-9 * p / R)


@pytest.mark.parametrize("p", [0.4, 1.7, 3.3])
def test_dark_fringes_along_loaded_diameter_sit_at_integer_orders(p):
    """Dark-field zeros on the loaded diameter, |y| <= 0.8 R: one at each integer order m
    between the centre order N0 = 4P/(pi R fs) and N(0.8 R), at y_m = sqrt(R^2 - 4PR/(pi m fs)),
    on both sides of the centre."""
    fs = 200.0
    y = np.linspace(0, 0.8, 400_001) * R
    intensity = fringe_intensity(stress_difference(np.zeros_like(y), y, R, DIAMETRAL, p, 0.0), fs)
    interior = intensity[1:-1]
    minima = np.flatnonzero((interior < intensity[:-2]) & (interior <= intensity[2:])) + 1
    minima = minima[intensity[minima] < 1e-6]
    n0 = loaded_diameter_difference(0.0, p) / fs
    n_end = loaded_diameter_difference(0.8 * R, p) / fs
    orders = np.arange(math.floor(n0) + 1, math.floor(n_end) + 1)
    assert len(minima) == len(orders) == math.floor(n_end) - math.floor(n0)
    want = np.sqrt(R ** 2 - 4 * p * R / (math.pi * orders * fs))
    np.testing.assert_allclose(y[minima], want, atol=2e-6 * R)


def test_fringes_through_the_centre_against_the_load():
    """Ramping P from 0, a dark fringe passes the centre each time N0 = 8P/(pi D fs) crosses an
    integer: floor(N0(P)) of them (the classic calibration of fs)."""
    fs, d = 150.0, 2 * R
    loads = np.linspace(0, 6.0, 600_001)
    centre = np.array([stress_difference(0.0, 0.0, R, DIAMETRAL, 1.0, 0.0)]).item() * loads
    intensity = fringe_intensity(centre, fs)
    zeros = np.flatnonzero((intensity[1:-1] < intensity[:-2]) & (intensity[1:-1] <= intensity[2:]))
    assert len(zeros) == math.floor(8 * loads[-1] / (math.pi * d * fs))
    np.testing.assert_allclose(loads[zeros + 1], (np.arange(len(zeros)) + 1) * math.pi * d * fs / 8,
                               atol=2 * (loads[1] - loads[0]))


def test_light_field_is_the_complement():
    delta = np.linspace(0, 1000, 101)
    np.testing.assert_allclose(fringe_intensity(delta, 140.0, "dark")
                               + fringe_intensity(delta, 140.0, "light"), 1.0)
    rgb = fringe_intensity(delta[:, None], np.array([120.0, 140.0, 170.0]))
    assert rgb.shape == (101, 3)
    np.testing.assert_allclose(rgb[:, 1], fringe_intensity(delta, 140.0))


# --- general loads ---------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_matches_independent_per_point_implementation(seed):
    rng = np.random.default_rng(seed)
    k = int(rng.integers(1, 7))
    angles = rng.uniform(-math.pi, math.pi, k)
    fn, ft = rng.uniform(0, 3, k), rng.normal(0, 1, k)
    rad, th = R * np.sqrt(rng.uniform(0, 0.98, 300)), rng.uniform(0, 2 * math.pi, 300)
    x, y = rad * np.cos(th), rad * np.sin(th)
    got = np.array(disk_stress(x, y, R, angles, fn, ft))
    want = disk_stress_naive(x, y, R, angles, fn, ft)
    np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-10 * np.abs(want).max())


@pytest.mark.parametrize("seed", range(5))
def test_balanced_loads_leave_uniform_normal_rim_traction(seed):
    """On the rim (away from the contacts) the Flamant sum of balanced loads leaves no shear
    traction and a uniform normal traction -sum(fn)/(2 pi R): an isotropic stress, which the
    exact solution cancels and which does not change sigma_1 - sigma_2."""
    rng = np.random.default_rng(seed)
    angles, fn, ft = balanced_loads(rng, int(rng.integers(2, 7)))
    theta = np.linspace(0, 2 * math.pi, 2000, endpoint=False)
    gap = np.abs(np.angle(np.exp(1j * (theta[:, None] - angles[None, :])))).min(axis=1)
    theta = theta[gap > 0.03]
    m = np.stack([np.cos(theta), np.sin(theta)])
    sxx, syy, sxy = disk_stress(R * m[0], R * m[1], R, angles, fn, ft)
    tx, ty = sxx * m[0] + sxy * m[1], sxy * m[0] + syy * m[1]
    normal, shear = tx * m[0] + ty * m[1], -tx * m[1] + ty * m[0]
    scale = np.abs(np.concatenate([fn, ft])).max() / R
    np.testing.assert_allclose(normal, -fn.sum() / (2 * math.pi * R), atol=1e-10 * scale)
    np.testing.assert_allclose(shear, 0.0, atol=1e-10 * scale)


def test_unbalanced_load_leaves_nonuniform_rim_traction():
    """The check above can fail: a single load is not balanced and its rim traction varies."""
    theta = np.linspace(0.5, 2 * math.pi - 0.5, 200)
    m = np.stack([np.cos(theta), np.sin(theta)])
    sxx, syy, sxy = disk_stress(R * m[0], R * m[1], R, [0.0], [1.0], [0.0])
    normal = (sxx * m[0] + sxy * m[1]) * m[0] + (sxy * m[0] + syy * m[1]) * m[1]
    assert np.ptp(normal) > 0.01 / R


def test_difference_is_rotation_covariant():
    rng = np.random.default_rng(3)
    angles, fn, ft = balanced_loads(rng, 4)
    x, y = rng.uniform(-0.6, 0.6, (2, 50)) * R
    phi = 0.7
    xr, yr = math.cos(phi) * x - math.sin(phi) * y, math.sin(phi) * x + math.cos(phi) * y
    np.testing.assert_allclose(stress_difference(xr, yr, R, angles + phi, fn, ft),
                               stress_difference(x, y, R, angles, fn, ft), rtol=1e-10)


def test_basis_is_linear_in_the_forces():
    rng = np.random.default_rng(4)
    angles, fn, ft = balanced_loads(rng, 5)
    x, y = rng.uniform(-0.6, 0.6, (2, 80)) * R
    basis = stress_basis(x, y, R, angles)
    assert basis.shape == (5, 2, 3, 80)
    combined = np.einsum("kjcm,kj->cm", basis, np.column_stack([fn, ft]))
    np.testing.assert_allclose(combined, np.array(disk_stress(x, y, R, angles, fn, ft)),
                               rtol=1e-9, atol=1e-9 * np.abs(combined).max())


def test_contact_point_is_finite_and_capped_by_the_core():
    f = 2.0
    sxx, syy, sxy = disk_stress([0.0, 0.0], [R, R * (1 - 1e-9)], R, [math.pi / 2], f, 0.0)
    assert np.isfinite([sxx, syy, sxy]).all()
    # at the contact point: the inward-normal direction, magnitude 2 f / (pi core R)
    cap = 2 * f / (math.pi * DEFAULT_CORE * R)
    np.testing.assert_allclose(principal_difference(sxx, syy, sxy), [cap, cap], rtol=1e-12)
    coarse = disk_stress(0.0, R * (1 - 1e-3), R, [math.pi / 2], f, 0.0, core=1e-2)
    np.testing.assert_allclose(principal_difference(*coarse), 2 * f / (math.pi * 1e-2 * R))


def test_shapes_and_no_contacts():
    x = np.zeros((3, 4))
    sxx, syy, sxy = disk_stress(x, x, R, [], [], [])
    assert sxx.shape == (3, 4) and not sxx.any() and not syy.any() and not sxy.any()
    assert stress_difference(0.0, 0.001, R, [0.0], 1.0, 0.0).shape == ()


@pytest.mark.parametrize("kwargs, match", [
    (dict(radius=-1.0), "radius"),
    (dict(angles=[0.0, 1.0], fn=[1.0, 2.0, 3.0]), "one value per contact"),
    (dict(fn=[np.nan]), "fn must be finite"),
    (dict(core=0.0), "core"),
])
def test_bad_input_is_an_input_error(kwargs, match):
    args = dict(x=[0.0], y=[0.0], radius=R, angles=[0.0], fn=[1.0], ft=[0.0]) | kwargs
    with pytest.raises(InputError, match=match):
        disk_stress(**args)


def test_bad_fringe_arguments():
    with pytest.raises(InputError, match="field"):
        fringe_intensity(1.0, 1.0, "grey")
    with pytest.raises(InputError, match="fsigma"):
        fringe_intensity(1.0, 0.0)


def test_legacy_term_changes_only_tangential_loads():
    rng = np.random.default_rng(5)
    x, y = rng.uniform(-0.6, 0.6, (2, 60)) * R
    angles = np.array([0.3, 2.0, 4.0])
    normal_only = dict(fn=[1.0, 2.0, 1.5], ft=[0.0, 0.0, 0.0])
    np.testing.assert_array_equal(stress_difference(x, y, R, angles, **normal_only),
                                  stress_difference(x, y, R, angles, **normal_only, legacy=True))
    tangential = dict(fn=[1.0, 2.0, 1.5], ft=[0.3, -0.2, 0.1])
    diff = (stress_difference(x, y, R, angles, **tangential, legacy=True)
            - stress_difference(x, y, R, angles, **tangential))
    assert np.abs(diff).max() > 0.01 / R


# --- PeGS's stored synthetic images ----------------------------------------------------------


def _pegs_synthetic(disk, legacy):
    """A disk image on PeGS's grid: 2r + 2 pixels spanning [-rm, rm], rows = y, columns = x."""
    px = 2 * int(disk.r) + 2
    grid = np.linspace(-disk.rm, disk.rm, px)
    y, x = np.meshgrid(grid, grid, indexing="ij")
    f = np.atleast_1d(disk.forces).astype(float)
    alpha = np.atleast_1d(disk.alphas).astype(float)
    delta = stress_difference(x, y, disk.rm, np.atleast_1d(disk.betas).astype(float),
                              f * np.cos(alpha), f * np.sin(alpha), legacy=legacy)
    image = fringe_intensity(delta, disk.fsigma)
    image[x ** 2 + y ** 2 > disk.rm ** 2] = 0.0
    return image


@pytest.mark.skipif(not GSQ_SOLVED, reason="photoelastic data not present")
@pytest.mark.parametrize("path", GSQ_SOLVED, ids=lambda p: p.parent.name)
def test_legacy_option_reproduces_pegs_stored_synthetic_images(path):
    from scipy.io import loadmat

    disks = [d for d in loadmat(path, squeeze_me=True, struct_as_record=False)["pres"]
             if d.z > 0 and np.size(d.synthImg)]
    assert len(disks) > 30
    worst_legacy, correct_corr = 0.0, []
    for disk in disks:
        stored = np.asarray(disk.synthImg, float)
        worst_legacy = max(worst_legacy, np.abs(_pegs_synthetic(disk, True) - stored).max())
        correct = _pegs_synthetic(disk, False)
        correct_corr.append(np.corrcoef(correct.ravel(), stored.ravel())[0, 1])
    assert worst_legacy < 1e-9
    # the correct physics differs where forces have a tangential part: the same forces give
    # visibly different fringes on some disks
    assert np.median(correct_corr) > 0.99
    assert min(correct_corr) < 0.8


# --- finite contact width (Hertz-like pressure over a rim arc) ---------------------------

def _spread_difference(x, y, radius, angles, fn, ft, width, points):
    basis = stress_basis(x, y, radius, angles, contact_width=width, contact_points=points)
    s = np.tensordot(np.stack([np.broadcast_to(fn, np.shape(angles)),
                               np.broadcast_to(ft, np.shape(angles))], axis=1), basis,
                     axes=([0, 1], [0, 1]))
    return principal_difference(*s)


def test_spread_contact_matches_the_hertz_half_plane_solution_on_its_axis():
    """Diametral loads P of half-width a = 0.02 R: along the axis under the top contact the
    difference is the 2D Hertz solution (McEwen) plus the far contact's Flamant field."""
    width, p = 0.02, 1.0
    a = width * R
    z = np.array([0.25, 0.5, 1.0, 2.0, 4.0]) * a
    got = _spread_difference(np.zeros_like(z), -R + z, R, DIAMETRAL, p, 0.0, width, 201)
    p0 = 2 * p / (math.pi * a)
    root = np.sqrt(a * a + z * z)
    s_z = -p0 * a / root - 2 * p / (math.pi * (2 * R - z))   # along the axis
    s_x = -p0 * ((a * a + 2 * z * z) / (a * root) - 2 * z / a)
    np.testing.assert_allclose(got, np.abs(s_x - s_z), rtol=0.02)
    # a point load differs there by far more
    point = stress_difference(np.zeros_like(z), -R + z, R, DIAMETRAL, p, 0.0)
    assert np.max(np.abs(point / np.abs(s_x - s_z) - 1)) > 0.5


@pytest.mark.parametrize("seed", [0, 1])
def test_spread_contact_converges_to_the_point_load(seed):
    rng = np.random.default_rng(seed)
    angles, fn, ft = balanced_loads(rng, 4)
    pts = rng.uniform(-0.6 * R, 0.6 * R, size=(2, 300))
    point = stress_difference(pts[0], pts[1], R, angles, fn, ft)
    errors = [np.max(np.abs(_spread_difference(pts[0], pts[1], R, angles, fn, ft, w, 9)
                            - point)) / np.max(point) for w in (0.2, 0.1, 0.05, 0.01)]
    assert errors[-1] < 3e-3
    assert all(b < a for a, b in zip(errors, errors[1:]))
    assert errors[2] < errors[1] / 3  # second order in the width


def test_zero_width_is_the_point_basis():
    rng = np.random.default_rng(3)
    angles = rng.uniform(0, 2 * math.pi, 3)
    pts = rng.uniform(-0.8 * R, 0.8 * R, size=(2, 50))
    np.testing.assert_array_equal(stress_basis(pts[0], pts[1], R, angles, contact_width=0.0),
                                  stress_basis(pts[0], pts[1], R, angles))


@pytest.mark.parametrize("width", [-0.1, 1.0, float("nan")])
def test_bad_contact_width_is_an_input_error(width):
    with pytest.raises(InputError, match="contact_width"):
        stress_basis([0.0], [0.0], R, [0.0], contact_width=width)
