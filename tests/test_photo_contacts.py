"""forcetopo.photo.solve.photo_contacts: contacts from the geometry confirmed by the photo, wall
contacts, and their scoring; on synthetic photos with a known truth and on Step09-0001."""

import math
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo import (ContactForces, EvidenceMap, Optics, Scene, find_walls,
                             match_contacts, photo_contacts, render_photo, walls_from_pixels)
from forcetopo.photo.solve.packing_fit import ContactList

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
SYSTEMS = Path(__file__).resolve().parents[1] / "data" / "reproduction" / "machine" / "systems"

R = 40.0  # pixels: 80 per diameter, as the renders of run files


def _rows_scene(load=1.0, gap=1.0):
    """Three rows of four disks; the disks of a row touch and carry the load of the left and
    right walls (1.1 fringe orders at a centre); the rows are ``gap`` px apart (near misses
    without force)."""
    nx, ny = 4, 3
    centers = np.array([[10 + R + (2 * R + gap) * a, 10 + R + 2 * R * b]
                        for a in range(ny) for b in range(nx)])
    i, j, ang = [], [], []
    for a in range(ny):
        for b in range(nx - 1):
            i.append(a * nx + b), j.append(a * nx + b + 1), ang.append(0.0)
        i += [a * nx, a * nx + nx - 1]
        j += [-1, -1]
        ang += [math.pi, 0.0]
    m = len(i)
    contacts = ContactForces.from_arrays(i, j, np.full(m, load), np.zeros(m), ang)
    shape = (int(20 + (2 * R + gap) * ny), int(20 + 2 * R * nx))
    return Scene.build(centers, np.full(len(centers), R), contacts, shape)


def _truth(scene):
    c = scene.contacts
    return c.i, c.j, c.angle


def test_loaded_chains_found_near_misses_and_quiet_walls_rejected():
    scene = _rows_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    h, w = scene.shape
    walls = walls_from_pixels(f"top=10,bottom={h - 10 - 1 + 0.0},left=10,right={w - 10}",
                              shape=scene.shape)
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    assert isinstance(found, ContactList)
    pairs = {(int(a), int(b)) for a, b in zip(found.i, found.j) if b >= 0}
    assert pairs == {(a * 4 + b, a * 4 + b + 1) for a in range(3) for b in range(3)}
    # the rows' wall contacts, at the walls' normals; none on the quiet top and bottom walls
    wall = sorted((int(a), round(math.degrees(t))) for a, b, t in
                  zip(found.i, found.j, found.angle) if b < 0)
    assert wall == sorted([(a * 4, 180) for a in range(3)] + [(a * 4 + 3, 0) for a in range(3)])
    pair_score, wall_score = match_contacts(found, *_truth(scene))
    assert pair_score.precision == pair_score.recall == 1.0
    assert wall_score.precision == wall_score.recall == 1.0
    # the geometry alone takes the near misses for contacts
    from forcetopo.photo.solve.packing_fit import contact_list

    geometric = contact_list(scene.centers, scene.radii)
    assert match_contacts(geometric, *_truth(scene))[0].precision < 0.6


def test_walls_found_on_the_rows_photo_give_the_same_contacts():
    scene = _rows_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, noise=0.02), seed=1).image
    walls = find_walls(image, scene.centers, scene.radii)
    assert sorted((round(w.normal[0]), round(w.normal[1])) for w in walls) == [(0, -1), (0, 1)]
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    pair_score, wall_score = match_contacts(found, *_truth(scene), walls=walls)
    assert (pair_score.precision, pair_score.recall) == (1.0, 1.0)
    assert (wall_score.precision, wall_score.recall) == (1.0, 1.0)


def test_an_unloaded_photo_has_no_contacts():
    scene = _rows_scene(load=0.0, gap=0.0)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    walls = walls_from_pixels(f"left=10,right={scene.shape[1] - 10}", shape=scene.shape)
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    assert found.m == 0


def test_evidence_is_a_ratio_of_the_photo_and_zero_on_unloaded_disks():
    scene = _rows_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    emap = EvidenceMap(image, scene.centers, scene.radii)
    scaled = EvidenceMap(0.5 * image, scene.centers, scene.radii)
    angles = np.linspace(-math.pi, math.pi, 13)
    np.testing.assert_allclose(emap.rim_evidence(1, angles), scaled.rim_evidence(1, angles))
    assert emap.rim_evidence(1, [0.0])[0] > 2 * emap.rim_evidence(1, [math.pi / 2])[0]
    quiet = EvidenceMap(np.zeros_like(image), scene.centers, scene.radii)
    assert not quiet.rim_evidence(1, angles).any()


