"""Force images of periodic boxes: the cell painted with wrap-around, a torus."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.homology import betti_curve, torus_betti
from forcetopo.io import Snapshot
from forcetopo.raster import (
    contact_pairs,
    force_image,
    periodic_contact_pairs,
    snapshot_image,
)

CELL = (0.0, 10.0, 0.0, 8.0)  # with resolution 8: 80 x 64 pixels, no stretch


def random_packing(rng, n=60, cell=CELL):
    """Disks at random (overlaps allowed), radii 0.4-0.6, positions in the cell."""
    x0, x1, y0, y1 = cell
    pos = np.column_stack([rng.uniform(x0, x1, n), rng.uniform(y0, y1, n)])
    return pos, rng.uniform(0.4, 0.6, n), rng.uniform(0.2, 3.0, n)


def tiled_image(pos, rad, force, cell, resolution):
    """The naive twin: the walled painting of the 3 x 3 tiling of the cell (every disk and
    its eight neighbouring images, contacts found among all of them), cropped to the
    middle cell."""
    x0, x1, y0, y1 = cell
    lx, ly = x1 - x0, y1 - y0
    shifts = [(a, b) for a in (-1, 0, 1) for b in (-1, 0, 1)]
    tp = np.concatenate([pos + [a * lx, b * ly] for a, b in shifts])
    tr = np.tile(rad, len(shifts))
    mean = force.mean()
    tf = np.tile(force / mean, len(shifts))
    fi = force_image(tp, tr, tf, resolution=resolution, normalize="none",
                     bounds=(x0 - lx, x1 + lx, y0 - ly, y1 + ly))
    w, h = int(round(lx * resolution)), int(round(ly * resolution))
    return fi.image[h:2 * h, w:2 * w]


def test_equals_cropped_tiling():
    rng = np.random.default_rng(5)
    for _ in range(10):
        pos, rad, force = random_packing(rng)
        fi = force_image(pos, rad, force, resolution=8, period=CELL)
        assert fi.periodic == (True, True) and fi.image.shape == (64, 80)
        np.testing.assert_array_equal(fi.image, tiled_image(pos, rad, force, CELL, 8))


def test_translation_by_whole_pixels_rolls_the_image():
    """The torus has no origin: moving every disk by whole pixels (through the seams)
    rolls the image, and the Betti curves do not change."""
    rng = np.random.default_rng(9)
    pos, rad, force = random_packing(rng, n=70)
    fi = force_image(pos, rad, force, resolution=8, period=CELL)
    thr = np.linspace(0, 3, 31)
    ref = betti_curve(fi.image, thr, min_hole_area=0, periodic=True)
    for dc, dr in ((13, 0), (0, 7), (41, 29), (79, 63)):
        moved = pos + [dc / 8.0, -dr / 8.0]  # rows grow downwards
        fm = force_image(moved, rad, force, resolution=8, period=CELL)
        np.testing.assert_array_equal(fm.image, np.roll(fi.image, (dr, dc), axis=(0, 1)))
        curve = betti_curve(fm.image, thr, min_hole_area=0, periodic=True)
        for name in ("b0", "b1_raw", "b1_wrap"):
            np.testing.assert_array_equal(getattr(curve, name), getattr(ref, name))


def test_chain_around_the_box_is_a_torus_loop():
    """Ten touching disks in a row across a cell 10 long: one component that winds once;
    the same chain in a walled image is a plain bar."""
    pos = np.column_stack([np.arange(10) + 0.5, np.full(10, 4.0)])
    rad = np.full(10, 0.5)
    force = np.ones(10)
    fi = force_image(pos, rad, force, resolution=10, period=CELL)
    assert tuple(torus_betti(fi.image > 0.5)) == (1, 0, 1, 0)
    walled = force_image(pos, rad, force, resolution=10)
    curve = betti_curve(walled.image, [0.5])
    assert (curve.b0[0], curve.b1[0]) == (1, 0)
    # one weak disk breaks the loop: a chain, no torus loop above its force
    force[3] = 0.1
    fi = force_image(pos, rad, force, resolution=10, period=CELL)
    assert tuple(torus_betti(fi.image > 0.5)) == (1, 0, 0, 0)


def test_ring_around_a_corner():
    """A ring of 12 touching disks centred on the cell's corner: painted in four pieces,
    one loop that bounds (a network loop), no torus loop."""
    k = np.arange(12)
    r = 0.5 / np.sin(np.pi / 12)  # neighbours 1 apart
    pos = np.column_stack([r * np.cos(2 * np.pi * k / 12), r * np.sin(2 * np.pi * k / 12)])
    fi = force_image(pos, np.full(12, 0.5), np.ones(12), resolution=10, period=CELL)
    assert tuple(torus_betti(fi.image > 0.5)) == (1, 1, 0, 0)


def test_stretch_and_contacts_across_the_boundary():
    cell = (-1.0, 9.37, 2.0, 9.81)  # not whole pixels: stretched
    pos = np.array([[-0.6, 5.0], [8.97, 5.0], [4.0, 2.3], [4.0, 9.45], [4.0, 6.0]])
    rad = np.full(5, 0.5)
    pairs = periodic_contact_pairs(pos, rad, cell)
    assert pairs.tolist() == [[0, 1], [2, 3]]
    assert contact_pairs(pos, rad).shape == (0, 2)
    fi = force_image(pos, rad, np.ones(5), resolution=10, period=cell)
    assert fi.image.shape == (int(round(7.81 * 10)), int(round(10.37 * 10)))
    assert fi.contacts.tolist() == [[0, 1], [2, 3]]
    assert tuple(torus_betti(fi.image > 0.5)) == (3, 0, 0, 0)


def test_snapshot_image_of_a_periodic_snapshot():
    rng = np.random.default_rng(2)
    pos, rad, force = random_packing(rng, n=30)
    n = pos.shape[0]
    snap = Snapshot(rho=0.5, step=0, time=0.0, positions=pos, radii=rad,
                    velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n), force=force,
                    force_instant=force, contacts=np.zeros((0, 2), dtype=np.int64),
                    contact_normal_force=np.zeros(0), contact_tangential_force=np.zeros(0),
                    wall_positions=np.full(4, np.nan), periodic=(True, True),
                    box=np.array(CELL))
    fi = snapshot_image(snap, resolution=8)
    np.testing.assert_array_equal(fi.image, force_image(pos, rad, force, resolution=8,
                                                        period=CELL).image)
    with pytest.raises(InputError, match="no walls"):
        snapshot_image(snap, include_walls=True)
    snap.periodic = (True, False)
    with pytest.raises(InputError, match="one direction only"):
        snapshot_image(snap)


def test_bad_cells():
    pos = np.array([[0.5, 0.5], [1.5, 0.5]])
    rad = np.full(2, 0.5)
    with pytest.raises(InputError, match="period"):
        force_image(pos, rad, np.ones(2), period=(0, -1, 0, 1))
    with pytest.raises(InputError, match="not both"):
        force_image(pos, rad, np.ones(2), period=CELL, bounds=CELL)
    with pytest.raises(InputError, match="two images"):
        periodic_contact_pairs(pos, rad, (0, 1.9, 0, 3))


def test_painted_torus_against_gudhi():
    """The Betti curves of painted periodic packings equal GUDHI's periodic complex."""
    import gudhi

    rng = np.random.default_rng(12)
    thr = np.linspace(0, 3, 16)
    for n in (20, 60, 110):
        pos, rad, force = random_packing(rng, n=n)
        img = force_image(pos, rad, force, resolution=8, period=CELL).image
        cc = gudhi.PeriodicCubicalComplex(top_dimensional_cells=-img,
                                          periodic_dimensions=[True, True])
        cc.compute_persistence(homology_coeff_field=2)
        curve = betti_curve(img, thr, min_hole_area=0, periodic=True)
        for k, t in enumerate(thr):
            # GUDHI's sublevel of -img at -t - eps: the pixels with img > t
            b = cc.persistent_betti_numbers(-t - 1e-9, -t - 1e-9)
            assert (curve.b0[k], curve.b1_raw[k] + curve.b1_wrap[k]) == (b[0], b[1])
