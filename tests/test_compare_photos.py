"""forcetopo.compare.photos: a photo's disks, f̄ and Betti curves on the simulation's axes.

Independent expectations: hand-made photos whose per-disk G² is known (each disk carries a
linear intensity ramp, whose squared gradient is the slope², so f̄ = slope²/<slope²>), B0
counted by hand from which disks touch; and a photo rendered from a simulated snapshot
(F̄ as the ramp's slope²), whose curves must be those the ensemble measured for that snapshot
and whose best ρ must be the snapshot's.
"""

import numpy as np
import pytest

from forcetopo.compare import (
    compare_photo,
    disk_betti_curves,
    photo_curves,
    photo_disks,
    read_simulated_curves,
)
from forcetopo.errors import FormatError, InputError

PX = 100.0  # pixels per d_ave of the rendered snapshot photos
DRAWN = 0.94  # snapshot photos: disks drawn at this fraction of their radius (no overlaps)


def write_ramp_photo(path, shape, centers, radii, slopes):
    """A 16-bit grey PNG: background 0.5, disk k = 0.5 + slopes[k] * (col - col_k).

    Returns the (row, col) centres and radii as arrays. ``G² = slope²`` inside a disk
    (a linear intensity; the blur keeps it linear away from the rim), and exactly 0 for a
    disk of slope 0, which is the background level (no rim)."""
    import cv2

    centers = np.asarray(centers, dtype=float)
    radii = np.asarray(radii, dtype=float)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    image = np.full(shape, 0.5)
    for (r0, c0), r, a in zip(centers, radii, slopes):
        inside = (rows - r0) ** 2 + (cols - c0) ** 2 <= r * r
        image[inside] = 0.5 + a * (cols[inside] - c0)
    assert image.min() >= 0 and image.max() <= 1
    cv2.imwrite(str(path), np.round(image * 65535).astype(np.uint16))
    return centers, radii


def render_snapshot(snap, path, px=PX):
    """Paint a snapshot as a photo: disk k with a ramp of slope ∝ sqrt(F̄_k), drawn at
    ``DRAWN`` of its radius so that overlapping disks do not cut into each other's ramps
    inside the averaging radius (0.9 r). Returns the (row, col) centres, radii [pixels] and
    F̄."""
    pos, rad, fbar = snap.positions, snap.radii, snap.normalized_force
    lo = pos.min(axis=0) - rad.max() - 1
    hi = pos.max(axis=0) + rad.max() + 1
    shape = (int(np.ceil((hi[1] - lo[1]) * px)), int(np.ceil((hi[0] - lo[0]) * px)))
    centers = np.column_stack([(hi[1] - pos[:, 1]) * px, (pos[:, 0] - lo[0]) * px])
    slopes = 0.3 / (px * np.sqrt(fbar.max())) * np.sqrt(fbar)
    write_ramp_photo(path, shape, centers, DRAWN * rad * px, slopes)
    return centers, rad * px, fbar


# Five disks of radius 20 px: 0-1-2 a touching chain, 3 and 4 apart. slope² 3, 1, 3, 2, 0
# -> f̄ = slope² / 1.8 = 1.667, 0.556, 1.667, 1.111, 0.
HAND_CENTERS = [(40, 40), (40, 80), (40, 120), (110, 40), (110, 140)]
HAND_SLOPES = 0.008 * np.sqrt([3, 1, 3, 2, 0])
HAND_FBAR = np.array([3, 1, 3, 2, 0]) / 1.8
# components of the disks with f̄ > t, by hand:
#   t = 0:   {0,1,2}, {3}         (4 has f̄ = 0)          -> 2
#   t = 0.8: {0}, {2}, {3}        (1 drops: the chain breaks) -> 3
#   t = 1.3: {0}, {2}                                      -> 2
#   t = 2.0: none                                          -> 0
HAND_T = np.array([0.0, 0.8, 1.3, 2.0])
HAND_B0 = np.array([2, 3, 2, 0])


@pytest.fixture
def hand_photo(tmp_path):
    path = tmp_path / "hand.png"
    centers, radii = write_ramp_photo(path, (160, 180), HAND_CENTERS, [20.0] * 5, HAND_SLOPES)
    return path, centers, radii


def test_hand_photo_fbar_is_slope_squared_over_its_mean(hand_photo):
    path, centers, radii = hand_photo
    disks = photo_disks(path, disks=(centers, radii), clip=1.0)
    assert disks.n == 5
    np.testing.assert_allclose(disks.f_bar, HAND_FBAR, atol=0.03)
    assert disks.f_bar[4] == pytest.approx(0.0, abs=1e-6)
    assert disks.contacts.tolist() == [[0, 1], [1, 2]]
    assert disks.pixels_per_diameter == pytest.approx(40.0)


@pytest.mark.parametrize("resolution", [10.0, 25.0, None])
def test_hand_photo_b0_is_the_hand_count(hand_photo, resolution):
    path, centers, radii = hand_photo
    disks = photo_disks(path, disks=(centers, radii), clip=1.0)
    curves = disk_betti_curves(disks, HAND_T, resolution=resolution)
    assert curves.b0.tolist() == HAND_B0.tolist()
    np.testing.assert_allclose(curves.per_disk("b0"), HAND_B0 / 5)
    assert curves.b1.tolist() == [0, 0, 0, 0]  # a chain and lone disks: no loop
    assert curves.repainted == (resolution is not None)
    assert curves.resolution == pytest.approx(40.0 if resolution is None else resolution)


