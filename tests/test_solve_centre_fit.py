"""Centres refined on the fringes (``forcetopo.photo.solve.centre_fit``). Known truth: rows of
three disks between walls rendered at one to two fringe orders at their true centres, solved
from centres given 2-2.5 px off in random directions (as a circle detector leaves them): the
refined centres come back to within about a pixel of the true ones (the grid of half-pixel
offsets and the ``R²`` a move must add bound how close), the fit on them explains the photo
(``R²`` from about 0.6 to above 0.95) and its forces stay those rendered."""

import math

import numpy as np
import pytest

from forcetopo.photo.solve.centre_fit import refine_centres
from forcetopo.photo.solve.packing_fit import contact_list, model_image, solve_packing
from photo_cases import FSIGMA, M_PER_PX, R, disk_row, row_loads


def _case(load, field, squeezed, seed):
    centers, radii, contacts = disk_row(squeezed=squeezed)
    fn, ft = row_loads(contacts, load)
    shape = (100, 260)
    model = model_image(shape, centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field=field, gain=0.5, offset=0.2)
    rng = np.random.default_rng(seed)
    photo = np.where(np.isfinite(model), model, 0.9 if field == "light" else 0.05)
    photo = photo + rng.normal(0.0, 0.01, shape)
    angle = rng.uniform(0, 2 * math.pi, 3)
    off = rng.uniform(2.0, 2.5, 3)
    given = centers + np.column_stack([off * np.sin(angle), off * np.cos(angle)])
    return photo, centers, given, radii, contacts, fn


def _geometry(centers, radii, contacts):
    """The contact list of the same pairs and walls at other centres."""
    pairs = [(int(i), int(j)) for i, j in zip(contacts.i, contacts.j) if j >= 0]
    walls = [(int(i), float(a)) for i, j, a in zip(contacts.i, contacts.j, contacts.angle)
             if j < 0]
    return contact_list(centers, radii, pairs=pairs, boundary=walls)


def _force_error(sol, fn):
    """Largest normal-force error [fraction of the mean force]."""
    return float(np.max(np.abs(sol.fn - fn)) / np.mean(fn))


def _refine_and_resolve(load, field, squeezed, seed):
    photo, true, given, radii, contacts, fn = _case(load, field, squeezed, seed)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field=field, blur=0.0, fit_gain=True)
    first = solve_packing(photo, given, radii, _geometry(given, radii, contacts), **kw)
    new, second, gains = given, first, []
    for _ in range(2):  # as solve_photo's refine_centers: again from the loads refitted
        new, gain = refine_centres(photo, new, radii, second)
        second = solve_packing(photo, new, radii, _geometry(new, radii, contacts), **kw)
        gains.append(gain)
    return (np.hypot(*(given - true).T), np.hypot(*(new - true).T), gains[0],
            _force_error(first, fn), _force_error(second, fn), first, second)


def test_refined_centres_come_back_to_the_rendered_ones():
    before, after, gain, err0, err1, first, second = _refine_and_resolve(1.4, "light", True, 1)
    assert np.all(before > 1.9)
    assert np.all(after < 1.2), after          # from 2-2.5 px off to within about a pixel
    assert np.median(after) < 0.4 * np.median(before)
    assert np.all(gain > 0)
    assert np.median(first.r2) < 0.8 < 0.95 < np.median(second.r2)
    assert err1 < 0.02, (err0, err1)


@pytest.mark.parametrize("load,field,squeezed,seed", [
    (1.0, "dark", False, 2), (1.8, "light", False, 3), (1.8, "dark", True, 4)])
def test_refined_centres_on_other_rows(load, field, squeezed, seed):
    before, after, gain, err0, err1, first, second = _refine_and_resolve(load, field,
                                                                         squeezed, seed)
    assert np.all(after < 1.2), after
    assert np.median(after) < 0.5 * np.median(before)
    assert np.median(second.r2) > np.median(first.r2) + 0.2
    assert err1 < 0.02, (err0, err1)


