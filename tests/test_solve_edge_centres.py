"""Centres from the disks' own edges (``forcetopo.photo.solve.edge_centres``). Known truth:
renders of loaded disks (random packings with pores between the disks, and rows between
walls) whose centres are given 1-3 px off in random directions and whose radii are given
rounded to the pixel, as a circle detector leaves them. The edge fit must bring the centres
back (a fraction of the error given), leave true centres where they are, and the forces
fitted on its centres must come closer to the rendered ones than on the centres given."""

import math

import numpy as np
import pytest

from forcetopo import InputError
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.scene import ContactForces, Scene
from forcetopo.photo.solve.edge_centres import edge_centres
from forcetopo.photo.solve.packing_fit import contact_list, model_image, solve_packing
from forcetopo.photo.solve.walls import Wall
from photo_cases import FSIGMA, M_PER_PX, disk_row, light_row_photo, pores_packing, row_loads


def _pores_packing(seed, n=14, r=30.0):
    """:func:`photo_cases.pores_packing` with a 20 px margin."""
    return pores_packing(seed, n, r, margin=20.0)


def _render(centers, radii, contacts, fn, ft, field, seed):
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=8)
    optics = Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, field=field, gain=0.6, offset=0.15,
                    background=0.9 if field == "light" else 0.05, blur=0.7, noise=0.02)
    image = render_photo(scene, optics, seed=seed).image
    return np.rint(np.clip(image, 0, 1) * 255) / 255


def _jittered(centers, rng, lo=1.0, hi=3.0):
    angle = rng.uniform(0, 2 * math.pi, len(centers))
    off = rng.uniform(lo, hi, len(centers))
    return centers + np.column_stack([off * np.sin(angle), off * np.cos(angle)])


def _loaded_pores_case(seed, field):
    centers, radii, contacts, _ = _pores_packing(seed)
    rng = np.random.default_rng(seed)
    unit = FSIGMA * float(np.mean(radii)) * M_PER_PX
    # diametral pairs along each contact (balanced on each disk only in sum: the edge fit
    # does not need balance, only fringes that reach the rims)
    fn = rng.uniform(0.5, 1.5, contacts.m) * unit
    image = _render(centers, radii, contacts, fn, np.zeros(contacts.m), field, seed)
    return image, centers, radii, rng


@pytest.mark.parametrize("seed,field", [(1, "light"), (2, "light"), (3, "dark")])
def test_jittered_centres_come_back_on_loaded_renders(seed, field):
    image, true, radii, rng = _loaded_pores_case(seed, field)
    given = _jittered(true, rng)
    found = edge_centres(image, given, np.rint(radii), field=field)
    before = np.hypot(*(given - true).T)
    after = np.hypot(*(found.centers - true).T)
    assert found.moved.mean() > 0.7, found.moved
    assert np.median(after[found.moved]) < 0.3 * np.median(before[found.moved]), after
    assert np.percentile(after[found.moved], 90) < 1.2, after
    assert np.all(after[~found.moved] == before[~found.moved])


def test_true_centres_stay_where_they_are():
    image, true, radii, _ = _loaded_pores_case(4, "light")
    found = edge_centres(image, true, radii, field="light")
    shift = np.hypot(*(found.centers - true).T)
    assert found.moved.mean() > 0.7
    assert np.percentile(shift, 90) < 0.5, shift


EDGE = 13.0   # the frames' inner edges [px]: 3 px over the outer disks' rims


