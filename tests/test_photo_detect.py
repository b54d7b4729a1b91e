"""Centres CSV, Hough detection on synthetic photos, matching."""

import cv2
import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo import detect_disks, match_disks, read_centers


def test_read_centers_one_based_and_header(tmp_path):
    path = tmp_path / "c.txt"
    path.write_text("114.5,197.25,51,-1\n270,729,52,0\n")
    centers, radii = read_centers(path)
    np.testing.assert_allclose(centers, [[196.25, 113.5], [728.0, 269.0]])  # (row, col)
    np.testing.assert_allclose(radii, [51, 52])
    zero, _ = read_centers(path, index_base=0)
    np.testing.assert_allclose(zero, centers + 1)
    (tmp_path / "h.csv").write_text("r,y,x\n5,10,20\n\n6,30,40\n")
    centers, radii = read_centers(tmp_path / "h.csv", index_base=0, shape=(50, 50))
    np.testing.assert_allclose(centers, [[10, 20], [30, 40]])
    np.testing.assert_allclose(radii, [5, 6])
    # numpy.savetxt's spaces, semicolons, quoted fields: the same disks
    for text in ("20 10 5\n40\t30  6\n", "20;10;5\n40;30;6\n",
                 '"x","y","r"\n"20","10","5"\n40,30,6\n'):
        (tmp_path / "s.txt").write_text(text)
        centers, radii = read_centers(tmp_path / "s.txt", index_base=0)
        np.testing.assert_allclose(centers, [[10, 20], [30, 40]])
        np.testing.assert_allclose(radii, [5, 6])


@pytest.mark.parametrize("text, message", [
    ("1,2\n", "line 1: expected columns x,y,r"),
    ("x,y\n1,2\n", "line 1: header lacks column.s. r"),
    ("1,2,3\n4,5,abc\n", "line 2: x, y, r must be numbers"),
    ("1,2,3\n4,5,0\n", "line 2: radius must be > 0"),
    ("1,2,3\n4,5,-2\n", "line 2: radius must be > 0"),
    ("1,2,3\n\n400,5,2\n", "line 3: centre x=400.0, y=5.0 is outside the 100 x 80 image"),
    ("1,2,nan\n", "line 1: x, y, r must be finite"),
    ("", "no disks"),
    ("a,b,c\n1,2,3\n", "line 1: expected numbers x,y,r .pixels. .separated by commas"),
])
def test_read_centers_errors_name_file_and_row(tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=f"bad.csv: {message}"):
        read_centers(path, shape=(80, 100))


def test_read_centers_missing_file(tmp_path):
    with pytest.raises(InputError, match="no such centres file"):
        read_centers(tmp_path / "none.csv")
    with pytest.raises(InputError, match="is a directory, not a centres file"):
        read_centers(tmp_path)
    (tmp_path / "bin.csv").write_bytes(b"\xff\xfe\x00\x01")
    with pytest.raises(InputError, match="cannot read centres file .* expected text rows"):
        read_centers(tmp_path / "bin.csv")


def _synthetic_photo(rng, n=25, shape=(400, 500)):
    """Bright filled disks (r 18-30 px) on a dark background, not overlapping, plus noise."""
    centers, radii = [], []
    while len(centers) < n:
        r = rng.uniform(18, 30)
        c = rng.uniform([r, r], [shape[0] - r, shape[1] - r])
        if all(np.hypot(*(c - c2)) > r + r2 + 3 for c2, r2 in zip(centers, radii)):
            centers.append(c)
            radii.append(r)
    image = np.zeros(shape, np.uint8)
    for (row, col), r in zip(centers, radii):
        cv2.circle(image, (int(round(col * 16)), int(round(row * 16))), int(round(r * 16)),
                   180, -1, lineType=cv2.LINE_AA, shift=4)
    noisy = image + rng.normal(0, 8, size=shape)
    return np.clip(noisy, 0, 255) / 255.0, np.array(centers), np.array(radii)


def test_hough_finds_synthetic_disks():
    rng = np.random.default_rng(0)
    image, centers, radii = _synthetic_photo(rng)
    found, found_r = detect_disks(image, radius_range=(15, 33))
    match = match_disks(found, centers, radii, tolerance=0.2)
    assert match.n_matched >= 24 and match.precision >= 0.9
    pairs = match.pairs
    assert np.all(np.abs(found_r[pairs[:, 0]] - radii[pairs[:, 1]]) < 0.2 * radii[pairs[:, 1]])


def test_hough_sensitivity_and_empty():
    rng = np.random.default_rng(1)
    image, centers, radii = _synthetic_photo(rng)
    low = detect_disks(image, radius_range=(15, 33), sensitivity=0.3)[0]
    high = detect_disks(image, radius_range=(15, 33), sensitivity=0.85)[0]
    assert len(low) <= len(high)
    none, none_r = detect_disks(np.zeros((50, 50)), radius_range=(5, 10))
    assert none.shape == (0, 2) and none_r.shape == (0,)


