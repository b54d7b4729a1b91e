"""snapshot_measures: the contract's keys, dtypes and shapes, and agreement with each measure."""

import numpy as np
import pytest
from reference.measures_snapshots import make_snapshot, square_lattice_snapshot

from forcetopo.errors import InputError
from forcetopo.homology import betti_curve, min_hole_area_for
from forcetopo.measures import (
    DEFAULT_FORCE_BINS,
    DEFAULT_R_BINS,
    DEFAULT_THRESHOLDS,
    MEASURE_KEYS,
    count_above,
    force_pdf,
    snapshot_coordination,
    snapshot_measures,
    snapshot_network,
    snapshot_rdf,
)
from forcetopo.raster import snapshot_image

DTYPES = {"n": np.int64, "n_rattlers": np.int64, "b0": np.int64, "b1": np.int64,
          "b0_network": np.int64, "np": np.int64, "spans_x": np.bool_, "spans_y": np.bool_,
          **{f"persistent_{pd}_{cx}": np.int64 for pd in ("pd0", "pd1")
             for cx in ("digital", "interaction")}}


def _lattice_with_walls(rows=6, cols=8, seed=0):
    snap = square_lattice_snapshot(rows, cols)
    rng = np.random.default_rng(seed)
    snap.force = rng.exponential(1.0, snap.n)
    left = [[r * cols, -1] for r in range(rows)]
    right = [[r * cols + cols - 1, -2] for r in range(rows)]
    snap.contacts = np.concatenate([snap.contacts, left, right]).astype(np.int64)
    snap.contact_normal_force = np.ones(snap.contacts.shape[0])
    snap.contact_tangential_force = np.zeros(snap.contacts.shape[0])
    snap.wall_positions = np.array([-1.0, (cols - 1) * 0.98 + 1, -1.0, (rows - 1) * 0.98 + 1])
    return snap


def test_keys_dtypes_and_shapes():
    snap = _lattice_with_walls()
    m = snapshot_measures(snap, friction="kinetic")
    assert list(m) == list(MEASURE_KEYS)
    sizes = {"scalar": (), "threshold": DEFAULT_THRESHOLDS.shape,
             "force_bin": (DEFAULT_FORCE_BINS.size - 1,), "r_bin": (DEFAULT_R_BINS.size - 1,)}
    for key, axis in MEASURE_KEYS.items():
        assert isinstance(m[key], np.ndarray), key
        assert m[key].shape == sizes[axis], key
        assert m[key].dtype == DTYPES.get(key, np.float64), key
    assert DEFAULT_THRESHOLDS[0] == 0.0 and DEFAULT_THRESHOLDS[-1] == 4.0
    assert np.all(np.diff(DEFAULT_THRESHOLDS) > 0)


def test_values_agree_with_each_measure():
    snap = _lattice_with_walls(seed=3)
    t = np.linspace(0, 10, 51)
    m = snapshot_measures(snap, friction="static", thresholds=t, resolution=12.0,
                          force_bins=np.linspace(0, 5, 11), r_bins=np.linspace(0, 3, 16))
    c = snapshot_coordination(snap, friction="static")
    assert float(m["z"]) == c.z and float(m["z_no_rattlers"]) == c.z_no_rattlers
    assert int(m["n_rattlers"]) == c.n_rattlers and int(m["n"]) == snap.n
    assert float(m["rho"]) == snap.rho and float(m["mean_force"]) == np.mean(snap.force)
    net = snapshot_network(snap, t)
    assert m["b0_network"].tolist() == net.b0.tolist()
    assert m["spans_x"].tolist() == net.spans_x.tolist() and m["spans_x"][0]
    assert not m["spans_y"].any()
    assert m["np"].tolist() == count_above(snap.normalized_force, t).tolist()
    curve = betti_curve(snapshot_image(snap, resolution=12.0).image, t,
                        min_hole_area=min_hole_area_for(12.0))
    assert m["b0"].tolist() == curve.b0.tolist() and m["b1"].tolist() == curve.b1.tolist()
    raw = snapshot_measures(snap, friction="static", thresholds=t, resolution=12.0,
                            min_hole_area=0)
    assert raw["b1"].tolist() == curve.b1_raw.tolist()
    assert raw["b1"].sum() > 0  # the lattice's square pores
    huge = snapshot_measures(snap, friction="static", thresholds=t, resolution=12.0,
                             min_hole_area=10**6)
    assert not huge["b1"].any()
    # every gap in the lattice is 0 (overlap): the image B0 equals the network B0 here
    assert m["b0"].tolist() == m["b0_network"].tolist()
    assert m["pdf"] == pytest.approx(force_pdf(snap.normalized_force, np.linspace(0, 5, 11)))
    assert m["gr"] == pytest.approx(snapshot_rdf(snap, np.linspace(0, 3, 16)), nan_ok=True)
    size = m["mean_cluster_size"]
    ok = m["b0_network"] > 0
    assert size[ok] == pytest.approx(m["np"][ok] / m["b0_network"][ok])
    assert np.isnan(size[~ok]).all() and (~ok).any()


def test_no_force_at_all():
    snap = make_snapshot(np.array([[0.0, 0.0], [3.0, 0.0]]), force=[0.0, 0.0])
    m = snapshot_measures(snap, friction="kinetic", thresholds=[0.0, 1.0])
    assert m["b0"].tolist() == [0, 0] and m["b0_network"].tolist() == [0, 0]
    assert m["np"].tolist() == [0, 0] and np.isnan(m["mean_cluster_size"]).all()
    assert float(m["z"]) == 0.0 and int(m["n_rattlers"]) == 2


def test_validation():
    snap = square_lattice_snapshot(2, 2)
    with pytest.raises(InputError, match="friction must be"):
        snapshot_measures(snap, friction="none")
    with pytest.raises(InputError, match="force_bins"):
        snapshot_measures(snap, friction="static", force_bins=[1.0])
    with pytest.raises(InputError, match="r_bins"):
        snapshot_measures(snap, friction="static", r_bins=[2.0, 1.0])
    with pytest.raises(InputError, match="no disks"):
        snapshot_measures(make_snapshot(np.zeros((0, 2))), friction="static")