def test_match_contacts_counts_invisible_contacts_neither_way():
    found = ContactList(np.array([0, 1, 2, 0]), np.array([1, 2, 3, -1]),
                        np.array([0.0, 0.0, 0.0, math.pi]))
    ti, tj = np.array([0, 1, 3, 0, 0]), np.array([1, 2, 4, -1, -1])
    ta = np.array([0.0, 0.0, 0.0, math.pi - 0.5, math.pi + 0.5])  # a groove: two contacts
    visible = np.array([True, False, True, True, True])
    pairs, walls = match_contacts(found, ti, tj, ta, visible=visible)
    assert (pairs.found, pairs.true, pairs.visible, pairs.matched) == (3, 3, 2, 2)
    assert pairs.precision == pytest.approx(2 / 3) and pairs.recall == pytest.approx(1 / 2)
    assert (walls.found, walls.true, walls.matched) == (1, 1, 1)


def test_bad_input_is_one_line():
    image = np.zeros((50, 50))
    for kwargs in ({"tolerance": -1.0}, {"evidence": float("nan")}, {"patch": 2.0}):
        with pytest.raises(InputError) as err:
            photo_contacts(image, [[25, 25], [25, 10]], [5.0, 5.0], **kwargs)
        assert "\n" not in str(err.value)
    with pytest.raises(InputError):
        photo_contacts(image, [[25, 25]], [5.0, 5.0])


@pytest.mark.slow
@pytest.mark.parametrize("blur", [
0.0, 1.5])
def test_render_of_a_simulated_packing(blur):
    """A rendered poly-static snapshot (rho 0.85, 1000 disks, the scene's disks): disk-disk
    and wall contacts at precision and recall >= 0.95, also when a 1.5 px blur has flattened
    the fringes at the contacts (the evidence alone then misses a fifth of the pairs; the
    gap rule alone takes 0.93 of the wall contacts' precision)."""
    from forcetopo.io import read_run_attrs, read_snapshot
    from forcetopo.photo import auto_force_unit, snapshot_scene

    path = SYSTEMS / "poly-static" / "snapshots.h5"
    if not path.is_file():
        pytest.skip("no simulated run file")
    config, attrs = read_run_attrs(path)
    snap = read_snapshot(path, 2)
    mapped = snapshot_scene(snap, force_unit=auto_force_unit([snap], diameter_m=0.01,
                                                             fsigma=140.0),
                            px_per_diameter=80.0, diameter_m=0.01,
                            initial_walls=attrs.get("initial_wall_positions"))
    scene = mapped.scene
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=mapped.m_per_px,
                                       blur=blur)).image
    walls = find_walls(image, scene.centers, scene.radii)
    assert len(walls) == 4
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    c = scene.contacts
    order = 2 * c.fn / (math.pi * 0.2 * scene.radii[c.i] * mapped.m_per_px * 140.0)
    pairs, wall = match_contacts(found, c.i, c.j, c.angle, visible=order >= 0.1, walls=walls)
    assert min(pairs.precision, pairs.recall) >= 0.95, (pairs.precision, pairs.recall)
    assert min(wall.precision, wall.recall) >= 0.95, (wall.precision, wall.recall)


@pytest.mark.skipif(not DATA.is_dir(), reason="no photoelastic data")
def test_step09_walls_and_contacts_against_pegs2():
    from scipy.io import loadmat

    from forcetopo.photo import read_image, select_channel

    parts = loadmat(DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat",
                    squeeze_me=True, struct_as_record=False)["particle"]
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in parts])
    radii = np.array([float(p.r) for p in parts])
    id_of = {int(p.id): k for k, p in enumerate(parts)}
    ti, tj, ta = [], [], []
    for k, p in enumerate(parts):
        for nb, beta in zip(np.atleast_1d(p.neighbours).astype(int),
                            np.atleast_1d(p.betas).astype(float)):
            if nb < 0 or id_of.get(nb, -1) > k:
                ti.append(k), tj.append(-1 if nb < 0 else id_of[nb]), ta.append(float(beta))
    image = select_channel(read_image(DATA / "PeGS2" / "images" / "Step09-0001.jpg"), "green")
    walls = find_walls(image, centers, radii)
    normals = sorted((round(w.normal[0]), round(w.normal[1])) for w in walls)
    assert normals == [(-1, 0), (0, -1), (0, 1), (1, 0)]  # the rectangular cell
    found = photo_contacts(image, centers, radii, walls=walls)
    pairs, wall = match_contacts(found, ti, tj, ta, walls=walls)
    assert pairs.true == 52 and wall.true == 12
    assert pairs.precision >= 0.95 and pairs.recall >= 0.85
    assert wall.recall >= 0.75


