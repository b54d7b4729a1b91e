"""Painting disks into force images: mapping, overlap rule, and the connectivity guarantees
(touching disks connected at any resolution; gaps wider than a pixel never connected)."""

import math
import warnings

import numpy as np
import pytest

from forcetopo.errors import InputError, InputTypeError
from forcetopo.io import Snapshot
from forcetopo.raster import (
    CONTACT_NECK,
    DISK_SHRINK,
    JOIN_GAP,
    contact_pairs,
    force_image,
    paint_disks,
    snapshot_image,
    wall_disks,
)
from forcetopo.homology import betti
from reference.raster_betti import betti_oracle, components
from reference.raster_paint import paint_disks_naive


def _pair(rng, gap, r_min_px=1.0):
    """Two disks [d_ave] with the given gap between their edges (negative = overlap), at a
    random angle, offset and resolution with every radius at least r_min_px pixels."""
    r1, r2 = rng.uniform(0.3, 0.7, size=2)
    resolution = rng.uniform(r_min_px / min(r1, r2), 40.0)
    theta = rng.uniform(0, 2 * np.pi)
    c1 = rng.uniform(-3, 3, size=2)
    c2 = c1 + (r1 + r2 + gap(resolution)) * np.array([np.cos(theta), np.sin(theta)])
    return np.array([c1, c2]), np.array([r1, r2]), resolution


def test_touching_pairs_connected_at_any_resolution():
    rng = np.random.default_rng(1)
    for trial in range(3000):
        kind = trial % 3
        # Touching (to within rounding of the construction), or overlapping a little or a lot.
        def gap(res, kind=kind):
            return (-1e-12, -rng.uniform(0, min(1.0 / res, 0.3)), -rng.uniform(0, 0.3))[kind]
        # Contacts must connect at ANY resolution, even with disks below one pixel.
        r_min_px = 0.05 if trial % 2 else 1.0
        pos, rad, res = _pair(rng, gap, r_min_px)
        force = rng.uniform(0.1, 3.0, size=2)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # sub-pixel disks warn; contacts must still hold
            fi = force_image(pos, rad, force, resolution=res)
        assert fi.contacts.tolist() == [[0, 1]]
        low = min(fi.values)
        b0, b1 = betti_oracle(fi.image > low * 0.999)
        assert b0 == 1, (trial, pos.tolist(), rad.tolist(), res)
        assert b1 == 0, (trial, pos.tolist(), rad.tolist(), res)
        if trial % 10 == 0:  # the package's own homology agrees
            assert betti(fi.image > low * 0.999, min_hole_area=0) == (1, 0)
        # Between the two values only the stronger disk is left, as one component.
        if abs(fi.values[0] - fi.values[1]) > 1e-9:
            assert betti_oracle(fi.image > low)[0] == 1


def test_gap_below_a_pixel_joined_without_pockets():
    """Gaps the image cannot resolve (up to JOIN_GAP = 1 pixel) are joined like contacts, with
    no spurious hole between the two disks."""
    rng = np.random.default_rng(6)
    for trial in range(2000):
        pos, rad, res = _pair(rng, lambda res: rng.uniform(0, JOIN_GAP) / res)
        fi = force_image(pos, rad, [1.0, 2.0], resolution=res)
        assert fi.contacts.tolist() == [[0, 1]]
        assert betti_oracle(fi.image > 0.1) == (1, 0), (trial, pos.tolist(), rad.tolist(), res)


def test_gap_wider_than_a_pixel_never_connected():
    rng = np.random.default_rng(2)
    for trial in range(3000):
        # Gap from just over one pixel up to three pixels [d_ave = pixels / resolution].
        def gap(res):
            return (1.0 + rng.choice([1e-6, rng.uniform(0, 0.1), rng.uniform(0, 2)])) / res
        pos, rad, res = _pair(rng, gap)
        fi = force_image(pos, rad, [1.0, 1.0], resolution=res)
        assert fi.contacts.size == 0
        _, n = components(fi.image > 0.5)
        assert n == 2, (trial, pos.tolist(), rad.tolist(), res)
        if trial % 10 == 0:
            assert betti(fi.image > 0.5, min_hole_area=0)[0] == 2


