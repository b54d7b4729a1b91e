"""The disks' outlines seen off-axis (``forcetopo.photo.solve.parallax`` through
``edge_centres(..., parallax=True)``). Known truth: renders of loaded disks with pores between
them whose front and back faces are shifted by a known parallax (constant, or growing from
the photo's centre as under perspective), the side wall between the faces a dark crescent,
the fringes those of the mid-plane; the centres given 1-3 px off and the radii rounded to the
pixel. The two-face fit must find the parallax and bring the mid-plane centres back closer
than the one-circle fit does; without parallax it must reduce to the one-circle fit."""

import math

import numpy as np
import pytest
from scipy import ndimage as ndi

from forcetopo import InputError
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.edge_centres import edge_centres
from photo_cases import FSIGMA, M_PER_PX, pores_packing


def _packing(seed, n=16, r=30.0):
    """:func:`photo_cases.pores_packing` with a 24 px margin: ``(centres, radii, contacts)``
    [pixels]."""
    return pores_packing(seed, n, r, margin=24.0)[:3]


def _side_walls(shape, centers, radii, shift, ss=4):
    """Pixel fraction inside one face's circle (``centre ± shift/2``) but not the other's."""
    cover = np.zeros(shape)
    f = (np.arange(ss) + 0.5) / ss - 0.5
    for (cr, cc), r, (sr, sc) in zip(centers, radii, shift):
        m = int(math.ceil(r + math.hypot(sr, sc))) + 2
        r0, r1 = max(int(cr) - m, 0), min(int(cr) + m + 1, shape[0])
        c0, c1 = max(int(cc) - m, 0), min(int(cc) + m + 1, shape[1])
        yy = np.arange(r0, r1)[:, None, None, None] + f[None, None, :, None]
        xx = np.arange(c0, c1)[None, :, None, None] + f[None, None, None, :]
        a = (yy - cr - sr / 2) ** 2 + (xx - cc - sc / 2) ** 2 <= r * r
        b = (yy - cr + sr / 2) ** 2 + (xx - cc + sc / 2) ** 2 <= r * r
        cover[r0:r1, c0:c1] = np.maximum(cover[r0:r1, c0:c1], np.mean(a ^ b, axis=(2, 3)))
    return cover


def _case(seed, shift_of):
    """A render with the faces shifted by ``shift_of(centres)`` [pixels], the given centres
    and radii: ``(image, true centres, true shifts, given centres, given radii)``."""
    centers, radii, contacts = _packing(seed)
    rng = np.random.default_rng(seed)
    unit = FSIGMA * float(np.mean(radii)) * M_PER_PX
    fn = rng.uniform(0.5, 1.5, contacts.m) * unit
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, np.zeros(contacts.m), contacts.angle), margin=12)
    optics = Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", gain=0.6, offset=0.15,
                    background=0.9, blur=0.7, noise=0.0)
    image = render_photo(scene, optics, seed=seed).image
    shift = shift_of(centers)
    wall = ndi.gaussian_filter(_side_walls(image.shape, centers, radii, shift), 0.7)
    image = image * (1 - wall) + 0.35 * wall + rng.normal(0, 0.02, image.shape)
    image = np.rint(np.clip(image, 0, 1) * 255) / 255
    angle = rng.uniform(0, 2 * math.pi, radii.size)
    off = rng.uniform(1.0, 3.0, radii.size)
    given = centers + np.column_stack([off * np.sin(angle), off * np.cos(angle)])
    return image, centers, shift, given, np.rint(radii)


def _constant(size, deg):
    a = math.radians(deg)
    return lambda c: np.tile([size * math.sin(a), size * math.cos(a)], (len(c), 1))


def _perspective(size):
    def field(c):
        away = c - c.mean(axis=0)
        return size * away / float(np.max(np.hypot(*away.T)))
    return field


@pytest.mark.parametrize("seed,shift_of", [(1, _constant(3.0, 30.0)),
                                           (2, _constant(2.5, -100.0)),
                                           (3, _perspective(4.0))])
