"""Persistence measures of snapshots along a real (tiny, fast) compression."""

import numpy as np
import pytest
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from forcetopo.homology import (
    betti_curve,
    count_persistent,
    diagram_distance,
    snapshot_interaction_complex,
    total_persistence,
)
from forcetopo.measures import (
    DEFAULT_THRESHOLDS,
    PERSISTENCE_KEYS,
    CompressionDiagrams,
    friction_of,
    snapshot_diagrams,
    snapshot_measures,
)
from forcetopo.raster import snapshot_image

from run_cases import compressed_run


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    return compressed_run(tmp_path_factory.mktemp("persistence") / "run.h5", "poly-kinetic",
                          n=120, vc=2e-3, seed=4)


def _alive(diagram, t):
    return int(np.sum((diagram[:, 1] <= t) & (t < diagram[:, 0])))


def test_measures_follow_the_diagrams_along_a_compression(run):
    friction = friction_of(run.config)
    follow = CompressionDiagrams()
    snaps = [s for s in run.snapshots if s.kind == "rho"]
    assert len(snaps) > 10
    previous = None
    for k, snap in enumerate(snaps):
        m = snapshot_measures(snap, friction=friction, compression=follow)
        d = snapshot_diagrams(snap)
        for key in PERSISTENCE_KEYS:
            assert key in m
        for cx in ("digital", "interaction"):
            for pd in ("pd0", "pd1"):
                dia = d.diagram(cx, pd)
                assert np.all(np.isfinite(dia)) and np.all(dia[:, 0] > dia[:, 1])
                assert float(m[f"tp_{pd}_{cx}"]) == pytest.approx(total_persistence(dia))
                np.testing.assert_array_equal(m[f"persistent_{pd}_{cx}"],
                                              count_persistent(dia, DEFAULT_THRESHOLDS))
                for metric in ("w1",):
                    value = float(m[f"change_{metric}_{pd}_{cx}"])
                    if previous is None:
                        assert np.isnan(value)
                    else:
                        assert value == pytest.approx(
                            diagram_distance(previous.diagram(cx, pd), dia, metric), rel=1e-9)
                        assert value >= 0
        previous = d
    # without a compression to follow there is no rate of change
    m = snapshot_measures(snaps[-1], friction=friction)
    assert np.isnan(float(m["change_w1_pd1_interaction"]))


def test_digital_pd0_counts_the_image_components(run):
    """Pairs alive at t are the image's B0 (essential class dying at 0 included)."""
    t = np.array([0.0, 0.3, 1.0, 1.7])
    for snap in run.snapshots[::5]:
        image = snapshot_image(snap).image
        curve = betti_curve(image, t)
        d = snapshot_diagrams(snap, image=image)
        assert [_alive(d.digital.components, x) for x in t] == curve.b0.tolist()
        assert [_alive(d.digital.holes, x) for x in t] == curve.b1_raw.tolist()


def test_interaction_pd0_counts_the_strong_network_components(run):
    """Pairs alive at t are the components of the graph of contacts with f̄ > t (scipy)."""
    for snap in run.snapshots[::5]:
        c = snapshot_interaction_complex(snap)
        d = snapshot_diagrams(snap)
        for t in (0.0, 0.5, 1.0, 2.0):
            keep = c.edge_values > t
            e = c.edges[keep]
            n_in = np.unique(e).size
            if n_in == 0:
                assert _alive(d.interaction.components, t) == 0
                continue
            g = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(c.n_vertices,) * 2)
            n_comp = connected_components(g, directed=False)[0] - (c.n_vertices - n_in)
            assert _alive(d.interaction.components, t) == n_comp
