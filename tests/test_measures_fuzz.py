"""snapshot_measures against the independent re-implementation (tests/reference/
measures_independent.py) on random hand-built snapshots and on a tiny real compression."""

import math

import numpy as np
import pytest
from reference.measures_independent import (
    measures_reference,
    network_reference,
    percolation_threshold_reference,
)
from reference.measures_snapshots import make_snapshot

from forcetopo.io import read_run
from forcetopo.measures import (
    DEFAULT_FORCE_BINS,
    DEFAULT_R_BINS,
    DEFAULT_THRESHOLDS,
    friction_of,
    percolation_threshold,
    snapshot_measures,
)
from forcetopo.raster import contact_pairs
from forcetopo.simulate import build_config, simulate

EXACT = ("n", "n_rattlers", "b0_network", "np", "spans_x", "spans_y")
CLOSE = ("rho", "z", "z_no_rattlers", "mean_force", "mean_cluster_size", "pdf")


def _compare(m, ref, label):
    for key in EXACT:
        assert np.array_equal(np.asarray(m[key]), np.asarray(ref[key])), (label, key)
    for key in CLOSE:
        np.testing.assert_allclose(m[key], ref[key], rtol=1e-12, atol=1e-12,
                                   err_msg=f"{label} {key}")
    # g(r): the closed form against quadrature of the covariogram
    np.testing.assert_allclose(m["gr"], ref["gr"], rtol=1e-9, atol=1e-12,
                               err_msg=f"{label} gr")


def random_snapshot(rng):
    """Random disks between walls, random contact rows (bulk pairs without repeats, wall rows
    possibly repeated: a disk touching two disks of one rough wall), some pulling (F_n <= 0),
    forces with ties and zeros."""
    n = int(rng.choice([1, 2, 3, int(rng.integers(4, 60))], p=[0.1, 0.1, 0.1, 0.7]))
    side = float(rng.uniform(4, 12))
    pos = rng.uniform(0.5, side - 0.5, size=(n, 2))
    radii = rng.uniform(0.4, 0.6, n)
    kind = rng.integers(4)
    if kind == 0:
        force = rng.exponential(1.0, n)
    elif kind == 1:
        force = np.round(rng.exponential(1.0, n), 1)  # ties, zeros
    elif kind == 2:
        force = np.full(n, 2.5)  # all equal
    else:
        force = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(0, 3, n))
    rows = set()
    for _ in range(int(rng.integers(0, 3 * n + 1))):
        i, j = (int(v) for v in rng.integers(0, n, 2))
        if i != j:
            rows.add((min(i, j), max(i, j)) if rng.random() < 0.5 else (max(i, j), min(i, j)))
    rows = {r for r in rows if (r[1], r[0]) not in rows or r[0] < r[1]}
    rows = sorted(rows)
    walls = [(int(rng.integers(n)), int(rng.integers(-4, 0)))
             for _ in range(int(rng.integers(0, n + 2)))]
    walls = [(w, d) if rng.random() < 0.5 else (d, w) for d, w in walls]
    contacts = np.array(rows + walls, dtype=np.int64).reshape(-1, 2)
    fn = rng.choice([1.0, 0.3, 0.0, -0.2], size=contacts.shape[0], p=[0.6, 0.2, 0.1, 0.1])
    return make_snapshot(pos, radii, force, contacts, fn,
                         wall_positions=(-0.5, side + 0.5, -0.5, side + 0.5),
                         rho=float(rng.uniform(0.6, 0.9)))


@pytest.mark.parametrize("seed", range(60))
def test_hand_built_random_snapshots(seed):
    rng = np.random.default_rng(seed)
    snap = random_snapshot(rng)
    friction = ("kinetic", "static")[seed % 2]
    t = np.unique(np.concatenate([[0.0], np.round(rng.uniform(0, 4, 25), 1),
                                  snap.normalized_force[:5]]))
    fb = np.linspace(0, 5, 21)
    rb = np.linspace(0, 3, 31)
    m = snapshot_measures(snap, friction=friction, thresholds=t, force_bins=fb, r_bins=rb,
                          resolution=6.0)
    _compare(m, measures_reference(snap, friction, t, fb, rb), f"seed {seed}")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("fuzz") / "run.h5"
    cfg = build_config(preset="poly-kinetic",
                       overrides={"n": 100, "vc": 1e-3, "rho_max": 0.86, "seed": 11})
    simulate(cfg, path, progress=False)
    return read_run(path)