def test_random_packings_image_components_equal_contact_graph():
    """At every threshold, image components = components of the graph of joined pairs (gap at
    most one pixel) restricted to the disks above the threshold (packings with no gap between
    1 and 1.75 pixels: the bound near a join's line and neck, see docs/raster.md)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    rng = np.random.default_rng(3)
    checked = 0
    while checked < 40:
        n = int(rng.integers(5, 40))
        res = float(rng.uniform(3, 20))
        side = math.sqrt(n) * 1.05
        pos = rng.uniform(0, side, size=(n, 2))
        rad = rng.uniform(0.4, 0.6, size=n)
        d = np.hypot(*(pos[:, None, :] - pos[None, :, :]).transpose(2, 0, 1))
        gaps = d - rad[:, None] - rad[None, :]
        np.fill_diagonal(gaps, np.inf)
        if np.any((gaps > JOIN_GAP / res) & (gaps <= 1.75 / res)):
            continue
        checked += 1
        force = rng.exponential(1.0, size=n)
        fi = force_image(pos, rad, force, resolution=res)
        for t in np.quantile(fi.values, [0.0, 0.3, 0.6, 0.9]) - 1e-9:
            keep = fi.values > t
            i, j = np.nonzero(np.triu(gaps <= JOIN_GAP / res))
            sel = keep[i] & keep[j]
            graph = coo_matrix((np.ones(sel.sum()), (i[sel], j[sel])), shape=(n, n))
            ncomp, labels = connected_components(graph, directed=False)
            expected = len(set(labels[keep]))
            assert components(fi.image > t)[1] == expected


def _ring(n_disks, radius=0.5):
    """n disks of radius 0.5 on a circle [d_ave], neighbours overlapping by 1e-9."""
    big = (radius - 1e-9) / math.sin(math.pi / n_disks)
    angles = 2 * np.pi * np.arange(n_disks) / n_disks
    return big * np.column_stack([np.cos(angles), np.sin(angles)]), np.full(n_disks, radius)


@pytest.mark.parametrize("resolution", [4, 10, 25])
def test_ring_of_disks_has_one_hole(resolution):
    pos, rad = _ring(12)
    force = np.full(12, 2.0)
    force[5] = 1.0
    fi = force_image(pos, rad, force, resolution=resolution)
    # values: F/<F>; the weak disk is at 1/mean, the others at 2/mean.
    weak, strong = sorted(set(np.round(fi.values, 12)))
    assert betti_oracle(fi.image > 0.0) == (1, 1)
    assert betti_oracle(fi.image > weak * 0.99) == (1, 1)
    assert betti_oracle(fi.image > (weak + strong) / 2) == (1, 0)  # ring broken: a chain
    assert betti_oracle(fi.image > strong * 1.01) == (0, 0)


@pytest.mark.parametrize("resolution", [3, 10, 30])
def test_chain_of_touching_disks(resolution):
    n = 9
    pos = np.column_stack([np.arange(n) * 1.0, np.zeros(n)])
    rad = np.full(n, 0.5)
    force = np.where(np.arange(n) % 2 == 0, 3.0, 1.0)  # strong, weak, strong, ...
    fi = force_image(pos, rad, force, resolution=resolution, normalize="none")
    assert betti_oracle(fi.image > 0.5) == (1, 0)
    assert betti_oracle(fi.image > 2.0) == (5, 0)  # only the strong disks, separated
    assert betti_oracle(fi.image > 3.0) == (0, 0)


def test_three_touching_disks_pore_is_a_hole_only_when_fine():
    pos = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, math.sqrt(3) / 2]])
    rad = np.full(3, 0.5)
    coarse = force_image(pos, rad, np.ones(3), resolution=5)
    fine = force_image(pos, rad, np.ones(3), resolution=60)
    assert betti_oracle(coarse.image > 0.5) == (1, 0)
    assert betti_oracle(fine.image > 0.5) == (1, 1)


def test_mapping_y_up_is_row_down():
    pos = np.array([[0.0, 0.0], [3.0, 5.0]])
    fi = force_image(pos, [0.5, 0.5], [1.0, 2.0], resolution=10)
    (row0, row1), (col0, col1) = fi.to_pixel(pos[:, 0], pos[:, 1])
    assert row1 < row0 and col1 > col0  # higher y is nearer the top (row 0)
    for (x, y), value in zip(pos, fi.values):
        row, col = fi.to_pixel(x, y)
        r, c = int(round(float(row))), int(round(float(col)))
        assert fi.image[r, c] == value
        xc, yc = fi.to_xy(r, c)
        assert abs(xc - x) <= 0.5 / 10 + 1e-12 and abs(yc - y) <= 0.5 / 10 + 1e-12
    left, right, bottom, top = fi.extent
    assert left < -0.5 and right > 3.5 and bottom < -0.5 and top > 5.5
    assert fi.image[0].max() == 0 and fi.image[-1].max() == 0  # one pixel of background
    assert fi.image.shape == (round((top - bottom) * 10), round((right - left) * 10))


def test_overlap_takes_largest_value_and_area_is_right():
    pos = np.array([[0.0, 0.0], [0.6, 0.0]])
    fi = force_image(pos, [0.5, 0.5], [1.0, 5.0], resolution=40, normalize="none")
    row, col = fi.to_pixel(0.3, 0.0)  # inside both disks
    assert fi.image[int(round(float(row))), int(round(float(col)))] == 5.0
    # area of one lone disk is pi (r - shrink)^2 pixels to within the boundary pixels
    one = force_image([[0.0, 0.0]], [0.5], [1.0], resolution=40)
    r_px = 0.5 * 40 - DISK_SHRINK
    assert abs(one.mask.sum() - math.pi * r_px**2) < 2 * math.pi * r_px


def test_kernel_equals_naive_twin():
    rng = np.random.default_rng(4)
    for trial in range(80):
        shape = tuple(int(s) for s in rng.integers(1, 30, size=2))
        n = int(rng.integers(0, 8))
        centers = rng.uniform(-5, 35, size=(n, 2))
        radii = rng.uniform(0.1, 8, size=n)
        values = rng.uniform(0, 3, size=n)
        contacts = None
        if n >= 2 and trial % 2:
            # a pair across a gap of 0-3 pixels, joined as a photo's contact tolerance would
            theta = rng.uniform(0, 2 * np.pi)
            centers[1] = centers[0] + (radii[0] + radii[1] + rng.uniform(0, 3)) * np.array(
                [np.cos(theta), np.sin(theta)])
            contacts = contact_pairs(centers, radii, tolerance=3.0)
        image, mask, pairs = paint_disks(shape, centers, radii, values, contacts=contacts)
        naive_image, naive_mask = paint_disks_naive(shape, centers, radii, values, pairs,
                                                    DISK_SHRINK, CONTACT_NECK)
        np.testing.assert_array_equal(mask, naive_mask)
        np.testing.assert_array_equal(image, naive_image)


def test_contact_pairs_matches_brute_force():
    rng = np.random.default_rng(5)
    pos = rng.uniform(0, 10, size=(200, 2))
    rad = rng.uniform(0.3, 0.7, size=200)
    d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1))
    for tol in (0.0, 0.1):
        i, j = np.nonzero(np.triu(d <= rad[:, None] + rad[None] + tol, k=1))
        assert contact_pairs(pos, rad, tolerance=tol).tolist() == np.column_stack([i, j]).tolist()


def test_normalization():
    fi = force_image([[0, 0], [2, 0], [4, 0]], [0.5] * 3, [1.0, 2.0, 3.0])
    assert fi.normalization == 2.0
    np.testing.assert_allclose(fi.values, [0.5, 1.0, 1.5])
    assert np.isclose(fi.image[fi.mask].max(), 1.5)
    zero = force_image([[0, 0]], [0.5], [0.0])
    assert zero.normalization == 0.0 and zero.image.max() == 0.0 and zero.mask.any()
    raw = force_image([[0, 0]], [0.5], [7.0], normalize="none")
    assert raw.normalization == 1.0 and raw.image.max() == 7.0


def _snapshot(n=30, seed=0):
    rng = np.random.default_rng(seed)
    side = 7.0
    grid = np.stack(np.meshgrid(np.arange(6), np.arange(5)), -1).reshape(-1, 2)[:n]
    pos = 0.5 + grid * 1.0 + 0.5
    return Snapshot(
        rho=0.8, step=1, time=0.02, positions=pos.astype(float),
        radii=np.full(n, 0.5), velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n),
        force=rng.uniform(0.5, 2.0, n), force_instant=np.zeros(n),
        contacts=np.zeros((0, 2), np.int64), contact_normal_force=np.zeros(0),
        contact_tangential_force=np.zeros(0),
        wall_positions=np.array([0.0, side, 0.0, side - 1.0]),
    )


def test_snapshot_image_walls_only_when_asked():
    snap = _snapshot()
    bulk = snapshot_image(snap, resolution=8)
    # A 6x5 square lattice of touching disks: one component, 5 x 4 four-disk pores.
    assert betti_oracle(bulk.image > 0) == (1, 20)
    assert bulk.values.shape == (30,)
    walls = snapshot_image(snap, resolution=8, include_walls=True)
    wpos, wrad = wall_disks(snap.wall_positions)
    assert walls.values.shape == (30 + len(wrad),)
    assert walls.mask.sum() > bulk.mask.sum()
    assert np.allclose(walls.values[30:], bulk.values.max())
    b0, b1 = betti_oracle(walls.image > 0)
    assert b0 == 1  # walls touch the bulk and each other


def test_sub_pixel_disks_warn():
    with pytest.warns(UserWarning, match="below 1"):
        force_image([[0, 0], [1, 0]], [0.5, 0.5], [1.0, 1.0], resolution=1.5)


def test_validation_errors():
    with pytest.raises(InputError, match="positions must have shape"):
        force_image([1.0, 2.0], [0.5], [1.0])
    with pytest.raises(InputError, match="same length"):
        force_image([[0, 0]], [0.5, 0.5], [1.0])
    with pytest.raises(InputError, match="radii must be > 0"):
        force_image([[0, 0]], [0.0], [1.0])
    with pytest.raises(InputError, match="finite"):
        force_image([[0, np.nan]], [0.5], [1.0])
    with pytest.raises(InputTypeError, match="real numeric"):
        force_image([["a", "b"]], [0.5], [1.0])
    with pytest.raises(InputError, match="resolution"):
        force_image([[0, 0]], [0.5], [1.0], resolution=0)
    with pytest.raises(InputError, match="normalize"):
        force_image([[0, 0]], [0.5], [1.0], normalize="max")
    with pytest.raises(InputError, match="force must be finite and >= 0"):
        force_image([[0, 0], [1, 0]], [0.5, 0.5], [1.0, -2.0])
    with pytest.raises(InputError, match="bounds"):
        force_image([[0, 0]], [0.5], [1.0], bounds=(1, 0, 0, 1))
    with pytest.raises(InputError, match="max_pixels="):
        force_image([[0, 0], [100, 100]], [0.5, 0.5], [1.0, 1.0], resolution=100,
                    max_pixels=10**6)
    with pytest.raises(InputError, match="contacts must index"):
        paint_disks((5, 5), [[1, 1]], [1], [1], contacts=[[0, 1]])
    with pytest.raises(InputTypeError, match="integer"):
        paint_disks((5, 5), [[1, 1], [2, 2]], [1, 1], [1, 1], contacts=[[0.0, 1.0]])
    with pytest.raises(InputError, match="shape"):
        paint_disks((0, 5), [[1, 1]], [1], [1])
    with pytest.raises(InputError, match="tolerance"):
        contact_pairs([[0, 0]], [1], tolerance=-1)
    with pytest.raises(InputError, match="wall_positions"):
        wall_disks([np.nan] * 4)


@pytest.mark.parametrize("field, message", [
    ("positions", "positions must be finite"),
    ("radii", "radii must be finite"),
    ("zero_radius", "radii must be > 0"),
    ("short_force", "must have the same length"),
])
def test_bad_disk_arrays_are_input_errors(field, message):
    """Bad arrays are InputError (the CLI's one-line 'Error: ...'), still a ValueError."""
    positions = np.array([[2.0, 2.0], [3.0, 2.0]])
    radii = np.array([0.5, 0.5])
    force = np.array([1.0, 2.0])
    if field == "positions":
        positions[1, 0] = np.nan
    elif field == "radii":
        radii[0] = np.inf
    elif field == "zero_radius":
        radii[1] = 0.0
    else:
        force = force[:1]
    with pytest.raises(InputError, match=message) as info:
        force_image(positions, radii, force, resolution=10)
    assert isinstance(info.value, ValueError)


def test_non_numeric_disk_array_is_an_input_type_error():
    from forcetopo.errors import InputTypeError

    with pytest.raises(InputTypeError, match="real numeric array"):
        force_image(np.array([["a", "b"]]), np.array([0.5]), np.array([1.0]))
