"""The rim-step second pass of disk detection (``forcetopo.photo._rim_pass``): circles added
where the found disks leave room and the rim steps down as a disk's does, circles far below
the found disks' rim steps dropped; checked on drawn packings with a known truth."""

import functools
from pathlib import Path

import cv2
import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
TEST_JPG = DATA / "PeGS2" / "images" / "test.jpg"
TEST_CENTERS = DATA / "PeGS2" / "particles" / "test_centers.txt"


def _lattice(rng, rows, cols, a, origin):
    """Disks on a triangular lattice of spacing ``a`` [px], radii 0.92-0.97 of ``a / 2``: a
    dense packing whose neighbours nearly touch (centre distance at most 1.09 times the sum
    of the radii)."""
    centers, radii = [], []
    h = a * np.sqrt(3) / 2
    for i in range(rows):
        for j in range(cols):
            centers.append((origin[0] + i * h, origin[1] + j * a + (i % 2) * a / 2))
            radii.append(a / 2 * rng.uniform(0.92, 0.97))
    return np.array(centers, dtype=float), np.array(radii)


def _image(shape, centers, radii, levels, shades, rng, *, background=0.05, blur=1.5,
           noise=0.01, bar=None, ss=4):
    """The disks drawn 4x supersampled, disk ``k`` at ``levels[k]`` (a rim 0.1 brighter
    over 0.1 r), darkened linearly towards the direction ``shades[k] = (angle, depth)``
    (depth 0: even); ``bar``: a bright rectangle ``(r0, c0, r1, c1, level)`` [px]; then
    averaged to pixels, blurred and noisy. A pixel centre at distance r is on the edge."""
    big = np.full((shape[0] * ss, shape[1] * ss), background, np.float32)
    if bar is not None:
        r0, c0, r1, c1, level = bar
        big[int(r0 * ss):int(r1 * ss), int(c0 * ss):int(c1 * ss)] = level
    for (y, x), r, level, (angle, depth) in zip(centers, radii, levels, shades):
        # the sub-pixels of the disk's box, their centres in pixel coordinates
        r0, r1 = max(int((y - r - 1) * ss), 0), min(int((y + r + 2) * ss), big.shape[0])
        c0, c1 = max(int((x - r - 1) * ss), 0), min(int((x + r + 2) * ss), big.shape[1])
        rows, cols = np.mgrid[r0:r1, c0:c1]
        dy, dx = (rows + 0.5) / ss - 0.5 - y, (cols + 0.5) / ss - 0.5 - x
        d2 = dy * dy + dx * dx
        inside = d2 <= r * r
        along = np.clip((dy * np.sin(angle) + dx * np.cos(angle)) / r, 0, 1)
        value = np.where(d2 >= (0.9 * r) ** 2, level + 0.1, level) * (1.0 - depth * along)
        box = big[r0:r1, c0:c1]
        box[inside] = value[inside]
    img = cv2.resize(big, (shape[1], shape[0]), interpolation=cv2.INTER_AREA).astype(float)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 1)


@functools.lru_cache(maxsize=1)
def _case():
    """A 6 x 7 packing of 25-27 px disks beside a bright bar, loaded disks at 0.6, some dim
    (unloaded, 0.3), some shaded by half towards one side; a vacancy (one lattice site
    empty). Returns the truth, the image, the disks hidden from the found set and the
    vacancy's index."""
    rng = np.random.default_rng(4)
    centers, radii = _lattice(rng, 6, 7, 54.0, (60.0, 60.0))
    n = len(radii)
    levels = np.where(rng.uniform(size=n) < 0.25, 0.3, 0.6)
    shades = np.column_stack([rng.uniform(0, 2 * np.pi, n),
                              np.where(rng.uniform(size=n) < 0.25, 0.5, 0.0)])
    hidden = np.array([9, 16, 24, 31])        # inside the packing
    levels[[9, 24]] = 0.3                     # two dim ones
    shades[[16, 31], 1] = 0.5                 # two shaded ones
    vacancy = 18
    drawn = np.setdiff1d(np.arange(n), [vacancy])
    shape = (400, 520)
    bar = (30.0, 445.0, 380.0, 475.0, 0.8)    # the container's bright bar along the packing
    image = _image(shape, centers[drawn], radii[drawn], levels[drawn], shades[drawn], rng,
                   bar=bar)
    return centers, radii, image, hidden, vacancy