def test_ring_of_disks_has_one_hole_at_every_resolution(tmp_path):
    # 8 disks of radius 15 px touching around a circle: one hole (inner area >> 0.05 d²)
    # until the weakest disk (f̄ below the threshold) opens it.
    angles = np.arange(8) * 2 * np.pi / 8
    ring = 15.0 / np.sin(np.pi / 8)  # neighbours exactly touching
    centers = np.column_stack([100 + ring * np.sin(angles), 100 + ring * np.cos(angles)])
    slopes = 0.01 * np.sqrt(np.r_[[1.0] * 7, 0.2])   # f̄ of disk 7 = 0.2 / 7.2 * 8 = 0.222
    path = tmp_path / "ring.png"
    write_ramp_photo(path, (200, 200), centers, [15.0] * 8, slopes)
    disks = photo_disks(path, disks=(centers, np.full(8, 15.0)), clip=1.0)
    for resolution in (10.0, None):
        c = disk_betti_curves(disks, [0.0, 0.5, 2.0], resolution=resolution)
        assert c.b0.tolist() == [1, 1, 0]
        assert c.b1.tolist() == [1, 0, 0]


def test_photo_curves_reads_a_centres_csv_one_based(hand_photo, tmp_path):
    path, centers, radii = hand_photo
    csv = tmp_path / "hand_centers.txt"
    csv.write_text("".join(f"{c + 1},{r + 1},20\n" for r, c in centers))  # x = col, 1-based
    disks, curves = photo_curves(path, HAND_T, centers=csv, clip=1.0)
    np.testing.assert_allclose(disks.centers, centers)
    assert curves.b0.tolist() == HAND_B0.tolist()


def test_photo_disks_errors(hand_photo, tmp_path):
    path, centers, radii = hand_photo
    with pytest.raises(InputError, match="detector='hough' needs radius_range="):
        photo_disks(path, detector="hough")
    with pytest.raises(InputError, match="give the disks one way"):
        photo_disks(path, disks=(centers, radii), radius_range=(10, 30))
    with pytest.raises(InputError, match="no such file"):
        photo_disks(tmp_path / "missing.png", disks=(centers, radii))
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 20)
    with pytest.raises(FormatError):
        photo_disks(bad, disks=(centers, radii))
    blank = tmp_path / "blank.png"
    write_ramp_photo(blank, (160, 180), HAND_CENTERS, [20.0] * 5, np.zeros(5))  # uniform
    with pytest.raises(InputError, match="every disk has G\\^2 = 0"):
        photo_disks(blank, disks=(centers, radii), clip=1.0)
    with pytest.raises(InputError, match="no disks detected"):
        photo_disks(blank, radius_range=(60, 70), detector="hough")
    with pytest.raises(InputError, match="cannot estimate the disks' radius"):
        photo_disks(blank)


# ----------------------------------------------------------------- from a simulated snapshot


@pytest.fixture(scope="module")
def poly_static(tiny_reproduction):
    return tiny_reproduction / "systems" / "poly-static"


def _snapshot(run_file, target):
    from forcetopo.io import iter_snapshots

    snaps = [s for s in iter_snapshots(run_file) if s.kind == "rho"]
    return min(snaps, key=lambda s: abs(s.rho_target - target))


# up to rho = 0.86: denser snapshots of the fast-compressed fixture overlap by more than 8 % of
# a diameter, where disks drawn at DRAWN of their radius cut into their neighbours' averaging
# radius (0.9 r) and the photo's G^2 no longer is its own disk's
@pytest.mark.parametrize("target", [0.75, 0.8, 0.85, 0.86])
def test_photo_of_a_snapshot_has_its_curves_and_picks_its_rho(poly_static, tmp_path, target):
    from forcetopo.ensemble import read_realization_measures
    from forcetopo.raster import JOIN_GAP

    snap = _snapshot(poly_static / "r0000.h5", target)
    path = tmp_path / "snapshot.png"
    centers, radii, fbar = render_snapshot(snap, path)
    sim = read_simulated_curves(poly_static)
    # the simulation joins disks within JOIN_GAP pixels at its 10 px/d_ave: the same gap here
    tolerance = JOIN_GAP / sim.resolution * PX / radii.mean()
    c = compare_photo(sim, path, disks=(centers, radii), clip=1.0, blur=0.0,
                      contact_tolerance=tolerance, quantities=("b0",))
    np.testing.assert_allclose(c.disks.f_bar, fbar, rtol=0.02, atol=1e-3)  # G² = slope²
    # the curves the ensemble measured for this snapshot (measured: identical; a pixel may
    # differ, as the photo's d_ave is its own mean diameter)
    measures = read_realization_measures(poly_static / "r0000.measures.h5")
    k = int(np.argmin(np.abs(measures.rho_target - snap.rho_target)))
    window = sim.thresholds <= 3
    assert np.max(np.abs(c.curves.b0 - measures.values["b0"][k])[window]) <= 1
    assert np.max(np.abs(c.curves.b1 - measures.values["b1"][k])[window]) <= 1
    # ... so its own ρ fits as well as the best one, within the ensemble's spread
    own = int(np.argmin(np.abs(c.profile.rho - snap.rho_target)))
    assert c.profile.d[own] <= c.match.distance + c.match.spread
    assert abs(c.match.rho_best - snap.rho_target) <= 0.02 + 1e-9
    assert c.match.rho_low <= snap.rho_target <= c.match.rho_high
    both = compare_photo(sim, path, disks=(centers, radii), clip=1.0, blur=0.0,
                         contact_tolerance=tolerance, quantities=("b0", "b1"))
    assert both.match.rho_low <= snap.rho_target <= both.match.rho_high
