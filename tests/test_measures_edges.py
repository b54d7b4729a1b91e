"""snapshot_measures on degenerate snapshots (answers known by construction) and bad input
(one-line InputError naming the field)."""

import numpy as np
import pytest
from reference.measures_snapshots import make_snapshot

from forcetopo.errors import InputError
from forcetopo.measures import (
    bulk_contacts,
    friction_of,
    snapshot_coordination,
    snapshot_measures,
    snapshot_network,
)

T = [0.0, 0.5, 1.0, 2.0, 1e9]
WALLS = (-1.0, 3.0, -1.0, 3.0)


def _m(snap, friction="kinetic", t=T):
    return snapshot_measures(snap, friction=friction, thresholds=t, resolution=8.0)


def test_one_disk():
    m = _m(make_snapshot([[1.0, 1.0]], force=[3.0], wall_positions=WALLS))
    assert m["b0"].tolist() == m["b0_network"].tolist() == [1, 1, 0, 0, 0]
    assert m["np"].tolist() == [1, 1, 0, 0, 0]  # F̄ = 1 exactly: not above t = 1
    assert float(m["z"]) == 0.0 and int(m["n_rattlers"]) == 1
    assert np.isnan(m["z_no_rattlers"]) and not m["spans_x"].any()


def test_one_disk_pressed_between_two_walls_spans():
    snap = make_snapshot([[1.0, 1.0]], force=[3.0], contacts=[[0, -1], [-2, 0]],
                         wall_positions=(0.0, 2.0, -1.0, 3.0))
    m = _m(snap, friction="static")
    assert m["spans_x"].tolist() == [True, True, False, False, False]
    assert not m["spans_y"].any() and float(m["z"]) == 2.0
    assert int(m["n_rattlers"]) == 0 and float(m["z_no_rattlers"]) == 2.0


def test_no_contacts_all_forces_equal():
    pos = [[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0]]
    m = _m(make_snapshot(pos, force=[0.7] * 4, wall_positions=WALLS))
    # F̄ = 1 for every disk: four isolated components up to t < 1, none from t = 1
    assert m["b0"].tolist() == m["b0_network"].tolist() == [4, 4, 0, 0, 0]
    assert m["mean_cluster_size"][:2].tolist() == [1.0, 1.0]
    assert np.isnan(m["mean_cluster_size"][2:]).all()
    assert float(m["z"]) == 0.0 and int(m["n_rattlers"]) == 4
    pdf = snapshot_measures(make_snapshot(pos, force=[0.7] * 4), friction="kinetic",
                            force_bins=[0.0, 0.9, 1.1, 2.0]).get("pdf")
    assert pdf.tolist() == pytest.approx([0.0, 1 / 0.2, 0.0])  # all mass in the bin of 1


def test_all_zero_force():
    snap = make_snapshot([[0.0, 0.0], [0.95, 0.0]], force=[0.0, 0.0], contacts=[[0, 1]])
    m = _m(snap)
    assert m["b0"].tolist() == m["b0_network"].tolist() == m["np"].tolist() == [0] * 5
    assert float(m["mean_force"]) == 0.0 and float(m["z"]) == 1.0


def test_wall_only_contacts():
    # three disks, each touching the bottom wall only (one twice: two wall disks)
    snap = make_snapshot([[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]], force=[1.0, 2.0, 3.0],
                         contacts=[[0, -3], [1, -3], [2, -3], [-3, 2]],
                         wall_positions=(-1.0, 5.0, -1.0, 5.0))
    m = _m(snap, friction="static")
    assert float(m["z"]) == pytest.approx(4 / 3)
    assert int(m["n_rattlers"]) == 2 and float(m["z_no_rattlers"]) == 2.0  # disk 2 stays
    # F̄ = 0.5, 1, 1.5
    assert m["b0_network"].tolist() == [3, 2, 1, 0, 0] and not m["spans_y"].any()


def test_thresholds_beyond_every_force_give_empty_networks():
    snap = make_snapshot([[0.0, 0.0], [0.95, 0.0]], force=[1.0, 2.0], contacts=[[0, 1]])
    m = _m(snap, t=[10.0, 100.0])
    assert m["b0"].tolist() == m["b0_network"].tolist() == m["np"].tolist() == [0, 0]


def _good():
    return dict(positions=[[0.0, 0.0], [0.95, 0.0], [2.0, 0.0]], force=[1.0, 2.0, 1.0],
                contacts=[[0, 1], [1, 2], [2, -2]], normal_force=[1.0, 1.0, 1.0])


@pytest.mark.parametrize("field, value, match", [
    ("positions", [[np.nan, 0.0], [0.95, 0.0], [2.0, 0.0]], "positions"),
    ("radii", [0.5, np.nan, 0.5], "radii"),
    ("radii", [0.5, -0.5, 0.5], "radii"),
    ("force", [np.nan, 2.0, 1.0], "force"),
    ("force", [np.inf, 2.0, 1.0], "force"),
    ("force", [-1.0, 2.0, 1.0], "force"),
    ("normal_force", [1.0, np.nan, 1.0], "contact_normal_force"),
    ("contacts", [[0, 1], [1, 1], [2, -2]], "itself"),
    ("contacts", [[0, 1], [1, 0], [2, -2]], "twice"),
    ("contacts", [[0, 1], [1, 2], [-1, -2]], "two walls"),
])
def test_bad_snapshot_is_one_line_input_error(field, value, match):
    kw = _good()
    kw[field] = value
    snap = make_snapshot(**kw)
    calls = [lambda: _m(snap)]  # only snapshot_measures reads the geometry
    if field in ("contacts", "normal_force"):
        calls.append(lambda: snapshot_coordination(snap, friction="static"))
    if field in ("contacts", "normal_force", "force"):
        calls.append(lambda: snapshot_network(snap, T))
    for call in calls:
        with pytest.raises(InputError, match=match) as info:
            call()
        assert "\n" not in str(info.value)


def test_nan_or_negative_thresholds():
    snap = make_snapshot(**_good())
    with pytest.raises(InputError, match="finite"):
        _m(snap, t=[0.0, np.nan])
    with pytest.raises(InputError, match=">= 0"):
        _m(snap, t=[-0.5, 0.0])


def test_wall_rows_may_repeat():
    # a disk resting on two disks of the same rough wall has two wall contacts
    snap = make_snapshot([[0.0, 0.0]], contacts=[[0, -3], [0, -3]])
    assert bulk_contacts(snap).shape == (0, 2)
    assert snapshot_coordination(snap, friction="static").z == 2.0


def test_friction_of_mu_zero_is_frictionless():
    # with mu = 0 the Coulomb cap is zero: no tangential force, the d + 1 = 3 rule applies
    assert friction_of({"kt": 3.95, "mu": 0.0}) == "kinetic"
    assert friction_of({"kt": 3.95, "mu": 0.1}) == "static"
    assert friction_of({"kt": 3.95}) == "static"
    with pytest.raises(InputError, match="mu"):
        friction_of({"kt": 3.95, "mu": -1.0})
