"""forcetopo.photo.solve.walls: walls given in pixels, and found on a synthetic box of loaded disks."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo import (ContactForces, Optics, Scene, find_walls, render_photo,
                             walls_from_pixels)


def test_axis_walls_face_inside():
    walls = walls_from_pixels("top=12,bottom=790,left=8,right=890", shape=(800, 900))
    assert len(walls) == 4
    inside = np.array([[400.0, 450.0]])
    for w in walls:
        assert w.distance(inside)[0] > 0
        assert math.isclose(math.hypot(*w.normal), 1.0)
    top = [w for w in walls if w.p0[0] == w.p1[0] == 12.0][0]
    assert top.normal == pytest.approx((1.0, 0.0))
    assert top.contact_angle == pytest.approx(-math.pi / 2)  # up from a disk's centre
    assert top.p0[1] == 8.0 and top.p1[1] == 890.0  # spans the left and right walls


def test_segment_walls_face_the_centroid():
    # a wedge: two sides meeting below
    walls = walls_from_pixels("0,0,100,50;0,100,100,50")
    assert len(walls) == 2
    for w in walls:
        assert w.distance([[20.0, 50.0]])[0] > 0
        assert w.distance([[20.0, -50.0]])[0] < 0 or w.distance([[20.0, 150.0]])[0] < 0


@pytest.mark.parametrize("spec", ["", "top=", "up=3", "top=5,top=6", "top=50,bottom=10",
                                  "1,2,3", "1,2,3,x", "5,5,5,5"])
def test_bad_specs_are_one_line_errors(spec):
    with pytest.raises(InputError) as err:
        walls_from_pixels(spec)
    assert "\n" not in str(err.value)


def _box_scene(load=0.5):
    """A 4 x 3 square lattice of disks (r = 20 px, touching) pressed by four walls: each
    disk carries the wall load along its row and column (1.1 fringe orders at a centre)."""
    r, nx, ny = 20.0, 4, 3
    centers = np.array([[10 + r + 2 * r * a, 10 + r + 2 * r * b] for a in range(ny)
                        for b in range(nx)])
    i, j, ang = [], [], []
    idx = lambda a, b: a * nx + b
    for a in range(ny):
        for b in range(nx):
            if b + 1 < nx:
                i.append(idx(a, b)), j.append(idx(a, b + 1)), ang.append(0.0)
            if a + 1 < ny:
                i.append(idx(a, b)), j.append(idx(a + 1, b)), ang.append(math.pi / 2)
    for a in range(ny):
        i += [idx(a, 0), idx(a, nx - 1)]
        j += [-1, -1]
        ang += [math.pi, 0.0]
    for b in range(nx):
        i += [idx(0, b), idx(ny - 1, b)]
        j += [-1, -1]
        ang += [-math.pi / 2, math.pi / 2]
    m = len(i)
    contacts = ContactForces.from_arrays(i, j, np.full(m, load), np.zeros(m), ang)
    shape = (int(20 + 2 * r * ny), int(20 + 2 * r * nx))
    return Scene.build(centers, np.full(len(centers), r), contacts, shape)


def test_box_walls_found_from_the_rim_loads():
    scene = _box_scene()
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    walls = find_walls(image, scene.centers, scene.radii)
    assert len(walls) == 4
    normals = sorted((round(w.normal[0]), round(w.normal[1])) for w in walls)
    assert normals == [(-1, 0), (0, -1), (0, 1), (1, 0)]
    for w in walls:
        assert w.source == "load"
        # the wall is tangent to the outer disks (their edge at 10 px from the image edge)
        assert np.min(w.distance(scene.centers) - scene.radii) == pytest.approx(0.0, abs=0.5)


def test_unloaded_box_has_no_walls_and_a_free_side_is_not_a_wall():
    scene = _box_scene(load=0.0)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    assert find_walls(image, scene.centers, scene.radii) == []
    # load the rows only: left and right walls push, top and bottom are free
    c = scene.contacts
    rows = (c.j < 0) & (np.abs(np.sin(c.angle)) < 0.5) | ((c.j >= 0) & (c.angle == 0.0))
    loaded = ContactForces.from_arrays(c.i, c.j, np.where(rows, 0.5, 0.0), c.ft, c.angle)
    scene = Scene.build(scene.centers, scene.radii, loaded, scene.shape)
    image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
    walls = find_walls(image, scene.centers, scene.radii)
    assert sorted((round(w.normal[0]), round(w.normal[1])) for w in walls) == [(0, -1), (0, 1)]


def test_find_walls_rejects_bad_input():
    with pytest.raises(InputError):
        find_walls(np.zeros((10, 10)), [[5, 5]], [1.0, 2.0])
    with pytest.raises(InputError):
        find_walls(np.zeros((10, 10)), [[5, 5]], [1.0], tolerance=0)


def _loose_row_scene(pushing=(3, 7, 11), n=15, r=20.0, lift=4.0):
    """A row of ``n`` disks (r = 20 px) along the bottom of the image, carrying a chain
    between the left and right walls (the load of a loose packing's row on its wall); the
    disks ``pushing`` rest on the bottom wall with a wall contact, the others ``lift`` px
    above it."""
    bottom = 10 + 2 * r + 10
    rows = np.array([bottom - r - (0.0 if k in pushing else lift) for k in range(n)])
    cols = [10 + r]
    for k in range(1, n):
        dr = rows[k] - rows[k - 1]
        cols.append(cols[-1] + math.sqrt((2 * r) ** 2 - dr * dr))
    centers = np.column_stack([rows, cols])
    i, j, ang, fn = [], [], [], []
    for k in range(n - 1):
        d = centers[k + 1] - centers[k]
        i.append(k), j.append(k + 1), ang.append(math.atan2(d[0], d[1])), fn.append(0.5)
    i += [0, n - 1] + list(pushing)
    j += [-1] * (2 + len(pushing))
    ang += [math.pi, 0.0] + [math.pi / 2] * len(pushing)
    fn += [0.5, 0.5] + [0.5] * len(pushing)
    contacts = ContactForces.from_arrays(i, j, np.array(fn), np.zeros(len(i)), ang)
    shape = (int(bottom + 10), int(cols[-1] + r + 10))
    return Scene.build(centers, np.full(n, r), contacts, shape)


def test_a_loose_row_on_its_wall_is_a_wall_when_two_disks_push():
    """A long straight row whose disks mostly carry their loads along the wall (3 of 15
    push on it, fewer than half): no free surface lines up 15 disks by chance, so two
    pushing disks confirm the wall. With the half-of-the-loaded-disks rule alone it was not
    found; a row on which no disk pushes is still not a wall."""
    import forcetopo.photo.solve.walls as module

    def bottom(scene):
        image = render_photo(scene, Optics(fsigma=140.0, m_per_px=2e-4)).image
        return [w for w in find_walls(image, scene.centers, scene.radii)
                if round(w.normal[0]) == -1]

    scene = _loose_row_scene()
    walls = bottom(scene)
    assert len(walls) == 1 and walls[0].source == "load"
    assert np.min(walls[0].distance(scene.centers) - scene.radii) == pytest.approx(0.0, abs=0.5)
    assert bottom(_loose_row_scene(pushing=())) == []
    old = module._ROW_FACTOR
    module._ROW_FACTOR = math.inf
    try:
        assert bottom(scene) == []
    finally:
        module._ROW_FACTOR = old
