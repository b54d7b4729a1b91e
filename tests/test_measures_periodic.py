"""The measures downstream of the run file on periodic boxes: nothing depends on where the
cell's seams fall, spanning is wrapping around the box, g(r) by the nearest images, and
the ensemble reduction takes them like walled ones."""

from types import SimpleNamespace

import numpy as np
import pytest

from forcetopo.ensemble.reduce import reduce_ensemble
from forcetopo.io import Snapshot
from forcetopo.measures import (
    MEASURE_KEYS,
    contact_shifts,
    network_curve,
    radial_distribution,
    snapshot_measures,
    snapshot_network,
)
from forcetopo.measures.table import DEFAULT_FORCE_BINS, DEFAULT_R_BINS
from forcetopo.raster import periodic_contact_pairs

CELL = (0.0, 12.0, 0.0, 10.0)  # whole pixels at resolution 8 (h = 1/8, exact)
THRESHOLDS = np.linspace(0, 3, 31)


def periodic_snapshot(positions, radii, cell=CELL, step=0, rho_target=np.nan):
    """A snapshot whose contacts are the overlapping nearest images, normal force the
    overlap, each disk's force the sum over its contacts."""
    pairs = periodic_contact_pairs(positions, radii, cell)
    size = np.array([cell[1] - cell[0], cell[3] - cell[2]])
    d = positions[pairs[:, 0]] - positions[pairs[:, 1]]
    d -= size * np.round(d / size)
    fn = radii[pairs[:, 0]] + radii[pairs[:, 1]] - np.hypot(*d.T)
    n = positions.shape[0]
    force = np.bincount(pairs.ravel(), weights=np.repeat(fn, 2), minlength=n)
    return Snapshot(rho=float(np.sum(np.pi * radii**2) / size.prod()), step=step,
                    time=float(step), positions=positions, radii=radii,
                    velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n), force=force,
                    force_instant=force, contacts=pairs, contact_normal_force=fn,
                    contact_tangential_force=np.zeros(fn.size),
                    wall_positions=np.full(4, np.nan), kind="rho", rho_target=rho_target,
                    periodic=(True, True), box=np.array(cell))


def random_packing(rng, n=140, cell=CELL):
    pos = np.column_stack([rng.uniform(cell[0], cell[1], n), rng.uniform(cell[2], cell[3], n)])
    return pos, rng.uniform(0.45, 0.6, n)


def test_measures_do_not_depend_on_the_seams():
    """Moving every disk by whole pixels through the seams changes no measure."""
    rng = np.random.default_rng(4)
    pos, rad = random_packing(rng)
    ref = snapshot_measures(periodic_snapshot(pos, rad), friction="kinetic",
                            thresholds=THRESHOLDS, resolution=8)
    assert ref["spans_x"].any() or ref["spans_y"].any()  # dense enough to wrap
    for shift in ((3.125, 0.0), (0.0, 7.25), (11.5, 4.875)):
        moved = np.mod(pos + shift, [12.0, 10.0])
        m = snapshot_measures(periodic_snapshot(moved, rad), friction="kinetic",
                              thresholds=THRESHOLDS, resolution=8)
        for key in MEASURE_KEYS:
            if key.startswith("change_"):
                continue  # NaN without a previous snapshot
            np.testing.assert_allclose(m[key], ref[key], rtol=1e-9, atol=1e-12, err_msg=key)


def test_spanning_is_wrapping():
    """A ring of touching disks around the box in x spans in x (not in y) below its
    weakest force; without the contact that closes it through the seam it spans nowhere."""
    pos = np.column_stack([np.arange(12) + 0.5, np.full(12, 5.0)])
    rad = np.full(12, 0.5)
    snap = periodic_snapshot(pos, rad * 1.001)
    assert snap.contacts.shape[0] == 12  # the last pair touches through the seam
    shifts = contact_shifts(snap, snap.contacts)
    assert np.abs(shifts).sum() == 1
    curve = snapshot_network(snap, THRESHOLDS)
    fbar = snap.normalized_force
    assert np.array_equal(curve.spans_x, THRESHOLDS < fbar.min())
    assert not curve.spans_y.any()
    open_chain = network_curve(fbar, snap.contacts[shifts.any(axis=1) == 0], THRESHOLDS,
                               shifts=np.zeros((11, 2), dtype=np.int64))
    assert not open_chain.spans_x.any()
    # a chain winding once in x and once in y (a diagonal): spans both
    k = np.arange(10)
    diag = periodic_snapshot(np.column_stack([k * 1.2 + 0.6, k * 1.0 + 0.5]),
                             np.full(10, 0.79), cell=(0.0, 12.0, 0.0, 10.0))
    c = snapshot_network(diag, [0.0])
    assert c.spans_x[0] and c.spans_y[0]


def test_rdf_of_uniform_points_on_the_torus():
    """Uniform points: g = 1 at every distance up to half the cell (no edge effects)."""
    rng = np.random.default_rng(1)
    pos = rng.uniform(0, 1, (3000, 2)) * [30.0, 20.0]
    g = radial_distribution(pos, box=(0, 30, 0, 20), r_bins=np.linspace(0, 12, 25),
                            periodic=True)
    valid = np.isfinite(g)
    assert valid.sum() == 20 and np.all(np.isnan(g[20:]))  # bins up to 10 = 20 / 2
    assert abs(np.mean(g[valid][2:]) - 1.0) < 0.01
    assert np.all(np.abs(g[valid][2:] - 1.0) < 0.06)


def test_ensemble_reduction_of_periodic_runs():
    rng = np.random.default_rng(8)
    records = {}
    for r in range(3):
        rows = {key: [] for key in MEASURE_KEYS}
        targets = []
        for k, n in enumerate((110, 140)):
            pos, rad = random_packing(rng, n=n)
            snap = periodic_snapshot(pos, rad, step=k, rho_target=0.6 + 0.1 * k)
            values = snapshot_measures(snap, friction="kinetic", thresholds=THRESHOLDS,
                                       resolution=8)
            for key in MEASURE_KEYS:
                rows[key].append(values[key])
            targets.append(snap.rho_target)
        records[r] = SimpleNamespace(rho_target=np.array(targets),
                                     values={k: np.stack(v) for k, v in rows.items()})
    red = reduce_ensemble(records, thresholds=THRESHOLDS, force_bins=DEFAULT_FORCE_BINS,
                          r_bins=DEFAULT_R_BINS)
    assert np.all(np.isfinite(red.mean["b0"])) and np.all(np.isfinite(red.mean["z"]))
    assert red.mean["b0"].shape == (2, THRESHOLDS.size)


def test_imported_periodic_run_measures(tmp_path):
    """The synthetic periodic LAMMPS dump of the import tests, through the measures."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from test_import_periodic import write_dumps

    from forcetopo.importers import import_lammps
    from forcetopo.io import read_run

    a, c = write_dumps(tmp_path)
    import_lammps(a, c, tmp_path / "run.h5")
    snap = read_run(tmp_path / "run.h5").snapshots[0]
    m = snapshot_measures(snap, friction="kinetic", thresholds=[0.0], resolution=10)
    # three touching pairs (two through the seams); the lone disk carries no force
    assert int(m["b0"][0]) == 3 and int(m["b0_network"][0]) == 3 and int(m["np"][0]) == 6
    assert m["z"] == pytest.approx(6 / 7)
