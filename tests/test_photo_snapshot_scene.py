"""forcetopo.photo.render.from_snapshot: run lengths to pixels, model forces to newtons, the signs of
stored tangential magnitudes recovered from balance."""

import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.io import read_snapshot
from forcetopo.photo.render.scene import ContactForces, Scene, contact_angles
from forcetopo.photo.render.from_snapshot import (
    _balanced_signs,
    auto_force_unit,
    balance_forces,
    disk_imbalance,
    snapshot_scene,
)

RUN = Path(__file__).parent / "data" / "run-v1.0.h5"


def balanced_network(seed):
    """Three disks in a row, touching, each with three boundary contacts; forces from the null
    space of the equilibrium equations with every fn >= 0.2 (a linear programme)."""
    from scipy.linalg import null_space
    from scipy.optimize import linprog

    rng = np.random.default_rng(seed)
    centers = np.array([[50.0, 30.0], [50.0, 60.0], [50.0, 90.0]]) + rng.normal(0, 0.5, (3, 2))
    radii = np.hypot(*(centers[1] - centers[0])) / 2 * np.ones(3)
    i = [0, 1]
    j = [1, 2]
    angle = [np.nan, np.nan]
    for d in range(3):
        for a in rng.uniform(-math.pi, math.pi, 3):
            i.append(d)
            j.append(-1)
            angle.append(a)
    m = len(i)
    probe = ContactForces.from_arrays(i, j, np.ones(m), np.zeros(m), angle)
    ang = contact_angles(centers, probe)
    a = np.zeros((9, 2 * m))
    for k in range(m):
        n, t = np.array([math.cos(ang[k]), math.sin(ang[k])]), np.array([-math.sin(ang[k]),
                                                                       math.cos(ang[k])])
        for disk, sign in ((i[k], 1.0), (j[k], -1.0)):
            if disk < 0:
                continue
            a[3 * disk:3 * disk + 2, k] += sign * -n
            a[3 * disk:3 * disk + 2, m + k] += sign * t
            a[3 * disk + 2, m + k] += 1.0  # torque / R: same sign on both disks
    null = null_space(a)
    # maximise s subject to fn >= s, |coefficients| <= 1
    c = np.zeros(null.shape[1] + 1)
    c[-1] = -1.0
    a_ub = np.hstack([-null[:m], np.ones((m, 1))])
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(m), bounds=[(-1, 1)] * null.shape[1] + [(0, 1)])
    f = null @ (res.x[:-1] + 0.05 * rng.normal(size=null.shape[1]))
    fn, ft = f[:m], f[m:]
    assert fn.min() > 0
    return Scene.build(centers, radii, ContactForces.from_arrays(i, j, fn, ft, angle))


def _with_ft(scene, ft):
    c = scene.contacts
    return Scene.build(scene.centers, scene.radii,
                       ContactForces.from_arrays(c.i, c.j, c.fn, ft, c.angle))


def test_signs_of_tangential_magnitudes_are_recovered_from_balance():
    """The search ends in a local minimum: on 20 random balanced networks it finds the true
    signs (exact balance) at least 18 times, and never ends worse than its start."""
    exact = 0
    for seed in range(20):
        scene = balanced_network(seed)
        truth = scene.contacts.ft
        assert np.nanmax(disk_imbalance(scene)) < 1e-9
        signed = _balanced_signs(scene, np.abs(truth))
        after = disk_imbalance(_with_ft(scene, signed))
        before = disk_imbalance(_with_ft(scene, np.abs(truth)))
        assert np.nansum(after ** 2) <= np.nansum(before ** 2)
        if np.nanmax(after) < 1e-9:
            np.testing.assert_allclose(signed, truth, atol=1e-12)
            exact += 1
    assert exact >= 18


def test_all_positive_signs_are_not_balanced():
    """The check above can fail: the start of the search is not a solution."""
    scene = balanced_network(1)
    assert np.nanmax(disk_imbalance(_with_ft(scene, np.abs(scene.contacts.ft)))) > 1e-3


def test_lengths_and_forces_map_to_pixels_and_newtons():
    snap = read_snapshot(RUN, -1)
    mapped = snapshot_scene(snap, force_unit=2.0, px_per_diameter=50.0, diameter_m=0.02,
                            margin=3.0, tangential="none")
    assert mapped.m_per_px == pytest.approx(0.02 / 50.0)
    scene = mapped.scene
    np.testing.assert_allclose(scene.radii, snap.radii * 50.0)
    # y up in the run, down in the image; x along columns
    d_rows = scene.centers[:, 0] - scene.centers[0, 0]
    d_cols = scene.centers[:, 1] - scene.centers[0, 1]
    np.testing.assert_allclose(d_rows, -(snap.positions[:, 1] - snap.positions[0, 1]) * 50.0)
    np.testing.assert_allclose(d_cols, (snap.positions[:, 0] - snap.positions[0, 0]) * 50.0)
    assert scene.centers[:, 1].min() - scene.radii[scene.centers[:, 1].argmin()] == \
        pytest.approx(3.0)
    np.testing.assert_allclose(scene.contacts.fn, np.maximum(snap.contact_normal_force, 0) * 2.0)
    assert not scene.contacts.ft.any()
    wall = snap.contacts[:, 1] < 0
    np.testing.assert_array_equal(scene.contacts.j[wall], -1)


