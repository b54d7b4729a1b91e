"""Spanning and the paper's percolation threshold."""

import numpy as np
import pytest
from reference.measures_snapshots import make_snapshot

from forcetopo.errors import InputError
from forcetopo.measures import percolation_threshold, spanning_fraction, spans


def test_threshold_first_drop_to_half():
    t = [0.0, 0.5, 1.0, 1.5, 2.0]
    assert percolation_threshold(t, [1.0, 0.8, 0.55, 0.5, 0.1]) == 1.5
    assert percolation_threshold(t, [1.0, 1.0, 0.2, 0.0, 0.0]) == 1.0
    assert np.isnan(percolation_threshold(t, [0.5, 0.4, 0.0, 0.0, 0.0]))  # never above half
    assert np.isnan(percolation_threshold(t, [1.0, 1.0, 0.9, 0.6, 0.55]))  # never drops


def test_threshold_from_realizations():
    # realization k spans up to threshold index k (exclusive): 5 realizations
    t = np.linspace(0, 2, 9)
    sx = np.array([np.arange(9) < k for k in (2, 3, 5, 6, 8)])
    sy = np.zeros_like(sx)
    sy[0, :4] = True  # realization 0 also spans in y, up to index 4
    frac = spanning_fraction(sx, sy)
    assert frac.tolist() == pytest.approx([1, 1, 1, .8, .6, .4, .2, .2, 0])
    assert percolation_threshold(t, frac) == t[5]


def test_spans_on_a_line_snapshot():
    pos = np.column_stack([np.arange(5) * 0.98, np.zeros(5)])
    contacts = [[0, 1], [1, 2], [2, 3], [3, 4], [0, -1], [4, -2]]
    snap = make_snapshot(pos, contacts=contacts, wall_positions=(-1, 4.92, -3, 3))
    assert spans(snap, [0.0, 0.99, 1.0]).tolist() == [True, True, False]


def test_validation():
    with pytest.raises(InputError, match="shape of thresholds"):
        percolation_threshold([0, 1], [1.0])
    with pytest.raises(InputError, match="strictly increasing"):
        percolation_threshold([1, 0], [1.0, 0.0])
    with pytest.raises(InputError, match="fractions"):
        percolation_threshold([0, 1], [1.5, np.nan])
    with pytest.raises(InputError, match="same shape"):
        spanning_fraction(np.zeros((2, 3), bool), np.zeros((2, 2), bool))