def test_wall_contact_angle_from_the_evidence():
    """Wall contacts rendered 20 degrees off the walls' normals (a disk in a groove of a wall
    made of disks): ``wall_angle="evidence"`` puts them near there, the default at the
    normal; a bad choice is one line."""
    nx, off = 4, math.radians(20.0)
    centers = np.array([[10 + R, 10 + R + 2 * R * b] for b in range(nx)])
    i = list(range(nx - 1)) + [0, nx - 1]
    j = list(range(1, nx)) + [-1, -1]
    ang = [0.0] * (nx - 1) + [math.pi - off, off]
    contacts = ContactForces.from_arrays(i, j, np.full(len(i), 1.0), np.zeros(len(i)), ang)
    scene = Scene.build(centers, np.full(nx, R), contacts, (int(20 + 2 * R), int(20 + 2 * R * nx)))
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    walls = walls_from_pixels(f"left=10,right={scene.shape[1] - 10}", shape=scene.shape)
    truth = {0: math.pi - off, nx - 1: off}
    for mode, lo, hi in (("normal", 19.0, 21.0), ("evidence", 0.0, 10.0)):
        found = photo_contacts(image, scene.centers, scene.radii, walls=walls, wall_angle=mode)
        errs = [abs(math.degrees(math.remainder(t - truth[int(a)], 2 * math.pi)))
                for a, b, t in zip(found.i, found.j, found.angle) if b < 0]
        assert len(errs) == 2 and all(lo <= e <= hi for e in errs), (mode, errs)
    with pytest.raises(InputError, match="wall_angle"):
        photo_contacts(image, scene.centers, scene.radii, walls=walls, wall_angle="peak")


def _wall_row_scene(gap=8.0, n=11, load=1.0):
    """A row of ``n`` touching disks along the bottom wall, a chain carrying ``load`` along
    it; the even disks rest on the wall (a wall contact carrying ``load``), the odd ones sit
    ``gap`` px above it, pressed only by their neighbours in the row."""
    bottom = 2 * R + 30.0
    centers, x = [], 10 + R
    for k in range(n):
        y = bottom - R - (gap if k % 2 else 0.0)
        if k:
            x += math.sqrt((2 * R) ** 2 - gap ** 2)
        centers.append([y, x])
    centers = np.array(centers)
    i, j, ang = [], [], []
    for k in range(n - 1):
        d = centers[k + 1] - centers[k]
        i.append(k), j.append(k + 1), ang.append(math.atan2(d[0], d[1]))
    for k in range(0, n, 2):
        i.append(k), j.append(-1), ang.append(math.pi / 2)
    m = len(i)
    contacts = ContactForces.from_arrays(i, j, np.full(m, load), np.zeros(m), ang)
    shape = (int(bottom + 10), int(x + R + 10))
    return Scene.build(centers, np.full(n, R), contacts, shape), bottom


@pytest.mark.parametrize("blur", [0.0, 1.5])
def test_wall_contacts_only_where_the_disks_touch_the_wall(blur):
    """Disks 8 px off a flat wall, pressed along it by their neighbours, show as much
    evidence facing the wall as the faintest true wall contacts (0.7 without blur, 1.5 with
    it); the gap of the sure wall contacts tells them apart: only the disks that touch the
    wall get a wall contact."""
    scene, bottom = _wall_row_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=blur)).image
    walls = walls_from_pixels(f"bottom={bottom}", shape=image.shape)
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    on_wall = sorted(int(k) for k in found.i[found.j < 0])
    assert on_wall == list(range(0, len(scene.radii), 2))