def test_rim_pass_adds_the_disks_the_found_ones_leave_room_for():
    """Two dim and two shaded disks hidden from the found set are added back within 1 px
    (centre and radius); a circle across two of them given as found goes; nothing is added
    in the vacancy (dark inside) nor on the bright bar along the packing."""
    from forcetopo.photo._rim_pass import rim_pass

    centers, radii, image, hidden, vacancy = _case()
    given = np.setdiff1d(np.arange(len(radii)), np.concatenate([hidden, [vacancy]]))
    # a circle across two hidden disks that touch (their midpoint, a typical radius)
    across = 0.5 * (centers[hidden[0]] + centers[hidden[1]])
    found_c = np.vstack([centers[given], across])
    found_r = np.concatenate([radii[given], [np.median(radii)]])
    keep, added, steps = rim_pass(image, found_c, found_r, 0.55)
    assert not keep[-1] and keep[:-1].all()
    assert added.shape[0] == len(hidden), added
    d = np.hypot(added[:, None, 0] - centers[None, hidden, 0],
                 added[:, None, 1] - centers[None, hidden, 1])
    j = np.argmin(d, axis=1)
    assert sorted(j) == list(range(len(hidden)))
    assert np.max(d[np.arange(len(j)), j]) < 1.0, d[np.arange(len(j)), j]
    assert np.max(np.abs(added[:, 2] - radii[hidden[j]])) < 1.0
    assert np.all(steps > 0)


def test_rim_pass_without_the_share_rule_puts_a_circle_on_the_bar():
    """The share of the rays that step down is what keeps the bright bar along the packing
    free (circles there touch the packing's disks): with it switched off
    (:data:`RIM_SHARE` 0), circles are placed on the bar."""
    import forcetopo.photo._rim_pass as rim

    centers, radii, image, hidden, vacancy = _case()
    given = np.setdiff1d(np.arange(len(radii)), np.concatenate([hidden, [vacancy]]))
    share = rim.RIM_SHARE
    try:
        rim.RIM_SHARE = 0.0
        _, added, _ = rim.rim_pass(image, centers[given], radii[given], 0.55)
    finally:
        rim.RIM_SHARE = share
    d = np.hypot(added[:, None, 0] - centers[None, hidden, 0],
                 added[:, None, 1] - centers[None, hidden, 1]).min(axis=1)
    assert np.any((d > 10.0) & (added[:, 1] > 440.0)), added


@pytest.mark.slow
@pytest.mark.skipif(not TEST_JPG.exists(), reason="photoelastic data not present")
def test_find_disks_on_test_jpg_against_pegs2_centres():
    """test.jpg's red channel (radius range estimated) against PeGS2's 188 centres, two of
    which straddle two disks each: recall and precision at least 0.98, median radius error
    within 1 px."""
    from forcetopo.photo import (find_disks, match_disks, read_centers, read_image,
                                 select_channel)

    red = select_channel(read_image(TEST_JPG), "red")
    centers, radii = read_centers(TEST_CENTERS)
    found = find_disks(red)
    m = match_disks(found.centers, centers, radii, tolerance=0.2)
    err = found.radii[m.pairs[:, 0]] - radii[m.pairs[:, 1]]
    assert m.recall >= 0.98 and m.precision >= 0.98, (m.recall, m.precision)
    assert abs(np.median(err)) <= 1.0


def test_rim_pass_does_nothing_where_the_found_rims_do_not_step_down():
    """Disks darker than their surroundings at the rim (the drawn packing inverted: a rim
    step below zero on most found disks, as a dark refraction rim against a brighter
    background gives) are left as found: nothing added, nothing dropped."""
    from forcetopo.photo._rim_pass import rim_pass, rim_steps

    centers, radii, image, hidden, vacancy = _case()
    given = np.setdiff1d(np.arange(len(radii)), np.concatenate([hidden, [vacancy]]))
    dark = 1.0 - image
    assert np.percentile(rim_steps(dark, centers[given], radii[given], 0.55), 5) < 0
    keep, added, _ = rim_pass(dark, centers[given], radii[given], 0.55)
    assert keep.all() and added.shape[0] == 0
