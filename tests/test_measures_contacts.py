"""Contacts, coordination number and rattlers on configurations with known answers."""

import numpy as np
import pytest
from reference.measures_naive import rattlers_naive
from reference.measures_snapshots import make_snapshot, square_lattice_snapshot

from forcetopo.errors import InputError
from forcetopo.measures import (RATTLER_MIN_CONTACTS, bulk_contacts, contact_counts,
                                coordination, find_rattlers, friction_of, snapshot_coordination,
                                wall_contacts)
from forcetopo.simulate import build_config


def test_square_lattice_z_and_cascade_of_rattlers():
    snap = square_lattice_snapshot(4, 4)
    assert bulk_contacts(snap).shape == (24, 2)
    static = snapshot_coordination(snap, friction="static")
    assert static.z == pytest.approx(2 * 24 / 16)
    assert static.n_rattlers == 0 and static.z_no_rattlers == pytest.approx(3.0)
    # kinetic (min 3): corners go, then the edges next to them, ... the whole lattice
    kinetic = snapshot_coordination(snap, friction="kinetic")
    assert kinetic.n_rattlers == 16 and np.isnan(kinetic.z_no_rattlers)


def test_triangle_with_dangling_chain():
    pairs = [[0, 1], [1, 2], [0, 2], [2, 3], [3, 4], [4, 5]]
    c = coordination(6, pairs, friction="static")
    assert c.z == pytest.approx(12 / 6)
    assert c.rattlers.tolist() == [False, False, False, True, True, True]
    assert c.z_no_rattlers == pytest.approx(2.0)
    assert coordination(6, pairs, friction="kinetic").n_rattlers == 6


def test_wall_contacts_count_once_and_keep_a_disk():
    # disk 0 touches the left wall and disks 1, 2; 1 and 2 touch each other and the bottom
    pairs = [[0, -1], [0, 1], [0, 2], [1, 2], [1, -3], [2, -3]]
    assert contact_counts(3, pairs).tolist() == [3, 3, 3]
    c = coordination(3, pairs, friction="kinetic")
    assert c.z == pytest.approx((2 * 3 + 3) / 3)
    assert c.n_rattlers == 0
    # without the wall contacts all three have 2 contacts: kinetic rattlers
    assert coordination(3, [[0, 1], [0, 2], [1, 2]], friction="kinetic").n_rattlers == 3


def test_wall_first_or_second_column_and_bits():
    snap = make_snapshot(np.zeros((3, 2)), contacts=[[0, -1], [-2, 0], [1, -4], [2, -3]],
                         normal_force=[1.0, 1.0, 1.0, -0.5])
    assert wall_contacts(snap).tolist() == [3, 8, 0]
    assert wall_contacts(snap, repulsive_only=False).tolist() == [3, 8, 4]


def test_pulling_contacts_are_not_contacts():
    snap = make_snapshot(np.zeros((3, 2)), contacts=[[0, 1], [1, 2], [0, 2]],
                         normal_force=[1.0, -1e-3, 0.0])
    assert bulk_contacts(snap).tolist() == [[0, 1]]
    assert bulk_contacts(snap, repulsive_only=False).shape == (3, 2)
    assert snapshot_coordination(snap, friction="static").z == pytest.approx(2 / 3)


@pytest.mark.parametrize("seed", range(20))
def test_rattlers_match_one_at_a_time_removal(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(5, 40))
    m = int(rng.integers(0, 3 * n))
    pairs = rng.integers(-4, n, size=(m, 2))
    pairs = pairs[(pairs[:, 0] != pairs[:, 1]) & (pairs.max(axis=1) >= 0)]
    for k in (2, 3):
        assert find_rattlers(n, pairs, min_contacts=k).tolist() == \
            rattlers_naive(n, pairs, k).tolist()


def test_friction_of():
    assert friction_of({"kt": 0.0}) == "kinetic"
    assert friction_of(build_config(preset="poly-static")) == "static"
    assert friction_of(build_config(preset="poly-kinetic")) == "kinetic"
    assert RATTLER_MIN_CONTACTS == {"kinetic": 3, "static": 2}


@pytest.mark.parametrize("config, match", [({}, "no numeric 'kt'"), ({"kt": "x"}, "kt"),
                                           ({"kt": -1.0}, ">= 0")])
def test_friction_of_errors(config, match):
    with pytest.raises(InputError, match=match):
        friction_of(config)


def test_validation():
    with pytest.raises(InputError, match="friction must be"):
        coordination(2, [[0, 1]], friction="dry")
    with pytest.raises(InputError, match="must index"):
        coordination(2, [[0, 2]], friction="static")
    with pytest.raises(InputError, match="must index"):
        coordination(2, [[0, -5]], friction="static")
    with pytest.raises(InputError, match="min_contacts"):
        find_rattlers(2, [[0, 1]], min_contacts=-1)
    snap = make_snapshot(np.zeros((2, 2)), contacts=[[0, 1]], normal_force=[1.0, 2.0])
    with pytest.raises(InputError, match="must match"):
        bulk_contacts(snap)


@pytest.mark.parametrize("pairs, error, match", [
    (np.array([[0.0, 1.0]]), "InputTypeError", "integer array"),
    (np.array([[0, 1, 2]]), "InputError", r"shape \(M, 2\)"),
    ([[0, 1], [2]], "InputTypeError", "could not convert"),
    (np.array([["a", "b"]]), "InputTypeError", "real numbers"),
])
def test_pair_validation(pairs, error, match):
    from forcetopo import errors

    with pytest.raises(getattr(errors, error), match=match):
        contact_counts(3, pairs)


def test_no_disks():
    c = coordination(0, np.zeros((0, 2), np.int64), friction="static")
    assert np.isnan(c.z) and np.isnan(c.z_no_rattlers) and c.n_rattlers == 0
