"""The least-friction prior on the wall contacts the photo does not show
(``solve_packing(..., hidden_friction=)``, :mod:`forcetopo.photo.solve.wall_friction`).

Known truth: the hidden fraction of a contact's neighbourhood behind a band of NaN (a box's
frame) against an independent count on a fine sub-pixel grid; and a vertical column of three
disks in a box, rendered by ``forcetopo.photo.render`` with nothing hidden, where the prior
must leave the solve exactly as it is."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.from_photo import SolveOptions
from forcetopo.photo.solve.packing_fit import contact_list, solve_packing
from forcetopo.photo.solve.wall_friction import HIDDEN_REACH, friction_rows, hidden_fraction
from photo_cases import FSIGMA, M_PER_PX

R_PX = 30.0
MASK = 0.9


def _fine_fraction(center, r, angle, band_col):
    """Independent reference: on a grid of 0.05 px, the share of the points within
    ``HIDDEN_REACH r`` of the contact point and ``MASK r`` of the centre whose column is
    beyond ``band_col``."""
    py, px = center[0] + r * math.sin(angle), center[1] + r * math.cos(angle)
    g = np.arange(-HIDDEN_REACH * r, HIDDEN_REACH * r, 0.05)
    yy, xx = np.meshgrid(py + g, px + g, indexing="ij")
    near = (((yy - py) ** 2 + (xx - px) ** 2 <= (HIDDEN_REACH * r) ** 2)
            & ((yy - center[0]) ** 2 + (xx - center[1]) ** 2 <= (MASK * r) ** 2))
    return float(np.mean(xx[near] >= band_col - 0.5))   # pixel c covers [c - 0.5, c + 0.5)


def test_hidden_fraction_counts_the_pixels_behind_a_frame():
    centers = np.array([[60.0, 50.0], [60.0, 110.0]])
    radii = np.full(2, R_PX)
    # disk 1 touches a right wall at column 140; disk 0 a left wall at column 20
    contacts = contact_list(centers, radii, pairs=[(0, 1)],
                            boundary=[(0, math.pi), (1, 0.0)])
    image = np.full((120, 150), 0.5)
    assert np.array_equal(hidden_fraction(image, centers, radii, contacts, mask=MASK),
                          np.zeros(contacts.m))
    wall = np.flatnonzero(contacts.j < 0)
    right = wall[np.argmax(np.cos(contacts.angle[wall]))]
    for band in (128, 132, 134):            # a frame over the right rim, ever narrower
        shown = image.copy()
        shown[:, band:] = np.nan
        h = hidden_fraction(shown, centers, radii, contacts, mask=MASK)
        assert h[right] == pytest.approx(_fine_fraction(centers[1], R_PX, 0.0, band),
                                         abs=0.06)
        assert np.all(h[np.arange(contacts.m) != right] == 0.0)   # the pair and left wall
    # beyond the photo counts as hidden: the photo cropped at the same band
    h = hidden_fraction(image[:, :128], centers, radii, contacts, mask=MASK)
    assert h[right] == pytest.approx(_fine_fraction(centers[1], R_PX, 0.0, 128), abs=0.06)
    assert h[right] > 0.9


def test_friction_rows_act_on_the_hidden_tangential_forces_alone():
    hidden = np.array([0.0, 0.5, 0.0, 1.0])
    rows = friction_rows(hidden, 4, 2.0).toarray()
    x = np.arange(8.0) + 1.0                      # fn 1..4, ft 5..8
    assert np.allclose(rows @ x, [2.0 * 0.5 * 6.0, 2.0 * 1.0 * 8.0])
    assert friction_rows(hidden, 4, 0.0).shape == (0, 8)


def _column():
    """Three disks one above the other between a top and a bottom wall, each touching a
    left and a right wall too; the vertical load ``P`` goes down the column, each side wall
    presses each disk with ``Q``, frictionless."""
    centers = np.array([[10 + R_PX + 2 * R_PX * k, 10 + R_PX] for k in range(3)])
    radii = np.full(3, R_PX)
    boundary = [(0, -math.pi / 2), (2, math.pi / 2)]
    boundary += [(k, a) for k in range(3) for a in (0.0, math.pi)]
    return centers, radii, contact_list(centers, radii, pairs=[(0, 1), (1, 2)],
                                        boundary=boundary)


def _render(hide_right):
    centers, radii, contacts = _column()
    unit = FSIGMA * R_PX * M_PER_PX
    side = (contacts.j < 0) & (np.abs(np.sin(contacts.angle)) < 0.5)
    fn = np.where(side, 0.3 * unit, 0.7 * unit)
    ft = np.zeros(contacts.m)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=10)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, noise=0.02),
                         seed=2).image
    if hide_right:   # a frame over the outer 0.45 r of the right rims
        image = image.copy()
        image[:, int(round(centers[0, 1] + 0.55 * R_PX)):] = np.nan
    return image, centers, radii, contacts, fn, ft


def test_the_prior_leaves_a_photo_that_shows_its_walls_as_it_is():
    image, centers, radii, contacts, fn, ft = _render(hide_right=False)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=0.0)
    without = solve_packing(image, centers, radii, contacts, **kw)
    with_prior = solve_packing(image, centers, radii, contacts, hidden_friction=10.0, **kw)
    assert np.array_equal(without.fn, with_prior.fn)
    assert np.array_equal(without.ft, with_prior.ft)
    assert np.max(np.hypot(without.fn - fn, without.ft - ft)) < 0.02 * fn.mean()


@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_bad_hidden_friction_is_one_line_input_error(value):
    centers, radii, contacts = _column()
    with pytest.raises(InputError, match="hidden_friction"):
        solve_packing(np.zeros((200, 80)), centers, radii, contacts, fsigma=FSIGMA,
                      m_per_px=M_PER_PX, hidden_friction=value)
    with pytest.raises(InputError, match="hidden_friction"):
        SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, hidden_friction=value)


@pytest.mark.slow
def test_the_prior_recovers_a_smooth_walled_box_under_a_blur_model_error():
    """A random packing of 40 disks in a box whose walls carry no friction (the prior's
    assumption), the outer 0.45 r of every wall disk hidden, rendered at blur 1.5 px and
    solved with 0.75 px (``benchmarks/packing_balance.py``, seed 3, where the solve without
    the prior leaves a tail of wrong contacts)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "packing_balance.py"
    spec = importlib.util.spec_from_file_location("packing_balance_bench", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    rows, _ = bench.case(3, 1.0, 0.0, {"none": (1.0, False, 0.0), "prior": (1.0, False, 3.0)},
                         blur=1.5, solve_blur=0.75, hide=0.45, every_wall=True,
                         smooth_walls=True)
    p90 = {name: r[1] for name, r in rows.items()}
    walls = {name: max(r[2], r[3]) for name, r in rows.items()}
    assert p90["prior"] < 0.05 and p90["prior"] < 0.5 * p90["none"]
    assert walls["prior"] < 0.02