def test_wall_contacts_face_their_walls():
    snap = read_snapshot(RUN, -1)
    for wall, angle in ((-1, math.pi), (-2, 0.0), (-3, math.pi / 2), (-4, -math.pi / 2)):
        snap.contacts = np.array([[0, wall]])
        snap.contact_normal_force = np.array([1.0])
        snap.contact_tangential_force = np.array([0.0])
        mapped = snapshot_scene(snap, force_unit=1.0)
        assert mapped.scene.contacts.angle[0] == pytest.approx(angle)


def test_auto_force_unit_sets_the_centre_fringe_order():
    snap = read_snapshot(RUN, -1)
    unit = auto_force_unit([snap], diameter_m=0.01, fsigma=140.0, mean_order=2.0)
    mean = snap.contact_normal_force[snap.contact_normal_force > 0].mean()
    assert 8 * mean * unit / (math.pi * 0.01 * 140.0) == pytest.approx(2.0)


def test_bad_mapping_is_an_input_error():
    snap = read_snapshot(RUN, -1)
    with pytest.raises(InputError, match="px_per_diameter"):
        snapshot_scene(snap, force_unit=1.0, px_per_diameter=0.0)
    with pytest.raises(InputError, match="tangential"):
        snapshot_scene(snap, force_unit=1.0, tangential="random")


def test_balance_forces_is_exact_and_keeps_balanced_forces():
    scene = balanced_network(2)
    same, info = balance_forces(scene)
    assert info["converged"] and info["change"] < 1e-10
    np.testing.assert_allclose(same.fn, scene.contacts.fn, atol=1e-10)
    rng = np.random.default_rng(0)
    c = scene.contacts
    noisy = Scene.build(scene.centers, scene.radii, ContactForces.from_arrays(
        c.i, c.j, c.fn * rng.uniform(0.5, 1.5, len(c)), c.ft + rng.normal(0, 0.2, len(c)),
        c.angle))
    assert np.nanmax(disk_imbalance(noisy)) > 0.01
    fixed, info = balance_forces(noisy)
    assert info["converged"] and 0 < info["change"] < 1
    assert fixed.fn.min() >= 0
    balanced = Scene.build(scene.centers, scene.radii, fixed)
    assert np.nanmax(disk_imbalance(balanced)) < 1e-9


def test_snapshot_with_balance_is_balanced():
    """The tiny run's triangle: disks 1 and 2 have two non-collinear contacts each, so with
    fn >= 0 the only balanced forces are zero."""
    snap = read_snapshot(RUN, -1)
    mapped = snapshot_scene(snap, force_unit=1.0, balance=True)
    assert mapped.balance_change == pytest.approx(1.0)
    np.testing.assert_allclose(mapped.scene.contacts.fn, 0.0, atol=1e-12)
    np.testing.assert_allclose(mapped.scene.contacts.ft, 0.0, atol=1e-12)


@pytest.mark.parametrize("rows", ["rigid", "affine"])
def test_wall_disk_centres_are_where_the_engine_puts_them(rows):
    from forcetopo.simulate import Engine
    from forcetopo.photo.render.from_snapshot import wall_disk_centres

    walls = np.array([-0.5, 6.3, -0.5, 5.7])
    pos = np.array([[1.0, 1.0], [3.0, 2.0], [4.5, 4.0]])
    engine = Engine(pos, np.full(3, 0.5), kn=50.0, kt=0.0, e_n=0.5, mu=0.5, dt=0.02,
                    walls=walls, wall_speed=0.01, wall_rows=rows)
    engine.run(200)
    got = np.concatenate(wall_disk_centres(walls, engine.wall_positions, rows))
    np.testing.assert_allclose(got, engine.wall_disks(), atol=1e-12)


def test_wall_contacts_point_at_their_wall_disks():
    """A disk resting on two bottom-wall disks: its two wall contacts point at them, the larger
    force at the nearer one."""
    snap = read_snapshot(RUN, -1)
    walls0 = np.array([-0.5, 9.5, -0.5, 9.5])  # bottom row: disks at x = -1.5, -0.5, ..., 10.5
    snap.wall_positions = walls0.copy()
    snap.positions = np.array([[3.1, 0.32], [6.0, 5.0], [7.0, 5.0]])
    snap.radii = np.array([0.5, 0.5, 0.5])
    snap.contacts = np.array([[0, -3], [0, -3]])
    snap.contact_normal_force = np.array([0.5, 1.0])
    snap.contact_tangential_force = np.zeros(2)
    mapped = snapshot_scene(snap, force_unit=1.0, initial_walls=walls0, wall_rows="rigid")
    # bottom-row disks at x = 2.5 and 3.5 on y = -0.5 (image y is down): the nearer, 3.5,
    # gets the larger force (contact 1)
    got = mapped.scene.contacts.angle
    np.testing.assert_allclose(got, [math.atan2(0.82, -0.6), math.atan2(0.82, 0.4)])
    fallback = snapshot_scene(snap, force_unit=1.0)
    np.testing.assert_allclose(fallback.scene.contacts.angle, math.pi / 2)