def test_a_frame_over_the_rims_does_not_pull_the_centres():
    """A row between walls, a frame drawn as a bright strip over the outer disks' far rims
    (3 px of them): its straight edge, within the band where a rim is looked for, is not
    taken for the rim (the wall lines given, and the circle fit's trimming)."""
    centers, radii, contacts = disk_row(squeezed=False)
    fn, ft = row_loads(contacts, 1.2)
    shape = (100, 260)
    model = model_image(shape, centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="light", gain=0.5, offset=0.2)
    rng = np.random.default_rng(5)
    photo = np.where(np.isfinite(model), model, 0.9)
    photo[:, :int(EDGE)] = 0.95               # frames over the outer disks' far rims
    photo[:, 260 - int(EDGE):] = 0.95
    photo = photo + rng.normal(0.0, 0.01, shape)
    given = _jittered(centers, rng, 2.0, 2.5)
    walls = [Wall((0.0, EDGE), (100.0, EDGE), (0.0, 1.0)),
             Wall((0.0, 260.0 - EDGE), (100.0, 260.0 - EDGE), (0.0, -1.0))]
    found = edge_centres(photo, given, radii, field="light", walls=walls)
    after = np.hypot(*(found.centers - centers).T)
    assert found.moved.all() and np.all(after < 0.8), after


def test_forces_come_closer_to_the_rendered_ones():
    """Rows of three disks at 1.4 fσ R: the joint fit on the edge-fitted centres recovers
    the rendered forces better than on the centres given 2-2.5 px off."""
    centers, radii, contacts, fn, photo, rng = light_row_photo(6)
    given = _jittered(centers, rng, 2.0, 2.5)
    found = edge_centres(photo, given, radii, field="light")
    pairs = [(0, 1), (1, 2)]
    walls = [(int(i), float(a)) for i, j, a in zip(contacts.i, contacts.j, contacts.angle)
             if j < 0]
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", blur=0.0, fit_gain=True)
    errors = []
    for c in (given, found.centers):
        sol = solve_packing(photo, c, radii, contact_list(c, radii, pairs=pairs,
                                                          boundary=walls), **kw)
        errors.append(float(np.max(np.abs(sol.fn - fn)) / np.mean(fn)))
    assert np.all(np.hypot(*(found.centers - centers).T) < 0.6)
    assert errors[1] < 0.02 and errors[1] < errors[0], errors


def test_bad_field_is_refused():
    with pytest.raises(InputError, match="field="):
        edge_centres(np.zeros((10, 10)), np.zeros((1, 2)), np.ones(1), field="grey")


def test_solve_photo_moves_the_given_centres_to_their_edges(tmp_path):
    """The whole command: ``edge_centers=True`` on an 8-bit light-field photo of a row
    solved from centres 2-2.5 px off moves them to their edges before the fit (the contacts'
    pairs kept), records it, and its forces come closer to those rendered; off (the
    default) keeps the centres given."""
    import json

    from forcetopo import SolveOptions, solve_photo, write_solution
    from photo_cases import write_camera_photo

    centers, radii, contacts, fn, photo, rng = light_row_photo(7)
    given = _jittered(centers, rng, 2.0, 2.5)
    path, contacts_csv = write_camera_photo(tmp_path, "row.png", photo, contacts)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(given, radii),
              contacts=str(contacts_csv), walls="none", blur=0.0, fit_gain=True,
              fit_background=False, contact_width=0.0, refine_centers=False)
    plain = solve_photo(str(path), SolveOptions(**kw))
    moved = solve_photo(str(path), SolveOptions(edge_centers=True, **kw))
    assert np.allclose(plain.centers, given)
    assert "edge_centres" not in plain.solution.params
    assert np.all(np.hypot(*(moved.centers - centers).T) < 0.6)
    assert moved.solution.params["edge_centres"]["moved"] == 3
    assert moved.contacts.m == plain.contacts.m
    err = [float(np.max(np.abs(ps.solution.fn - fn)) / np.mean(fn)) for ps in (plain, moved)]
    assert err[1] < 0.02 and err[1] < err[0], err
    write_solution(tmp_path / "out", moved)
    written = json.loads((tmp_path / "out" / "solve.json").read_text())
    assert written["params"]["edge_centres"]["moved"] == 3
    with pytest.raises(InputError, match="edge_centers="):
        SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, edge_centers="sometimes")