def test_a_disk_at_its_centre_is_not_moved():
    """At the true centres the refinement moves nothing (the gain it asks is not found)."""
    photo, true, _, radii, contacts, fn = _case(1.4, "light", True, 5)
    sol = solve_packing(photo, true, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        field="light", blur=0.0, fit_gain=True)
    new, gain = refine_centres(photo, true, radii, sol)
    assert np.allclose(new, true) and np.all(gain == 0)


def test_solve_photo_refines_the_centres_it_is_given(tmp_path):
    """The whole command: ``refine_centers=True`` on an 8-bit photo solved from centres 2 px
    off moves them to within about a pixel, records the rounds, and explains the photo."""
    from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo
    from photo_cases import write_camera_photo

    photo, true, given, radii, contacts, fn = _case(1.4, "light", True, 1)
    path, contacts_csv = write_camera_photo(tmp_path, "row.png", photo,
                                            _geometry(given, radii, contacts))
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(given, radii),
              contacts=str(contacts_csv), walls="none", blur=0.0, fit_gain=True,
              fit_background=False, contact_width=0.0)
    plain = solve_photo(str(path), SolveOptions(refine_centers=False, **kw))
    refined = solve_photo(str(path), SolveOptions(refine_centers=True, **kw))
    assert np.allclose(plain.centers, given)
    record = refined.solution.params["centre_refinement"]
    assert record["rounds"][0]["moved"] == 3
    assert np.all(np.hypot(*(refined.centers - true).T) < 1.2)
    assert np.median(plain.solution.r2) < 0.8 < 0.95 < np.median(refined.solution.r2)
    assert np.max(np.abs(refined.solution.fn - fn)) / np.mean(fn) < 0.03
    import json

    from forcetopo.photo.solve.from_photo import write_solution

    write_solution(tmp_path / "out", refined)
    written = json.loads((tmp_path / "out" / "solve.json").read_text())
    assert written["params"]["centre_refinement"]["rounds"][0]["moved"] == 3


def test_the_default_refines_the_worst_disks_of_a_light_field_camera_photo(tmp_path):
    """``refine_centers="auto"`` (the default): on an 8-bit light-field photo one round on
    the disks fitting below ``R²`` 0.6, which brings their centres and the forces back; a
    16-bit render (not a camera photo) is left alone."""
    import cv2

    from forcetopo import defaults
    from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo
    from photo_cases import write_camera_photo

    assert defaults.SOLVE_REFINE_CENTERS == "auto"
    photo, true, given, radii, contacts, fn = _case(1.8, "light", True, 8)
    path, contacts_csv = write_camera_photo(tmp_path, "row.png", photo,
                                            _geometry(given, radii, contacts))
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(given, radii),
              contacts=str(contacts_csv), walls="none", blur=0.0, fit_gain=True,
              fit_background=False, contact_width=0.0)
    plain = solve_photo(str(path), SolveOptions(refine_centers=False, **kw))
    auto = solve_photo(str(path), SolveOptions(**kw))
    worst = plain.solution.r2 < defaults.SOLVE_REFINE_CENTERS_BELOW
    assert worst.any()
    rounds = auto.solution.params["centre_refinement"]["rounds"]
    assert len(rounds) == 1 and rounds[0]["moved"] >= 1
    moved = np.hypot(*(auto.centers - given).T) > 0
    assert not np.any(moved & ~worst)                       # only the worst disks tried
    before = np.hypot(*(given - true).T)[moved]
    after = np.hypot(*(auto.centers - true).T)[moved]
    assert np.all(after < 0.6 * before), (before, after)
    err = [float(np.max(np.abs(ps.solution.fn - fn)) / np.mean(fn)) for ps in (plain, auto)]
    assert err[1] < err[0], err
    render16 = tmp_path / "row16.png"
    cv2.imwrite(str(render16), np.rint(np.clip(photo, 0, 1) * 65535).astype(np.uint16))
    left = solve_photo(str(render16), SolveOptions(**kw))
    assert "centre_refinement" not in left.solution.params