@pytest.mark.parametrize("blur", [0.0, 1.0, 1.5])
def test_wall_contacts_need_a_load_of_their_own_when_the_gaps_do_not_tell(blur):
    """The row of disks along a wall, the odd ones 4 px off it, but the wall's line drawn
    tilted by 8 px over its length (a misjudged wall, or a wall made of disks whose touching
    disks lie 0-12 px inside its found line): the touching disks' gaps then spread over
    0-8 px and the odd disks' (4-12 px) lie among them, so the gap rule alone takes some of
    the odd ones. Their rims facing the wall show only the flanks of their neighbours'
    contacts (evidence rising to the ends of the scan) on a dark rim; the touching disks
    show a peak of their own. Only the touching disks get a wall contact."""
    scene, bottom = _wall_row_scene(gap=4.0)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=blur)).image
    width = float(image.shape[1])
    walls = walls_from_pixels(f"{bottom},0,{bottom + 8.0},{width}", inside=(0.0, width / 2))
    gaps = walls[0].distance(scene.centers) - scene.radii
    even, odd = gaps[::2], gaps[1::2]
    assert even.min() < odd.min() < even.max()  # the gaps alone do not separate them
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    on_wall = sorted(int(k) for k in found.i[found.j < 0])
    assert on_wall == list(range(0, len(scene.radii), 2))


def _chain_contacts(centers, n, chain):
    """Lists ``i, j, f, ang`` of a chain of ``chain`` along the first ``n`` disks of
    ``centers`` (a row), held at its ends by the side walls."""
    i, j, f, ang = [], [], [], []
    for k in range(n - 1):
        d = centers[k + 1] - centers[k]
        i.append(k), j.append(k + 1), f.append(chain), ang.append(math.atan2(d[0], d[1]))
    return i + [0, n - 1], j + [-1, -1], f + [chain, chain], ang + [math.pi, 0.0]


def _pressed_row_scene(gap=0.3, n=9, chain=2.5, columns=(0.5, 1.0, 2.0, 3.0, 4.0)):
    """A row of ``n`` touching disks along the bottom wall carrying a chain of ``chain``
    between the side walls; the even ones rest on the wall under a column of one more disk
    loaded from above (``columns``, one load each: a wall contact that carries it), the odd
    ones ``gap`` px above the wall, pressed only along it by their neighbours."""
    bottom = 4 * R + 30.0
    dx = math.sqrt((2 * R) ** 2 - gap ** 2)
    centers = [[bottom - R - (gap if k % 2 else 0.0), 10 + R + dx * k] for k in range(n)]
    centers += [[bottom - 3 * R, 10 + R + dx * k] for k in range(0, n, 2)]
    centers = np.array(centers)
    i, j, f, ang = _chain_contacts(centers, n, chain)
    for m, k in enumerate(range(0, n, 2)):
        top = n + m
        i += [k, top, top]
        j += [-1, k, -1]
        f += [columns[m]] * 3
        ang += [math.pi / 2, math.pi / 2, -math.pi / 2]
    contacts = ContactForces.from_arrays(i, j, np.array(f), np.zeros(len(i)), ang)
    shape = (int(bottom + 10), int(10 + 2 * R + dx * (n - 1) + 10))
    return Scene.build(centers, np.full(len(centers), R), contacts, shape), bottom


def test_a_wall_contact_without_a_load_of_its_own_kept_only_where_it_closes_the_balance(
        monkeypatch):
    """Disks pressed along a wall by their neighbours, 0.3 px off it, between disks that
    rest on it under loaded columns: their rims facing the wall are as bright as the loaded
    wall contacts' (the flanks of the heavy chain beside them) and the gap cannot tell, so
    without the balance test they get wall contacts too. Their evidence has no peak at
    the wall and is below the threshold at its normal; their only contacts are along the
    wall (at +-90 degrees from its normal), which balance without it. Only the disks that
    rest on the wall keep a wall contact. (Without blur: at blur 1 the odd disks' evidence
    at the normal is above the threshold and the test does not act.)"""
    from forcetopo.photo.solve import photo_contacts as module

    scene, bottom = _pressed_row_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    walls = walls_from_pixels(f"bottom={bottom}", shape=image.shape)
    n_row = 9
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    assert sorted(int(k) for k in found.i[found.j < 0]) == list(range(0, n_row, 2))
    monkeypatch.setattr(module, "_closes_balance", lambda disk, *a: np.ones(disk.shape, bool))
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    odd = {int(k) for k in found.i[found.j < 0]} - set(range(0, n_row, 2))
    assert odd, "the odd disks were expected to pass without the balance test"


