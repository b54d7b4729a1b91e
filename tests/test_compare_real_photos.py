"""forcetopo.compare on the real photos of ../shared/data/photoelastic (skipped when absent).

Expectations: the numbers of forcetopo analyze on the same photo (docs/analyze.md: 29 disks,
B0 = 1 at t = 0, 3 at F̄ = 1.25), invariance of the result under cropping (PEGS's
Step09-0001.jpg is PeGS2's cut by 20 rows at top and bottom) and of B0 under repainting."""

from pathlib import Path

import numpy as np
import pytest

from forcetopo.compare import compare_photo, disk_betti_curves, read_simulated_curves

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
STEP09 = DATA / "PeGS2" / "images" / "Step09-0001.jpg"
STEP09_CENTERS = DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt"
STEP09_CROPPED = DATA / "PEGS" / "Step09-0001.jpg"

pytestmark = pytest.mark.skipif(not STEP09.exists(), reason="photoelastic data not present")


@pytest.fixture(scope="module")
def sim(tiny_reproduction):
    return read_simulated_curves(tiny_reproduction / "systems" / "poly-static")


@pytest.fixture(scope="module")
def step09(sim):
    return compare_photo(sim, STEP09, channel="green", centers=STEP09_CENTERS)


def test_step09_curves(step09, sim):
    c = step09
    assert c.curves.n_disks == 29 and c.disks.field == "dark"
    t = sim.thresholds
    assert c.curves.b0[t == 0][0] == 1
    assert c.curves.b0[np.isclose(t, 1.26)][0] == 3  # forcetopo analyze: 3 at F̄ = 1.25
    assert c.curves.b0[t > 2.92].max() == 0  # the largest f̄ is 2.91
    np.testing.assert_allclose(c.curves.per_disk("b0"), c.curves.b0 / 29)
    # B0 does not depend on the resolution the disks are painted at
    native = disk_betti_curves(c.disks, t, resolution=None)
    assert native.b0.tolist() == c.curves.b0.tolist()
    assert c.profile.d.shape == sim.rho.shape
    assert c.match.rho_low <= c.match.rho_best <= c.match.rho_high


def test_cropping_the_photo_changes_nothing(step09, sim, tmp_path):
    if not STEP09_CROPPED.exists():
        pytest.skip("PEGS/Step09-0001.jpg not present")
    rows = np.loadtxt(STEP09_CENTERS, delimiter=",")
    shifted = tmp_path / "centers.txt"
    np.savetxt(shifted, np.column_stack([rows[:, 0], rows[:, 1] - 20, rows[:, 2]]),
               delimiter=",")
    cropped = compare_photo(sim, STEP09_CROPPED, channel="green", centers=shifted)
    np.testing.assert_allclose(cropped.disks.f_bar, step09.disks.f_bar, rtol=1e-9)
    assert cropped.curves.b0.tolist() == step09.curves.b0.tolist()
    assert cropped.curves.b1.tolist() == step09.curves.b1.tolist()
    assert cropped.match == step09.match
