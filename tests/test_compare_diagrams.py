"""``compare --metric``: a photo of a snapshot is placed at that snapshot's ρ by its diagrams."""

import subprocess
import sys

import numpy as np
import pytest
from test_cli_compare import (  # noqa: F401 (fixtures)
    _read,
    compare_snapshot_photo,
    poly_static,
    snapshot_photo,
)

from forcetopo.compare import read_simulated_curves
from forcetopo.compare.diagrams import diagram_profile, simulated_diagrams
from forcetopo.compare.photos import photo_disks
from forcetopo.errors import InputError
from forcetopo.homology import diagram_distance


@pytest.mark.parametrize("metric, name", [("bottleneck", "bottleneck"), ("wasserstein", "w2")])
def test_the_photo_is_closest_to_its_own_snapshot(poly_static, snapshot_photo, metric,  # noqa: F811
                                                  name):
    photo, tolerance, rho = snapshot_photo
    sim = read_simulated_curves(poly_static)
    disks = photo_disks(photo, centers=str(photo.parent / "snap085_centers.txt"), clip=1.0,
                        blur=0.0, contact_tolerance=float(tolerance))
    p = diagram_profile(disks, sim.source, metric=metric, resolution=sim.resolution)
    assert p.rho_best == pytest.approx(rho, abs=0.005 + 1e-9)
    k = int(np.argmin(np.abs(p.rho - rho)))
    assert p.d[k] == pytest.approx(np.hypot(p.d_pd0[k], p.d_pd1[k]))
    # D is the distance to the simulated diagrams of realization 0 at that rho
    run, rhos, sims = simulated_diagrams(sim.source, sim.resolution)
    assert run.endswith("r0000.h5") and np.array_equal(rhos, p.rho)
    from forcetopo.compare.diagrams import photo_diagrams

    mine = photo_diagrams(disks, sim.resolution)
    assert p.d_pd1[k] == pytest.approx(diagram_distance(mine.holes, sims[k].holes, name))
    # far from the photo's rho the diagrams are farther
    assert p.d[k] < np.median(p.d)


def test_cli_metric_writes_the_columns_and_the_plot(poly_static, snapshot_photo,  # noqa: F811
                                                    tmp_path):
    photo, _, rho = snapshot_photo
    out = tmp_path / "out"
    proc = compare_snapshot_photo(poly_static, snapshot_photo, out, "--metric", "wasserstein")
    assert proc.returncode == 0, proc.stderr
    row = _read(out / "compare.csv")[0]
    assert row["metric"] == "wasserstein"
    assert abs(float(row["rho_best_diagrams"]) - rho) <= 0.005 + 1e-9
    rows = _read(out / "compare-distances.csv")
    filled = [r for r in rows if r["d_diagrams"]]
    assert len(filled) >= len(rows) - 1 and all(float(r["d_diagrams"]) >= 0 for r in filled)
    assert (out / "plots" / "snap085.png").stat().st_size > 1000
    # without --metric the columns are there and empty
    proc = subprocess.run(
        [sys.executable, "-m", "forcetopo", "compare", str(poly_static), str(photo),
         "--centers", str(photo.parent / "{stem}_centers.txt"), "--no-plots",
         "--out", str(tmp_path / "plain")], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert _read(tmp_path / "plain" / "compare.csv")[0]["metric"] == ""


def test_an_ensemble_without_run_files_says_so(tmp_path, poly_static, snapshot_photo):  # noqa: F811
    import shutil

    bare = tmp_path / "bare"
    bare.mkdir()
    shutil.copy(poly_static / "summary.h5", bare / "summary.h5")
    photo, tolerance, _ = snapshot_photo
    disks = photo_disks(photo, centers=str(photo.parent / "snap085_centers.txt"))
    with pytest.raises(InputError, match="run files"):
        diagram_profile(disks, str(bare), metric="bottleneck", resolution=10.0)
    with pytest.raises(InputError, match="--metric"):
        diagram_profile(disks, str(poly_static), metric="w3", resolution=10.0)