@pytest.mark.parametrize("load", [0.2, 1.0])
def test_rim_level_bright_at_a_contact_dark_on_a_free_rim_in_either_field(load):
    """A disk squeezed between two point loads: the rim level (``|I - I0|`` over the photo's
    range from the unstressed intensity ``I0``) is at least ``LOADED_LEVEL`` at a contact,
    also when a blur has averaged its fringes, and below it on the free rim between the
    loads (the boundary of a disk in diametral compression is free of stress; the patch
    reaches a fifth of the radius inside it); a light field gives the same levels as a
    dark one."""
    from forcetopo.photo.solve.photo_contacts import LOADED_LEVEL

    contacts = ContactForces.from_arrays([0, 0], [-1, -1], [load, load], [0.0, 0.0],
                                         [math.pi, 0.0])
    scene = Scene.build(np.array([[10 + R, 10 + R]]), np.array([R]), contacts,
                        (int(20 + 2 * R), int(20 + 2 * R)))
    for blur in (0.0, 1.5):
        levels = {}
        for field in ("dark", "light"):
            image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=blur,
                                               field=field)).image
            emap = EvidenceMap(image, scene.centers, scene.radii)
            levels[field] = [emap.rim_level(0, a) for a in (math.pi, 0.0, -math.pi / 2,
                                                            math.pi / 2)]
        assert levels["dark"] == pytest.approx(levels["light"], abs=0.01)
        at_contacts, free = levels["dark"][:2], levels["dark"][2:]
        assert min(at_contacts) >= LOADED_LEVEL, (blur, levels)
        assert max(free) < LOADED_LEVEL, (blur, levels)


def _hex_scene(gap, nx=6, ny=4, overlap=0.2, loads=(0.6, 1.0, 1.4, 0.8), R=R):
    """A near-crystalline patch of equal disks (radius ``R`` px): rows of ``nx`` disks
    overlapping by ``overlap`` px (as a simulation's soft disks do) carry chains of
    ``loads`` between the left and right walls; the rows are stacked as in a triangular
    lattice, each disk ``gap`` px from its neighbours in the rows above and below (near
    misses without force)."""
    sx = 2 * R - overlap
    dy = math.sqrt((2 * R + gap) ** 2 - (sx / 2) ** 2)
    centers = np.array([[10 + R + dy * a, 10 + R + sx * b + (sx / 2) * (a % 2)]
                        for a in range(ny) for b in range(nx)])
    i, j, ang, fn = [], [], [], []
    for a in range(ny):
        for b in range(nx - 1):
            i.append(a * nx + b), j.append(a * nx + b + 1), ang.append(0.0), fn.append(loads[a])
        i += [a * nx, a * nx + nx - 1]
        j += [-1, -1]
        ang += [math.pi, 0.0]
        fn += [loads[a]] * 2
    contacts = ContactForces.from_arrays(i, j, np.array(fn), np.zeros(len(i)), ang)
    shape = (int(21 + 2 * R + dy * (ny - 1)), int(21 + 2 * R + sx * (nx - 0.5)))
    return Scene.build(centers, np.full(len(centers), R), contacts, shape)


@pytest.mark.parametrize(("gap", "blur"), [(0.2, 0.0), (0.2, 1.0), (0.4, 0.0)])
def test_near_misses_a_fraction_of_a_pixel_apart_in_a_crystal_patch(gap, blur):
    """In a near-crystalline patch the neighbours across the loaded rows lie 0.2-0.4 px
    apart without a contact, and their rims carry the flanks of the contacts beside them
    (evidence 0.5-1.5, as much as the contacts'). With the sure pairs' gap spread floored
    at half a pixel every one of them was taken (53 pairs found for 20); the spread the
    sure pairs show (here none, floored at a tenth of a pixel) and the own-load test beyond
    it find exactly the 20 loaded contacts."""
    scene = _hex_scene(gap)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=blur)).image
    found = photo_contacts(image, scene.centers, scene.radii)
    pair_score, _ = match_contacts(found, *_truth(scene))
    assert (pair_score.precision, pair_score.recall) == (1.0, 1.0), pair_score


