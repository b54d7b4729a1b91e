"""The balance of the whole packing and the disks' weight in the joint fit
(``solve_packing(..., packing_balance=, areal_weight=)``). Known truth: a vertical column of
three disks between a top and a bottom wall, each contact below carrying the load above it
plus the weight of the disks above, rendered by ``forcetopo.photo.render`` (the render
command's forward model) and solved back."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.from_photo import SolveOptions
from forcetopo.photo.solve.packing_fit import (
    _balance_rows,
    _packing_rows,
    closed_by_boundary,
    contact_list,
    solve_packing,
)
from photo_cases import FSIGMA, M_PER_PX

R_PX = 30.0


def _column():
    """Three disks one above the other (rows grow downwards), a wall above the top one and
    one below the bottom one."""
    centers = np.array([[10 + R_PX + 2 * R_PX * k, 40.0] for k in range(3)])
    radii = np.full(3, R_PX)
    contacts = contact_list(centers, radii, pairs=[(0, 1), (1, 2)],
                            boundary=[(0, -math.pi / 2), (2, math.pi / 2)])
    return centers, radii, contacts


def _forces_on_disks(contacts, fn, ft):
    """Net force (Fx, Fy) [N] of each contact on disk ``i`` (the force is ``-fn n + ft t``,
    ``n = (cos a, sin a)`` towards the contact, ``t = (-sin a, cos a)``)."""
    a = contacts.angle
    return (-fn * np.cos(a) - ft * np.sin(a), -fn * np.sin(a) + ft * np.cos(a))


def test_packing_rows_are_the_sum_of_the_boundary_forces():
    centers, radii, contacts = _column()
    m = contacts.m
    rng = np.random.default_rng(3)
    fn, ft = rng.uniform(0.1, 1.0, m), rng.normal(0, 0.3, m)
    x = np.concatenate([fn, ft])
    weight = np.array([0.1, 0.2, 0.3])
    rows, rhs = _packing_rows(contacts, m, weight)
    fx, fy = _forces_on_disks(contacts, fn, ft)
    wall = contacts.j < 0
    assert np.allclose(rows @ x, [fx[wall].sum(), fy[wall].sum()])
    assert np.allclose(rhs, [0.0, -weight.sum()])
    # the pair forces cancel: the disks' own (Fx, Fy) rows sum to the packing's
    per_disk, per_rhs = _balance_rows(contacts, 3, m, weight)
    dense = per_disk.toarray()
    assert np.allclose(dense[0::3].sum(axis=0) @ x, rows.toarray()[0] @ x)
    assert np.allclose(dense[1::3].sum(axis=0) @ x, rows.toarray()[1] @ x)
    assert np.allclose(per_rhs[1::3], -weight) and np.allclose(per_rhs[0::3], 0.0)


def test_only_a_packing_held_from_every_side_is_closed():
    centers = np.array([[50.0, 50.0], [50.0, 110.0]])
    radii = np.full(2, 30.0)

    def closed(boundary):
        return closed_by_boundary(contact_list(centers, radii, pairs=[(0, 1)],
                                               boundary=boundary))

    up, down, left, right = -math.pi / 2, math.pi / 2, math.pi, 0.0
    assert closed([(0, left), (0, up), (1, right), (1, down)])           # a box
    assert closed([(0, up), (0, left - 0.5), (1, right + 0.5)])          # a triangle
    assert not closed([(0, left), (1, right), (1, down)])                # a U, open above
    assert not closed([(0, up), (1, down)])                              # free sideways
    assert not closed([(0, left - 0.6), (1, right + 0.6)])               # a hopper
    assert not closed([])


def _render(load, weight):
    """The column under ``load`` [N] from the top wall, each disk of ``weight`` [N]: the
    contacts carry ``load``, ``load + weight``, ``load + 2 weight`` and the bottom wall
    ``load + 3 weight``."""
    centers, radii, contacts = _column()
    fn = np.empty(contacts.m)
    for c in range(contacts.m):
        i, j = contacts.i[c], contacts.j[c]
        fn[c] = load + weight * (0 if (j < 0 and i == 0) else
                                 3 if j < 0 else max(i, j))
    ft = np.zeros(contacts.m)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=10)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, noise=0.02),
                         seed=1).image
    return image, centers, radii, contacts, fn, ft


def _walls(contacts, fn, ft):
    _, fy = _forces_on_disks(contacts, fn, ft)
    top = (contacts.j < 0) & (contacts.i == 0)
    bottom = (contacts.j < 0) & (contacts.i == 2)
    return float(fy[top].sum()), float(-fy[bottom].sum())


def test_the_disks_weight_is_carried_down_to_the_bottom_wall():
    unit = FSIGMA * R_PX * M_PER_PX
    load, weight = 0.6 * unit, 0.08 * unit      # each disk weighs 8 % of fσ R
    image, centers, radii, contacts, fn, ft = _render(load, weight)
    areal = weight / (math.pi * (R_PX * M_PER_PX) ** 2)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=0.0)
    with_weight = solve_packing(image, centers, radii, contacts, areal_weight=areal,
                                packing_balance=10.0, **kw)
    without = solve_packing(image, centers, radii, contacts, **kw)
    top, bottom = _walls(contacts, with_weight.fn, with_weight.ft)
    assert abs(top - load) < 0.03 * load
    assert abs((bottom - top) - 3 * weight) < 0.1 * 3 * weight
    err_with = float(np.max(np.hypot(with_weight.fn - fn, with_weight.ft - ft)) / fn.mean())
    err_without = float(np.max(np.hypot(without.fn - fn, without.ft - ft)) / fn.mean())
    assert err_with < 0.01
    assert err_without > 2 * err_with   # the disks' balance without their weight misleads


@pytest.mark.parametrize("name", ["packing_balance", "areal_weight"])
def test_negative_packing_balance_or_weight_is_one_line_input_error(name):
    centers, radii, contacts = _column()
    with pytest.raises(InputError, match=name):
        solve_packing(np.zeros((200, 80)), centers, radii, contacts, fsigma=FSIGMA,
                      m_per_px=M_PER_PX, **{name: -1.0})
    with pytest.raises(InputError, match=name):
        SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, **{name: float("nan")})