def test_mid_plane_centres_and_the_parallax_come_back(seed, shift_of):
    image, true, shift, given, radii = _case(seed, shift_of)
    two = edge_centres(image, given, radii, field="light", parallax=True)
    one = edge_centres(image, given, radii, field="light")
    err_two = np.hypot(*(two.centers - true).T)
    err_one = np.hypot(*(one.centers - true).T)
    assert two.moved.mean() > 0.8, two.moved
    assert np.median(err_two) < 0.4, err_two
    assert np.median(err_two) < 0.7 * np.median(err_one), (err_two, err_one)
    # the field at the disks, up to its sign (the outline does not tell front from back)
    fit = two.parallax.shift
    dev = np.minimum(np.hypot(*(fit - shift).T), np.hypot(*(fit + shift).T))
    assert np.median(dev) < 0.3 * np.median(np.hypot(*shift.T)) + 0.3, (fit, shift)


def test_without_parallax_it_is_the_one_circle_fit():
    image, true, shift, given, radii = _case(4, _constant(0.0, 0.0))
    two = edge_centres(image, given, radii, field="light", parallax=True)
    one = edge_centres(image, given, radii, field="light")
    assert np.all(two.parallax.coef == 0), two.parallax.coef
    np.testing.assert_array_equal(two.centers, one.centers)
    assert np.median(np.hypot(*(two.centers - true).T)) < 0.5


def test_face_centres_differ_by_the_shift():
    image, true, shift, given, radii = _case(1, _constant(3.0, 30.0))
    two = edge_centres(image, given, radii, field="light", parallax=True, face="front")
    p = two.parallax
    np.testing.assert_allclose(p.face_centres("front") - p.face_centres("back"), p.shift)
    np.testing.assert_allclose(two.centers[two.moved], p.face_centres("front")[two.moved])


def test_bad_face_is_refused():
    with pytest.raises(InputError, match="face="):
        edge_centres(np.zeros((20, 20)), np.array([[10.0, 10.0]]), np.array([5.0]),
                     parallax=True, face="side")


def test_solve_photo_records_the_two_face_fit(tmp_path):
    """``SolveOptions(edge_centers=True, edge_faces="mid")`` on a light-field photo of a row
    of three disks drawn without parallax: the two-face fit runs, records its field (none
    kept) and leaves the one-circle centres; a bad ``edge_faces`` is refused."""
    from forcetopo import SolveOptions, solve_photo
    from photo_cases import light_row_photo, write_camera_photo

    centers, radii, contacts, fn, photo, rng = light_row_photo(7)
    given = centers + rng.uniform(-2.0, 2.0, centers.shape)
    path, contacts_csv = write_camera_photo(tmp_path, "row.png", photo, contacts)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(given, radii),
              contacts=str(contacts_csv), walls="none", blur=0.0, fit_gain=True,
              fit_background=False, contact_width=0.0, refine_centers=False,
              edge_centers=True)
    two = solve_photo(str(path), SolveOptions(edge_faces="mid", **kw))
    edges = two.solution.params["edge_centres"]
    assert edges["parallax"]["shift_px_max"] == 0.0, edges
    assert np.all(np.hypot(*(two.centers - centers).T) < 0.6)
    with pytest.raises(InputError, match="edge_faces="):
        SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, edge_faces="side")


def test_fit_parallax_with_no_disks_and_mismatched_inputs():
    """No disks: no parallax and empty arrays (no traceback); rims, centres and radii of
    different lengths: one InputError line."""
    from forcetopo import fit_parallax

    fit = fit_parallax([], np.zeros((0, 2)), np.zeros(0))
    assert fit.centers.shape == (0, 2) and fit.shift.shape == (0, 2)
    assert fit.used.shape == (0,) and np.all(fit.coef == 0)
    rim = (np.zeros(30), np.zeros(30))
    with pytest.raises(InputError, match="one rim"):
        fit_parallax([rim], np.zeros((2, 2)), np.ones(2))
    with pytest.raises(InputError, match="one rim"):
        fit_parallax([rim, rim], np.zeros((2, 2)), np.ones(3))
