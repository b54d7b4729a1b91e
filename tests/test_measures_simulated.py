"""snapshot_measures on a real (tiny, fast) compression: physical and structural invariants."""

import numpy as np
import pytest

from forcetopo.measures import MEASURE_KEYS, friction_of, snapshot_measures

from run_cases import compressed_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return compressed_run(tmp_path_factory.mktemp("measures") / "run.h5", "poly-static",
                          n=150, vc=2e-3, seed=3)


def test_invariants_along_a_compression(run):
    friction = friction_of(run.config)
    assert friction == "static"
    rows = [snapshot_measures(s, friction=friction) for s in run.snapshots]
    assert len(rows) > 20
    for snap, m in zip(run.snapshots, rows):
        assert set(m) == set(MEASURE_KEYS)
        # the image joins every contact (and gaps below a pixel): never more components
        assert np.all(m["b0"] <= m["b0_network"])
        assert np.all(m["b0_network"] <= m["np"])
        assert np.all(np.diff(m["np"]) <= 0)
        # spanning is only lost as the threshold grows
        for key in ("spans_x", "spans_y"):
            s = m[key].astype(int)
            assert np.all(np.diff(s) <= 0)
        # what is left after rattler removal has at least 2 contacts per disk (static)
        assert float(m["z_no_rattlers"]) >= 2.0 or np.isnan(m["z_no_rattlers"])
        inside = np.mean(snap.normalized_force <= 6.0)  # F̄ beyond the last bin edge is out
        assert np.sum(m["pdf"] * 0.05) == pytest.approx(inside)
    first, last = rows[0], rows[-1]
    assert float(last["z"]) > 3.0 > float(first["z"])
    assert last["spans_x"][0] and last["spans_y"][0]  # a jammed packing spans at F = 0
    assert not first["spans_x"][0] and not first["spans_y"][0]