def test_every_snapshot_of_a_tiny_compression(tiny_run):
    friction = friction_of(tiny_run.config)
    assert len(tiny_run.snapshots) >= 40
    zs = []
    for k, snap in enumerate(tiny_run.snapshots):
        m = snapshot_measures(snap, friction=friction)
        ref = measures_reference(snap, friction, DEFAULT_THRESHOLDS, DEFAULT_FORCE_BINS,
                                 DEFAULT_R_BINS)
        _compare(m, ref, f"snapshot {k} rho={snap.rho:.3f}")
        zs.append(float(m["z"]))
        # the image B0 (10 px/d_ave) lies between the B0 of the networks of all pairs
        # within 2.5 px and within 1 px (docs/measures.md), on every 10th threshold
        fbar = snap.normalized_force
        for g, cmp in ((1.0, np.less_equal), (2.5, np.greater_equal)):
            rows = [tuple(r) for r in contact_pairs(snap.positions, snap.radii,
                                                    tolerance=g / 10.0)]
            bound = [network_reference(fbar, rows, t)[0] for t in DEFAULT_THRESHOLDS[::10]]
            assert np.all(cmp(m["b0"][::10], bound)), (k, g)
    # the compression jams inside the run: Z starts below 1 and ends above 3
    assert zs[0] < 1.0 < 3.0 < zs[-1]


@pytest.mark.parametrize("seed", range(30))
def test_percolation_threshold_against_reference(seed):
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(0, 2.0001, 0.1), 10)
    r = int(rng.integers(1, 21))
    # each realization spans up to a random index (step functions, as spanning is)
    ends = rng.integers(0, t.size + 1, r)
    frac = np.mean(np.arange(t.size)[None, :] < ends[:, None], axis=0)
    got = percolation_threshold(t, frac)
    want = percolation_threshold_reference(t, frac)
    assert (math.isnan(got) and math.isnan(want)) or got == want


@pytest.mark.slow
def test_many_hand_built_snapshots():
    for seed in range(1000, 1600):
        rng = np.random.default_rng(seed)
        snap = random_snapshot(rng)
        friction = ("kinetic", "static")[seed % 2]
        t = np.unique(np.concatenate([[0.0], np.round(rng.uniform(0, 4, 25), 1),
                                      snap.normalized_force[:5]]))
        fb, rb = np.linspace(0, 5, 21), np.linspace(0, 3, 31)
        m = snapshot_measures(snap, friction=friction, thresholds=t, force_bins=fb,
                              r_bins=rb, resolution=4.0)
        _compare(m, measures_reference(snap, friction, t, fb, rb), f"seed {seed}")


@pytest.mark.slow
@pytest.mark.parametrize("preset", ["poly-static", "mono-static", "mono-kinetic"])
def test_every_snapshot_of_other_presets(tmp_path, preset):
    path = tmp_path / "run.h5"
    cfg = build_config(preset=preset, overrides={"n": 100, "vc": 1e-3, "rho_max": 0.86,
                                                 "seed": 12})
    simulate(cfg, path, progress=False)
    run = read_run(path)
    friction = friction_of(run.config)
    assert friction == ("static" if "static" in preset else "kinetic")
    for k, snap in enumerate(run.snapshots):
        m = snapshot_measures(snap, friction=friction)
        ref = measures_reference(snap, friction, DEFAULT_THRESHOLDS, DEFAULT_FORCE_BINS,
                                 DEFAULT_R_BINS)
        _compare(m, ref, f"{preset} snapshot {k}")
