"""P(F̄) and Np(F̄) on forces with known histograms."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.measures import count_above, force_pdf


def test_pdf_of_known_values():
    values = [0.1, 0.2, 0.3, 1.5, 2.0]  # 2.0 is the last edge: in the last bin
    pdf = force_pdf(values, [0.0, 1.0, 2.0])
    assert pdf.tolist() == pytest.approx([3 / 5, 2 / 5])


def test_pdf_integrates_to_fraction_inside_bins():
    rng = np.random.default_rng(0)
    values = rng.exponential(1.0, 5000)
    edges = np.linspace(0, 3, 61)
    pdf = force_pdf(values, edges)
    inside = np.count_nonzero(values <= 3) / values.size
    assert np.sum(pdf * np.diff(edges)) == pytest.approx(inside)
    # an exponential density, within the binomial noise of each bin
    mid = 0.5 * (edges[1:] + edges[:-1])
    expected = np.exp(-edges[:-1]) - np.exp(-edges[1:])
    sigma = np.sqrt(expected * (1 - expected) / values.size) / np.diff(edges)
    assert np.all(np.abs(pdf - expected / np.diff(edges)) < 5 * sigma + 1e-12)
    assert pdf[0] > pdf[-1] and mid.size == pdf.size


def test_np_is_n_times_pdf_tail_on_bin_edges():
    rng = np.random.default_rng(1)
    values = np.round(rng.exponential(1.0, 1000), 2) + 0.005  # off the edges
    edges = np.round(np.arange(0, 30.01, 0.25), 10)
    assert values.max() < 30
    pdf = force_pdf(values, edges)
    tail = values.size * np.cumsum((pdf * np.diff(edges))[::-1])[::-1]
    assert count_above(values, edges[:-1]).tolist() == pytest.approx(tail.tolist())


def test_count_above_is_strict_and_keeps_order():
    assert count_above([1.0, 1.0, 2.0], [2.0, 1.0, 0.0, 0.99]).tolist() == [0, 1, 3, 3]
    assert count_above([], [0.0]).tolist() == [0]
    assert force_pdf([], [0, 1]).tolist() == [0.0]


def test_validation():
    with pytest.raises(InputError, match="strictly increasing"):
        force_pdf([1.0], [1.0, 0.0])
    with pytest.raises(InputError, match="at least two"):
        force_pdf([1.0], [1.0])
    with pytest.raises(InputError, match="1-D"):
        count_above([[1.0]], [0.0])
    with pytest.raises(InputError, match="finite"):
        count_above([1.0], [np.inf])