def test_touching_disks_without_a_load_kept_by_their_gap_on_request():
    """Four rows of six touching disks 1 px apart; the second row carries no load, so its
    five contacts are invisible in the photo. By default they are not found; with
    ``geometry_spreads`` the pairs within that many spreads of the loaded contacts' gap are
    kept without evidence (the unloaded row's, at the same gap), and the near misses
    between the rows (2 px wider, many spreads away) still are not."""
    nx, ny, gap = 6, 4, 1.0
    centers = np.array([[10 + R + (2 * R + gap) * a, 10 + R + 2 * R * b]
                        for a in range(ny) for b in range(nx)])
    i, j, ang, fn = [], [], [], []
    for a in range(ny):
        for b in range(nx - 1):
            i.append(a * nx + b), j.append(a * nx + b + 1), ang.append(0.0)
            fn.append(0.0 if a == 1 else 1.0)
    contacts = ContactForces.from_arrays(i, j, np.array(fn), np.zeros(len(i)), ang)
    shape = (int(20 + (2 * R + gap) * ny), int(20 + 2 * R * nx))
    scene = Scene.build(centers, np.full(len(centers), R), contacts, shape)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    unloaded = {(k, k + 1) for k in range(nx, 2 * nx - 1)}
    for spreads, expect in ((None, set()), (2.5, unloaded)):
        found = photo_contacts(image, scene.centers, scene.radii, geometry_spreads=spreads)
        pairs = {(min(a, b), max(a, b)) for a, b in zip(found.i, found.j) if b >= 0}
        loaded = {(min(a, b), max(a, b)) for a, b, f in zip(i, j, fn) if f > 0}
        assert pairs == loaded | expect, (spreads, sorted(pairs))
    with pytest.raises(InputError) as err:
        photo_contacts(image, scene.centers, scene.radii, geometry_spreads=-1.0)
    assert "\n" not in str(err.value)


def _jittered_patch(seed, *, jitter, field="dark"):
    """The crystal patch with near misses 0.3 px wide, rendered with blur 1 px and noise
    0.05, and its centres and radii given ``jitter`` px off (sd): (scene, image, centres,
    radii)."""
    scene = _hex_scene(0.3, nx=8, ny=6, loads=(0.6, 1.0, 1.4, 0.8, 1.2, 0.7))
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=1.0, noise=0.05,
                                       field=field), seed=seed).image
    rng = np.random.default_rng(seed)
    centers = scene.centers + jitter * rng.standard_normal(scene.centers.shape)
    radii = scene.radii + jitter * rng.standard_normal(scene.radii.shape)
    return scene, image, centers, radii


@pytest.mark.parametrize("seed", [0, 2])
def test_jittered_near_misses_told_from_contacts_by_like_rims(seed, monkeypatch):
    """Centres and radii off by 0.5 px (sd), blur 1 px, noise 0.05: the gaps spread by half
    a pixel, and near misses 0.3 px wide in a crystal patch cannot be told from the contacts
    by their gap. At a contact both rims show one point load's field (the same level); a
    near miss's two free rims differ. Without the rims' comparison 49-58 near misses were
    taken beside the 42 contacts; with it fewer than half of them, and every contact kept
    (the line's dip between the rims, tested next, is left out here)."""
    import forcetopo.photo.solve.photo_contacts as module

    monkeypatch.setattr(module, "DIP_FRACTION", 0.0)

    scene, image, centers, radii = _jittered_patch(seed, jitter=0.5)
    scores = {}
    for compare in (True, False):
        if not compare:
            monkeypatch.setattr(module, "SYMMETRY_SPREADS", math.inf)
        scores[compare], _ = match_contacts(photo_contacts(image, centers, radii),
                                            *_truth(scene))
    spurious = {k: s.found - s.matched for k, s in scores.items()}
    assert scores[True].recall == scores[False].recall == 1.0, scores
    assert spurious[False] >= 20 and spurious[True] <= 0.5 * spurious[False], spurious


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_contacts_gap_from_the_gap_histogram_when_the_sure_pairs_are_near_misses(seed):
    """Near pairs of a packing: 600 contacts (half gaps -0.4 +- 0.15 px, as overlapping soft
    disks) and 250 near misses (+0.1 to +1.5 px). When a blur has flattened the contacts'
    own fringes, the sure pairs (evidence >= 1) are mostly near misses; the reference gap
    then comes from the commonest gap of all the pairs, whose lower side holds contacts
    alone: within a spread of the contacts' true median gap, with their true spread. When
    the sure pairs are contacts their own gap is kept."""
    from forcetopo.photo.solve.photo_contacts import SURE_EVIDENCE, _sure_gap

    rng = np.random.default_rng(seed)
    contacts = rng.normal(-0.4, 0.15, 600)
    misses = rng.uniform(0.1, 1.5, 250)
    half_gap = np.concatenate([contacts, misses])
    # sure: 30 contacts and 150 near misses
    least = np.zeros(half_gap.size)
    least[rng.choice(600, 30, replace=False)] = SURE_EVIDENCE
    least[600 + rng.choice(250, 150, replace=False)] = 2 * SURE_EVIDENCE
    sure_median = float(np.median(half_gap[least >= SURE_EVIDENCE]))
    g0, spread = _sure_gap(least, half_gap, floor=0.05)
    assert sure_median > 0.2  # the sure pairs alone point at the near misses
    assert abs(g0 - (-0.4)) < 0.15 and 0.1 < spread < 0.25, (g0, spread)
    # sure pairs that are contacts: their own median and spread
    least[:] = 0.0
    least[rng.choice(600, 200, replace=False)] = SURE_EVIDENCE
    g0, spread = _sure_gap(least, half_gap, floor=0.05)
    sure = least >= SURE_EVIDENCE
    assert g0 == pytest.approx(float(np.median(half_gap[sure])))