def test_detect_errors():
    with pytest.raises(InputError, match="radius_range"):
        detect_disks(np.zeros((5, 5)), radius_range=(10, 5))
    with pytest.raises(InputError, match="sensitivity"):
        detect_disks(np.zeros((5, 5)), radius_range=(1, 5), sensitivity=1.5)


def test_match_disks_one_to_one():
    ref = np.array([[10.0, 10.0], [10.0, 30.0]])
    rad = np.array([10.0, 10.0])
    found = np.array([[10.5, 10.0], [11.0, 10.5], [10.0, 33.0], [50.0, 50.0]])
    m = match_disks(found, ref, rad, tolerance=0.2)
    assert m.pairs.tolist() == [[0, 0]]  # (10, 33) is 3 px = 0.3 r away
    assert (m.n_found, m.n_reference, m.n_matched) == (4, 2, 1)
    assert m.recall == 0.5 and m.precision == 0.25
    assert match_disks(found, ref, rad, tolerance=0.35).n_matched == 2
    assert match_disks(np.zeros((0, 2)), ref, rad).n_matched == 0


# ----------------------------------------------------------------------------- find_disks


def _packing(rng, shape, a):
    """Polydisperse disks (r 0.78-0.97 a/2) on a jittered triangular lattice of spacing a,
    none overlapping: a dense packing (area fraction about 0.7) with a known truth."""
    centers, radii = [], []
    h = a * np.sqrt(3) / 2
    for i, y in enumerate(np.arange(a / 2, shape[0] - a / 2, h)):
        for x in np.arange(a / 2 + (i % 2) * a / 2, shape[1] - a / 2, a):
            r = a / 2 * rng.uniform(0.78, 0.97)
            slack = 0.7 * (a / 2 - r)
            centers.append(np.array([y, x]) + rng.uniform(-slack, slack, 2))
            radii.append(r)
    return np.array(centers), np.array(radii)


def _draw(shape, centers, radii, rng, *, background, rim, interior, rim_width=0.12,
          blur=1.0, noise=0.02, ss=4):
    """Disks drawn 4x supersampled (a rim of ``rim_width r`` then the interior), averaged to
    pixels, blurred, with Gaussian noise; a pixel centre at distance r is on the edge."""
    big = np.full((shape[0] * ss, shape[1] * ss), background, np.float32)
    for (row, col), r in zip(centers, radii):
        c = (int(round(((col + 0.5) * ss - 0.5) * 16)), int(round(((row + 0.5) * ss - 0.5) * 16)))
        cv2.circle(big, c, int(round(r * ss * 16)), float(rim), -1, cv2.LINE_8, 4)
        cv2.circle(big, c, int(round(r * (1 - rim_width) * ss * 16)), float(interior), -1,
                   cv2.LINE_8, 4)
    img = cv2.resize(big, (shape[1], shape[0]), interpolation=cv2.INTER_AREA).astype(float)
    img = cv2.GaussianBlur(img, (0, 0), blur) if blur else img
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 1)


def _scores(found, centers, radii):
    m = match_disks(found.centers, centers, radii, tolerance=0.2)
    err = found.radii[m.pairs[:, 0]] - radii[m.pairs[:, 1]]
    return m, err


@pytest.mark.parametrize("seed, looks, polarity", [
    (0, dict(background=0.1, rim=0.7, interior=0.7), "bright"),      # evenly lit disks
    (1, dict(background=0.9, rim=0.15, interior=0.5), "dark"),       # light field, dark rim
    (2, dict(background=0.1, rim=0.75, interior=0.55), "auto"),      # bright rim (test.jpg)
])
def test_find_disks_dense_polydisperse_packing(seed, looks, polarity):
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(seed)
    centers, radii = _packing(rng, (230, 300), 34.0)
    image = _draw((230, 300), centers, radii, rng, **looks)
    found = find_disks(image, (11, 22), polarity=polarity)
    m, err = _scores(found, centers, radii)
    assert m.recall >= 0.98 and m.precision >= 0.98, (m.recall, m.precision)
    assert abs(np.median(err)) <= 0.5 and np.percentile(np.abs(err), 90) <= 1.0
    assert found.warning is None and np.all((found.scores > 0) & (found.scores <= 1))
    assert found.polarity == ("bright" if polarity == "auto" else polarity)


def test_find_disks_estimates_the_radius_range():
    from forcetopo.photo import estimate_radius_range, find_disks

    rng = np.random.default_rng(3)
    centers, radii = _packing(rng, (230, 300), 34.0)
    image = _draw((230, 300), centers, radii, rng, background=0.1, rim=0.7, interior=0.7)
    lo, hi = estimate_radius_range(image)
    assert lo < radii.min() and hi > radii.max()
    found = find_disks(image, polarity="bright")
    m, err = _scores(found, centers, radii)
    assert m.recall >= 0.98 and m.precision >= 0.98 and abs(np.median(err)) <= 0.5