@pytest.mark.parametrize(("seed", "field"), [(0, "dark"), (2, "dark"), (0, "light")])
def test_near_misses_dark_between_their_rims_contacts_bright_across(seed, field,
                                                                   monkeypatch):
    """The crystal patch with near misses 0.3 px wide, blur 1, noise 0.05, and centres and
    radii 1 px off (sd): the gaps tell nothing and the rims' levels little. Along the line
    between two centres a loaded contact is the brightest point of both disks, a near miss
    two free rims with unstressed background between them: without the dip test 20-37 near
    misses are taken, with it at most a third of them, and the same contacts found either
    way (all, or all but one of the 42; in a light field as in a dark one)."""
    import forcetopo.photo.solve.photo_contacts as module

    scene, image, centers, radii = _jittered_patch(seed, jitter=1.0, field=field)
    scores = {}
    for dip in (True, False):
        if not dip:
            monkeypatch.setattr(module, "DIP_FRACTION", 0.0)
        scores[dip], _ = match_contacts(photo_contacts(image, centers, radii),
                                        *_truth(scene))
    spurious = {k: s.found - s.matched for k, s in scores.items()}
    assert scores[True].recall == scores[False].recall >= 41 / 42, scores
    assert spurious[False] >= 15 and spurious[True] <= spurious[False] / 3, spurious


def test_faint_contacts_bright_across_their_point_kept_at_30_px_a_diameter(monkeypatch):
    """The crystal patch at 30 px a diameter (R = 15 px, near misses 0.11 px wide), light
    chains (0.3-0.7 of the load above), blur 1, noise 0.05, centres and radii 0.5 px off:
    some contacts show faint evidence and lie 1-2 spreads past the sure pairs' gap, beyond
    the near zone. Along the line between their centres they are bright across the point
    (one stressed region), so they are kept; the near misses, dark between their rims, are
    not taken by it. Over three draws more contacts are found with the rule than without,
    and no more near misses."""
    import forcetopo.photo.solve.photo_contacts as module

    radius = 15.0
    scene = _hex_scene(0.3 * radius / R, nx=8, ny=6, loads=(0.3, 0.5, 0.7, 0.4, 0.6, 0.35),
                       R=radius)
    matched, spurious = {True: 0, False: 0}, {True: 0, False: 0}
    for seed in (0, 1, 2):
        image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4 * R / radius,
                                           blur=1.0, noise=0.05), seed=seed).image
        rng = np.random.default_rng(seed)
        centers = scene.centers + 0.5 * rng.standard_normal(scene.centers.shape)
        radii = scene.radii + 0.5 * rng.standard_normal(scene.radii.shape)
        for bright in (True, False):
            monkeypatch.setattr(module, "DIP_BRIGHT", 0.2 if bright else -1.0)
            score, _ = match_contacts(photo_contacts(image, centers, radii), *_truth(scene))
            matched[bright] += score.matched
            spurious[bright] += score.found - score.matched
    assert matched[True] > matched[False] and matched[True] >= 124, matched
    assert spurious[True] <= spurious[False], spurious


def test_dark_level_near_zero_in_a_polariscope_large_for_grey_disks():
    """Unstressed material has the background's intensity in an ideal polariscope: every
    disk of a loaded render crosses a dark (zero or integer order) fringe, so the disks'
    darkest parts are at the background's level; the same photo with grey disks (a
    constant 0.4 added inside them, as unstressed textured disks) is far from it."""
    from forcetopo.photo.solve.photo_contacts import BRIGHT_DARK_LEVEL

    scene = _rows_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    assert EvidenceMap(image, scene.centers, scene.radii).dark_level() < 0.1
    rr, cc = np.mgrid[:image.shape[0], :image.shape[1]]
    inside = np.zeros(image.shape, bool)
    for (r, c), rad in zip(scene.centers, scene.radii):
        inside |= (rr - r) ** 2 + (cc - c) ** 2 <= rad ** 2
    grey = np.clip(image + 0.4 * inside, 0.0, 1.0)
    assert EvidenceMap(grey, scene.centers, scene.radii).dark_level() > BRIGHT_DARK_LEVEL


def _chain_on_wall_scene(gap, load, chain=1.0, n=9, touching=(2, 6)):
    """A row of ``n`` touching disks along the bottom wall carrying a chain of ``chain``
    between the side walls (not given as walls); the disks ``touching`` rest on the bottom
    wall with a wall contact of ``load``, the others ``gap`` px above it, pressed only along
    it by their neighbours (contacts at +-90 degrees from its normal)."""
    bottom = 2 * R + 30.0
    centers = np.array([[bottom - R - (0.0 if k in touching else gap), 10 + R + 2 * R * k]
                        for k in range(n)])
    i, j, f, ang = _chain_contacts(centers, n, chain)
    for k in touching:
        i.append(k), j.append(-1), f.append(load), ang.append(math.pi / 2)
    contacts = ContactForces.from_arrays(i, j, np.array(f), np.zeros(len(i)), ang)
    shape = (int(bottom + 10), int(10 + 2 * R * n + 10))
    return Scene.build(centers, np.full(n, R), contacts, shape), bottom


@pytest.mark.parametrize("gap, load, seed", [(0.3, 0.5, 0), (1.0, 0.3, 1)])
def test_disks_pressed_along_a_wall_get_a_wall_contact_only_where_one_side_is_loaded(
        gap, load, seed, monkeypatch):
    """A chain along a wall that does not press on it: with blur 1 and noise 0.05 every
    disk's rim facing the wall shows the chain's flanks (evidence above the threshold at
    the normal), and without the mirror test every disk gets a wall contact. A disk in
    diametral compression along the wall has a field symmetric about the line of its two
    contacts; a wall contact is a third load, on the wall's side only. With the test the
    disks between the ends keep exactly their true wall contacts (the end disks, pressed by
    side walls not given, have one pair contact and are not tested)."""
    from forcetopo.photo.solve import photo_contacts as module

    scene, bottom = _chain_on_wall_scene(gap, load)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4, blur=1.0, noise=0.05),
                         seed=seed).image
    walls = walls_from_pixels(f"bottom={bottom}", shape=image.shape)
    inner = set(range(1, 8))

    def on_wall(found):
        return {int(k) for k in found.i[found.j < 0]} & inner

    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    assert np.count_nonzero(found.j >= 0) == 8  # the chain's contacts, all found
    assert on_wall(found) == {2, 6}
    monkeypatch.setattr(module, "MIRROR_FACTOR", 0.0)
    found = photo_contacts(image, scene.centers, scene.radii, walls=walls)
    assert on_wall(found) - {2, 6}, "the pressed disks were expected to pass without the test"


def test_facing_rim_loaded_and_pressed_along_the_wall():
    """The mirror test's two parts: the facing rim needs MIRROR_FACTOR times the mirrored
    rim's evidence; a disk is pressed along the wall when a confirmed contact lies within
    BALANCE_DEG of each direction along it."""
    from forcetopo.photo.solve.photo_contacts import (BALANCE_DEG, MIRROR_FACTOR,
                                                      _facing_rim_loaded, _pressed_along)

    best = np.array([1.0, 1.0, 2.0])
    mirror = np.array([1.0 / MIRROR_FACTOR, 1.0, 0.0])
    assert _facing_rim_loaded(best, mirror).tolist() == [True, False, True]
    a0 = math.pi / 2  # a bottom wall
    d = math.radians(BALANCE_DEG) * 0.9
    pair_disk = np.array([0, 0, 1, 1, 2])
    pair_angle = np.array([a0 + math.pi / 2 + d, a0 - math.pi / 2 - d,  # disk 0: pressed
                           a0 + math.pi / 2, a0 + math.pi,             # disk 1: one side
                           a0 + math.pi / 2])                          # disk 2: one contact
    out = _pressed_along(np.array([0, 1, 2]), np.full(3, a0), pair_disk, pair_angle)
    assert out.tolist() == [True, False, False]