def test_find_disks_warns_of_disks_it_cannot_have_found():
    """A disk far larger than the range searched is foreground no found disk covers."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(4)
    centers, radii = _packing(rng, (230, 300), 34.0)
    centers = np.vstack([centers[centers[:, 1] < 150], [[115.0, 225.0]]])
    radii = np.concatenate([radii[:len(centers) - 1], [60.0]])
    image = _draw((230, 300), centers, radii, rng, background=0.1, rim=0.7, interior=0.7)
    found = find_disks(image, (11, 22), polarity="bright")
    assert found.missed_regions >= 1 and "more disks than" in found.warning


def test_find_disks_dark_rim_limit_is_known():
    """A dark refraction rim (0.12 r, about 1.8 px, darker than the background) with a
    narrow gap of background before the neighbours: the edge is taken where the profile
    rises from the rim's trough back halfway to the level beyond it. With a rim not much
    wider than the blur that lands outside the edge: the documented limit (docs/detect.md),
    about 0.1 r large (it was the rim's inner side, 0.14 r small). The test pins it so
    that a change shows."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(5)
    centers, radii = _packing(rng, (230, 300), 34.0)
    image = _draw((230, 300), centers, radii, rng, background=0.35, rim=0.08, interior=0.8)
    found = find_disks(image, (11, 22), polarity="bright")
    m, err = _scores(found, centers, radii)
    assert m.recall >= 0.98 and m.precision >= 0.98
    assert abs(np.median(err)) < 0.12 * radii.mean()


def test_find_disks_empty_and_errors():
    from forcetopo.photo import find_disks

    none = find_disks(np.zeros((60, 60)), (5, 10), polarity="bright")
    assert none.n == 0 and none.centers.shape == (0, 2) and none.warning is None
    with pytest.raises(InputError, match="radius_range"):
        find_disks(np.zeros((20, 20)), (10, 5))
    with pytest.raises(InputError, match="sensitivity"):
        find_disks(np.zeros((20, 20)), (2, 5), sensitivity=1.0)
    with pytest.raises(InputError, match="polarity"):
        find_disks(np.zeros((20, 20)), (2, 5), polarity="up")
    with pytest.raises(InputError, match="shape"):
        find_disks(np.zeros((4, 4, 4)), (2, 5))


# ----------------------------------------------------------------------------- real photos

from pathlib import Path  # noqa: E402

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
STEP09 = DATA / "PeGS2" / "images" / "Step09-0001.jpg"
STEP09_CENTERS = DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt"
real_data = pytest.mark.skipif(not STEP09.exists(), reason="photoelastic data not present")


@real_data
@pytest.mark.parametrize("path, row_shift", [(STEP09, 0.0),
                                             (DATA / "PEGS" / "Step09-0001.jpg", -20.0)])
def test_find_disks_step09_against_pegs2(path, row_shift):
    """The red channel of Step09-0001 (and the PEGS copy, cropped by 20 rows), radius range
    estimated: every PeGS2 disk, none else, radii within 1 px (measured: 29 of 29, median
    |dr| 0.3 px)."""
    from forcetopo.photo import find_disks, read_image, select_channel

    red = select_channel(read_image(path), "red")
    centers, radii = read_centers(STEP09_CENTERS)
    centers[:, 0] += row_shift
    found = find_disks(red)
    m = match_disks(found.centers, centers, radii, tolerance=0.2)
    assert m.recall >= 0.98 and m.precision >= 0.98
    err = found.radii[m.pairs[:, 0]] - radii[m.pairs[:, 1]]
    assert np.median(np.abs(err)) <= 1.0 and found.warning is None


def _mat_disks(path):
    from scipy.io import loadmat

    particles = loadmat(path, squeeze_me=True, struct_as_record=False)["particle"]
    return (np.array([[p.y - 1.0, p.x - 1.0] for p in particles]),
            np.array([float(p.r) for p in particles]))


@real_data
@pytest.mark.parametrize("photo, channel, disks, field", [
    ("PeGS2/images/Step09-0001.jpg", "green", "PeGS2/particles/Step09-0001_centers.txt", "dark"),
    ("PEGS/Step09-0001.jpg", "green", None, "dark"),
    ("PeGS2/images/test.jpg", "red", "PeGS2/particles/test_centers.txt", "dark"),
    ("Gsq_Method/fixed_condition/image.jpg", "luminance",
     "Gsq_Method/fixed_condition/image_preprocessing.mat", "light"),
    ("Gsq_Method/multi-points-compress/Image.jpg", "green",
     "Gsq_Method/multi-points-compress/Image_preprocessing.mat", "light"),
    ("Gsq_Method/static_verification/IMG_0765.jpg", "luminance",
     "Gsq_Method/static_verification/IMG_0765_preprocessing.mat", "light"),
])
def test_field_auto_on_the_real_photos(photo, channel, disks, field):
    from forcetopo.photo import field_evidence, read_image, select_channel

    image = select_channel(read_image(DATA / photo), channel)
    if disks is None:  # the PEGS copy: PeGS2's centres 20 rows up
        centers, radii = read_centers(STEP09_CENTERS)
        centers[:, 0] -= 20
    elif disks.endswith(".mat"):
        centers, radii = _mat_disks(DATA / disks)
    else:
        centers, radii = read_centers(DATA / disks)
    evidence = field_evidence(image, centers, radii)
    assert evidence.field == field, evidence.describe()


@real_data
def test_field_auto_on_the_large_container_with_hough_disks():
    """frame_210 has no reference disks: those the Hough transform finds (measured 1081)."""
    from forcetopo.photo import field_evidence, read_image, select_channel

    image = read_image(DATA / "Gsq_Method" / "large_container_static" / "frame_210.jpg")
    lum = select_channel(image, "luminance")
    centers, radii = detect_disks(lum, radius_range=(20, 40))
    assert len(radii) > 500
    evidence = field_evidence(lum, centers, radii)
    assert evidence.field == "light" and evidence.darker > 0.5, evidence.describe()


_FOUND_FIELD_CASES = [
    # photo, detection channel, photoelastic channel, field, (slow: a photo of > 5 Mpx)
    ("PeGS2/images/Step09-0001.jpg", "red", "green", "dark", False),
    ("PeGS2/images/Step09-0004.jpg", "red", "green", "dark", False),
    ("PEGS/Step09-0001.jpg", "red", "green", "dark", False),
    ("Gsq_Method/fixed_condition/image.jpg", "luminance", "luminance", "light", False),
    ("Gsq_Method/multi-points-compress/Image.jpg", "luminance", "green", "light", False),
    ("Gsq_Method/static_verification/IMG_0765.jpg", "luminance", "luminance", "light", True),
    ("Gsq_Method/large_container_static/frame_210.jpg", "luminance", "luminance", "light",
     True),
    ("PeGS2/images/test.jpg", "red", "red", "dark", True),
]


@real_data
@pytest.mark.parametrize("photo, detect, channel, field", [
    pytest.param(*case[:4], marks=[pytest.mark.slow] if case[4] else [])
    for case in _FOUND_FIELD_CASES])
def test_field_auto_with_the_disks_found_on_every_photo(photo, detect, channel, field):
    """The chain a raw photo goes through (``solve`` without centres): the disks found by
    ``find_disks`` (radius range estimated), then ``--field auto`` from them, on every photo
    of the data set, the large ones (test.jpg 5616 x 3744, frame_210 3840 x 2160, IMG_0765
    4032 x 1788) included. The answer is the photo's known field (its README), and the
    reason printed names the field it chose."""
    from forcetopo.photo import field_evidence, find_disks, read_image, select_channel

    path = DATA / photo
    if not path.exists():
        pytest.skip(f"{photo} not present")
    raw = read_image(path)
    found = find_disks(select_channel(raw, detect))
    assert found.n >= 10
    evidence = field_evidence(select_channel(raw, channel), found.centers, found.radii)
    assert evidence.field == field, evidence.describe()
    assert evidence.describe().startswith(field)
    assert abs(evidence.brighter - evidence.darker) > 0.5, evidence.describe()


# ----------------------------------------------------------------------------- kernels, scales


def test_ransac_circle_recovers_a_circle_among_outliers():
    """60 points on a known circle (noise 0.2 px) and 20 outliers: the circle comes back."""
    from forcetopo.photo._detect_kernels import ransac_circle

    rng = np.random.default_rng(7)
    t = rng.uniform(0, 2 * np.pi, 60)
    y = np.concatenate([40.0 + 17.0 * np.sin(t), rng.uniform(10, 70, 20)])
    x = np.concatenate([-5.0 + 17.0 * np.cos(t), rng.uniform(-35, 25, 20)])
    y[:60] += rng.normal(0, 0.2, 60)
    x[:60] += rng.normal(0, 0.2, 60)
    row, col, r, inliers = ransac_circle(y, x, 1.0, 60, 0)
    assert abs(row - 40) < 0.1 and abs(col + 5) < 0.1 and abs(r - 17) < 0.1
    assert inliers[:60].sum() >= 58 and inliers[60:].sum() <= 3


def test_find_disks_large_disks_found_coarse_and_refined():
    """Disks of radius 35-43 px are found on a reduced image (smallest radius ~16 px) and
    measured again at full resolution: the radii are as exact as at small radii."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(8)
    shape = (420, 480)
    centers, radii = _packing(rng, shape, 90.0)
    image = _draw(shape, centers, radii, rng, background=0.1, rim=0.7, interior=0.7, ss=2)
    found = find_disks(image, (32, 48), polarity="bright")
    m, err = _scores(found, centers, radii)
    assert m.recall >= 0.98 and m.precision >= 0.98, (m.recall, m.precision)
    assert abs(np.median(err)) <= 0.3 and np.percentile(np.abs(err), 90) <= 0.6


def test_find_disks_dim_disks_among_bright_ones():
    """Unloaded disks in a dark field are dim (interior 0.1 over a background of 0.05,
    below the foreground threshold that the bright disks set): they are measured against
    the background beyond their edge and found too."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(9)
    shape = (230, 300)
    centers, radii = _packing(rng, shape, 34.0)
    dim = rng.random(radii.size) < 0.25
    bright = _draw(shape, centers[~dim], radii[~dim], rng, background=0.05, rim=0.7,
                   interior=0.7, noise=0.005)
    faint = _draw(shape, centers[dim], radii[dim], rng, background=0.05, rim=0.2,
                  interior=0.1, noise=0.005)
    image = np.clip(bright + faint - 0.05, 0, 1)
    found = find_disks(image, (11, 22), polarity="bright")
    m, err = _scores(found, centers, radii)
    got = np.zeros(radii.size, bool)
    got[m.pairs[:, 1]] = True
    assert got[dim].mean() >= 0.95 and got[~dim].mean() >= 0.98, (got[dim].mean(),
                                                                   got[~dim].mean())
    assert m.precision >= 0.98 and abs(np.median(err)) <= 0.6


def test_fit_circle_accepts_arcs_on_both_sides_of_the_ray_origin():
    """Edge points on two arcs, one straddling the rays' ±180° direction (150°-210°) and one
    at 300°-330° (the rest of the rim against touching neighbours): the circle is found,
    since the largest gap between its inliers is 120°, far below the 270° of a lone arc."""
    from forcetopo.photo.disk_detection import _ANGLES, _fit_circle

    deg = np.degrees(_ANGLES)
    seen = ((deg >= 150) & (deg <= 210)) | ((deg >= 300) & (deg <= 330))
    true_r = 18.0
    edges = np.where(seen, true_r, np.nan)
    centre = (50.7, 60.2)  # the candidate's centre is the disk's own, 1 px off
    offset = (centre[0] - 50.0, centre[1] - 60.0)
    # distances from the candidate centre to the true circle along each ray
    dr, dc = np.sin(_ANGLES), np.cos(_ANGLES)
    b = dr * offset[0] + dc * offset[1]
    edges = np.where(seen, -b + np.sqrt(b * b - (offset[0] ** 2 + offset[1] ** 2) + true_r ** 2),
                     np.nan)
    fit = _fit_circle(centre, edges, _ANGLES, true_r, 0)
    assert fit is not None
    row, col, r, n_in = fit
    assert abs(row - 50.0) < 0.05 and abs(col - 60.0) < 0.05 and abs(r - true_r) < 0.05
    assert n_in == seen.sum()


def test_find_disks_bright_interior_with_a_dim_rim_band():
    """A detection image in which unloaded material is dim and the interior bright (a render
    with a camera offset: 0.3 at the rim, 0.9 inside, black background) blurred by 1.5 px:
    the steepest descent lies on the inner step, and the radius is taken halfway between the
    background and the dim band, at the true edge (within 0.5 px; it was 1.5 px small)."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(5)
    centers, radii = _packing(rng, (230, 300), 40.0)
    image = _draw((230, 300), centers, radii, rng, background=0.0, rim=0.3, interior=0.9,
                  rim_width=0.25, blur=1.5, noise=0.03)
    found = find_disks(image, (13, 25))
    m, err = _scores(found, centers, radii)
    assert m.recall >= 0.98 and m.precision >= 0.98, (m.recall, m.precision)
    assert abs(np.median(err)) <= 0.5 and np.percentile(np.abs(err), 90) <= 1.0, \
        (np.median(err), np.percentile(np.abs(err), 90))


def test_find_disks_ignores_a_containers_bright_arcs_on_a_black_background():
    """A packing on a black background (exactly 0, as a photo's quantized black) beside a
    container's bright curved edges, with a faint glow (0.01) inside them: circles fitted
    to the arcs, centred in the glow, are not disks (the glow lies 3 % of the way from the
    background to the disks' threshold, dim disks 10 % and more; the noise test alone
    passes it, a black background showing no noise)."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(4)
    shape = (240, 420)
    centers, radii = _packing(rng, (240, 230), 34.0)
    image = _draw(shape, centers, radii, rng, background=0.0, rim=0.7, interior=0.7,
                  noise=0.0)
    haze = np.zeros(shape, np.float32)
    arcs = np.zeros(shape, np.float32)
    for row, col in ((60.0, 320.0), (170.0, 350.0)):
        cv2.circle(haze, (int(col), int(row)), 15, 0.01, -1)
        cv2.ellipse(arcs, (int(col), int(row)), (16, 16), 0.0, 200.0, 360.0, 0.8, 3)
    image = np.round(np.clip(image + haze + arcs, 0, 1) * 255) / 255
    found = find_disks(image, (11, 22), polarity="bright")
    m, _ = _scores(found, centers, radii)
    assert m.recall >= 0.98, m.recall
    assert not np.any(found.centers[:, 1] > 250), found.centers[found.centers[:, 1] > 250]


def test_plausible_keeps_a_bidisperse_packings_small_disks():
    """The disks a weakly seen circle is compared with are the packing's smallest sure
    ones: in a bidisperse packing (r 50 and 74 px, as Step09) a weakly seen small disk stays;
    a weakly seen circle well below the small disks (fitted inside one) and a circle centred
    outside the image go."""
    from forcetopo.photo.disk_detection import FoundDisks, _plausible

    rng = np.random.default_rng(3)
    radii = np.r_[np.full(10, 74.0), np.full(10, 50.0), 50.0, 30.0, 74.0]
    radii = radii + rng.normal(0, 0.3, radii.size)
    scores = np.r_[np.full(20, 0.7), 0.2, 0.3, 0.6]
    centers = rng.uniform(100, 800, (radii.size, 2))
    centers[-1] = (-20.0, 400.0)                        # centred above the image
    found = FoundDisks(centers, radii, scores, (40.0, 120.0), "bright", 0.5)
    kept = _plausible(found, (900, 900))
    assert kept.n == radii.size - 2
    assert radii[20] in kept.radii and radii[21] not in kept.radii
    assert not np.any(kept.centers[:, 0] < 0)


def _crystal(shape, r, gap=0.3):
    """A triangular crystal of touching disks of radius ``r`` (spacing ``2 r + gap``)."""
    a = 2 * r + gap
    centers = [(y, x) for i, y in enumerate(np.arange(r + 2, shape[0] - r - 2, a * np.sqrt(3) / 2))
               for x in np.arange(r + 2 + (i % 2) * a / 2, shape[1] - r - 2, a)]
    return np.array(centers, dtype=float), np.full(len(centers), float(r))


def _completion_case(hidden, removed=()):
    """A blurred crystal (r 15 px, blur 2.5 px: the pores between touching disks are
    closed), the found disks given as the truth without ``hidden`` and ``removed`` (which
    is not drawn either: a real hole), and :func:`_completed` run on it."""
    from forcetopo.photo.disk_detection import (FoundDisks, _blurred, _completed,
                                                _normalised, _otsu)

    rng = np.random.default_rng(7)
    shape = (200, 260)
    centers, radii = _crystal(shape, 15.0)
    drawn = np.setdiff1d(np.arange(len(radii)), removed)
    image = _draw(shape, centers[drawn], radii[drawn], rng, background=0.0, rim=0.6,
                  interior=0.6, blur=2.5, noise=0.03)
    full = _blurred(_normalised(image, "bright"), 1.0).astype(np.float64)
    threshold = _otsu(full)
    given = np.setdiff1d(drawn, hidden)
    found = FoundDisks(centers[given], radii[given], np.full(given.size, 0.6), (10.0, 22.0),
                       "bright", threshold)
    contrast = float(np.median(full[full > threshold]) - np.median(full[full <= threshold]))
    done = _completed(found, full, contrast, float(np.median(full[full <= threshold])), 1.0, 0)
    return centers, radii, done


def test_completed_finds_disks_enclosed_by_found_neighbours():
    """Disks inside a crystal whose pores the blur closed show their rays no edge; their
    found neighbours (touching at the sum of the radii) give it: the hidden disks are found
    at their centres (within 1 px) and radii (within 1 px), and nothing else is added."""
    centers, radii, done = _completion_case(hidden=[9, 10, 16])
    m, err = _scores(done, centers, radii)
    assert m.recall == 1.0 and done.n == len(radii), (m.recall, done.n, len(radii))
    for k in (9, 10, 16):
        d = np.hypot(*(done.centers - centers[k]).T)
        j = np.argmin(d)
        assert d[j] < 1.0 and abs(done.radii[j] - radii[k]) < 1.0, (k, d[j], done.radii[j])


def test_completed_leaves_a_real_hole_empty():
    """A vacancy in the crystal (the disk not drawn: background inside) is not filled."""
    centers, radii, done = _completion_case(hidden=[], removed=[10])
    assert done.n == len(radii) - 1
    assert np.min(np.hypot(*(done.centers - centers[10]).T)) > 10.0


def test_completed_keeps_no_circle_centred_outside_the_image():
    """Every circle out of the completion has its centre inside the image (as _plausible
    asks of the found ones): a circle centred above the image among those given goes, the
    disks inside stay."""
    from forcetopo.photo.disk_detection import (FoundDisks, _blurred, _completed,
                                                _normalised, _otsu)

    rng = np.random.default_rng(7)
    shape = (200, 260)
    centers, radii = _crystal(shape, 15.0)
    image = _draw(shape, centers, radii, rng, background=0.0, rim=0.6, interior=0.6,
                  blur=2.5, noise=0.03)[21:]
    centers = centers - [21.0, 0.0]                     # the first row centred at row -4
    full = _blurred(_normalised(image, "bright"), 1.0).astype(np.float64)
    threshold = _otsu(full)
    scores = np.where(centers[:, 0] < 0, 0.3, 0.6)
    found = FoundDisks(centers, radii, scores, (10.0, 22.0), "bright", threshold)
    back = float(np.median(full[full <= threshold]))
    done = _completed(found, full, float(np.median(full[full > threshold])) - back, back,
                      1.0, 0)
    assert np.all(done.centers[:, 0] >= -0.5) and np.all(done.centers[:, 1] >= -0.5)
    m, _ = _scores(done, centers[centers[:, 0] >= 0], radii[centers[:, 0] >= 0])
    assert m.recall == 1.0 and done.n == np.count_nonzero(centers[:, 0] >= 0)


def _masked_out_warning(image, found, drop):
    """The uncovered regions counted as find_disks counts them, with the found disks
    ``drop`` masked out of the result."""
    from forcetopo.photo.disk_detection import _blurred, _normalised, _uncovered

    full = _blurred(_normalised(image, found.polarity), 1.0).astype(np.float64)
    keep = np.setdiff1d(np.arange(found.n), drop)
    return (_uncovered(full, found, found.centers, found.radii),
            _uncovered(full, found, found.centers[keep], found.radii[keep]))


def test_warning_counts_disks_masked_out_of_the_found_ones():
    """The photo plainly holds the disks masked out of the found set: each one well inside
    the image, apart from the others, is one uncovered region of the warning's count."""
    from forcetopo.photo import find_disks

    rng = np.random.default_rng(5)
    centers, radii = _packing(rng, (230, 300), 34.0)
    image = _draw((230, 300), centers, radii, rng, background=0.1, rim=0.7, interior=0.7)
    found = find_disks(image, (11, 22), polarity="bright")
    assert found.warning is None
    drop = []
    for k in np.flatnonzero(np.all((found.centers > 40) & (found.centers < [190, 260]), axis=1)):
        if all(np.hypot(*(found.centers[k] - found.centers[j])) > 70 for j in drop):
            drop.append(k)
    assert len(drop) >= 3
    full_count, masked_count = _masked_out_warning(image, found, drop)
    assert full_count == 0 and masked_count == len(drop)


@pytest.mark.slow
def test_warning_counts_disks_masked_out_on_step09():
    """The same on a real photo (PeGS2's Step09-0001, red): three disks masked out of the
    29 found are three uncovered regions."""
    from pathlib import Path

    from forcetopo.photo import find_disks, read_image, select_channel

    path = (Path(__file__).parents[2] / "shared" / "data" / "photoelastic" / "PeGS2"
            / "images" / "Step09-0001.jpg")
    if not path.exists():
        pytest.skip("the PeGS2 photos are not present")
    red = select_channel(read_image(path), "red")
    found = find_disks(red, polarity="bright")
    assert found.warning is None
    height, width = red.shape
    inner = np.flatnonzero((found.centers[:, 0] - found.radii > 0.1 * height)
                           & (found.centers[:, 0] + found.radii < 0.9 * height)
                           & (found.centers[:, 1] - found.radii > 0.1 * width)
                           & (found.centers[:, 1] + found.radii < 0.9 * width))
    drop = inner[[0, inner.size // 2, -1]]
    full_count, masked_count = _masked_out_warning(red, found, drop)
    assert full_count == 0 and masked_count == 3


def _three_level_disks(rng, shape, centers, radii, *, background=0.05, dim=0.35, bright=0.8,
                       blur=1.5, noise=0.03, ss=4):
    """Disks of a dim unloaded level with a bright part (radius 0.7 r, moved 0.25 r in a
    random direction: a fringe pattern that does not reach the rim all round), on a darker
    background, drawn supersampled, blurred and noisy."""
    big = np.full((shape[0] * ss, shape[1] * ss), background, np.float32)
    for (row, col), r in zip(centers, radii):
        a = rng.uniform(0, 2 * np.pi)
        for (y, x), rr, level in (((row, col), r, dim),
                                  ((row + 0.25 * r * np.sin(a), col + 0.25 * r * np.cos(a)),
                                   0.7 * r, bright)):
            c = (int(round(((x + 0.5) * ss - 0.5) * 16)), int(round(((y + 0.5) * ss - 0.5) * 16)))
            cv2.circle(big, c, int(round(rr * ss * 16)), float(level), -1, cv2.LINE_8, 4)
    img = cv2.resize(big, (shape[1], shape[0]), interpolation=cv2.INTER_AREA).astype(float)
    img = cv2.GaussianBlur(img, (0, 0), blur)
    return np.clip(img + rng.normal(0, noise, img.shape), 0, 1)


def test_dim_level_between_the_thresholds():
    """Bright fringes over dim unloaded material on a darker background: above the upper of
    the two thresholds the level between them is the material's dim level and the one below
    the lower threshold the background (the drawn 0.35 and 0.05); at the lower threshold there
    is none."""
    from forcetopo.photo.disk_detection import _blurred, _dim_level, _thresholds

    rng = np.random.default_rng(8)
    centers, radii = _packing(rng, (230, 300), 34.0)
    image = _blurred(_three_level_disks(rng, (230, 300), centers, radii), 1.0)
    lower, upper = sorted(_thresholds(image))
    floor, background = _dim_level(image, upper)
    assert abs(floor - 0.35) < 0.04 and abs(background - 0.05) < 0.03, (floor, background)
    assert np.isnan(_dim_level(image, lower)[0])


def _polish_case(blur, seed=11):
    """A dense polydisperse packing (r 13-16.5 px) blurred by ``blur`` px, given as found
    disks with every third one moved by 3.5 px in a random direction and its radius 1 px
    off, and :func:`_polished` run on it: ``(centers, radii, moved, polished)``."""
    from forcetopo.photo.disk_detection import FoundDisks, _blurred, _normalised, _otsu, _polished

    rng = np.random.default_rng(seed)
    shape = (230, 300)
    centers, radii = _packing(rng, shape, 34.0)
    image = _draw(shape, centers, radii, rng, background=0.1, rim=0.7, interior=0.7,
                  blur=blur, noise=0.03)
    full = _blurred(_normalised(image, "bright"), 1.0).astype(np.float64)
    threshold = _otsu(full)
    moved = np.arange(0, len(radii), 3)
    angle = rng.uniform(0, 2 * np.pi, moved.size)
    given_c, given_r = centers.copy(), radii.copy()
    given_c[moved] += 3.5 * np.column_stack([np.sin(angle), np.cos(angle)])
    given_r[moved] += rng.choice([-1.0, 1.0], moved.size)
    scores = np.where(np.isin(np.arange(len(radii)), moved), 0.4, 0.7)
    found = FoundDisks(given_c, given_r, scores, (10.0, 22.0), "bright", threshold)
    back = float(np.median(full[full <= threshold]))
    done = _polished(found, full, float(np.median(full[full > threshold])) - back, back, 1.0)
    return centers, radii, moved, done


@pytest.mark.parametrize("blur", [1.0, 2.0])
def test_polished_puts_misplaced_disks_back_on_their_edges(blur):
    """Disks placed 3.5 px (a quarter of a radius) off their centres, radii 1 px off, are
    moved back to within 1 px (median 0.5 px) of the truth and their radii to within 1 px;
    the disks placed right stay within 1 px (the final grid's step is 0.04 r, 0.6 px)."""
    centers, radii, moved, done = _polish_case(blur)
    assert done.n == len(radii)
    # the result is sorted by row then column: match it back to the truth
    d = np.hypot(done.centers[:, None, 0] - centers[None, :, 0],
                 done.centers[:, None, 1] - centers[None, :, 1])
    j = np.argmin(d, axis=0)
    dist = d[j, np.arange(len(radii))]
    assert len(set(j)) == len(radii)
    right = np.setdiff1d(np.arange(len(radii)), moved)
    assert np.max(dist[moved]) < 1.0 and np.median(dist[moved]) < 0.5, dist[moved]
    assert np.max(dist[right]) < 1.0, np.sort(dist[right])[-5:]
    assert np.max(np.abs(done.radii[j] - radii)) < 1.0


def test_polished_leaves_large_disks_alone():
    """Disks of a photo whose smallest radius is 32 px or more keep the rays' circles."""
    from forcetopo.photo.disk_detection import FoundDisks, _polished

    rng = np.random.default_rng(2)
    found = FoundDisks(rng.uniform(50, 150, (4, 2)), np.full(4, 40.0), np.full(4, 0.4),
                       (35.0, 60.0), "bright", 0.5)
    assert _polished(found, rng.uniform(0, 1, (200, 200)), 0.5, 0.1, 1.0) is found
