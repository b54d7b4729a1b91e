"""forcetopo.grids: one parser of threshold grids and ranges for every command."""

import math
import subprocess
import sys

import numpy as np
import pytest

from forcetopo import defaults
from forcetopo.errors import InputError
from forcetopo.grids import MAX_VALUES, parse_grid, parse_positive, parse_range


def _range_rounded(text, decimals):
    """A grid as ``numpy.round(START + STEP * arange(count), decimals)``: how the analyze
    (12 decimals) and ensemble (10) commands computed them before this module."""
    start, stop, step = (float(s) for s in text.split(":"))
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    return np.round(start + step * np.arange(count), decimals)


def test_the_default_grids_are_the_measures_arrays():
    from forcetopo.measures import DEFAULT_FORCE_BINS, DEFAULT_R_BINS, DEFAULT_THRESHOLDS

    for text, array in ((defaults.THRESHOLDS, DEFAULT_THRESHOLDS),
                        (defaults.FORCE_BINS, DEFAULT_FORCE_BINS),
                        (defaults.R_BINS, DEFAULT_R_BINS)):
        assert np.array_equal(np.asarray(parse_grid(text)), array)
    assert len(parse_grid(defaults.THRESHOLDS)) == 201


def test_grids_equal_the_rounded_grids_of_before_on_random_specs():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(1500):
        start = round(float(rng.uniform(-5, 5)), int(rng.integers(0, 4)))
        step = round(float(rng.uniform(0.001, 1)), int(rng.integers(1, 5))) or 0.5
        stop = round(start + float(rng.uniform(0, 10)), int(rng.integers(0, 4)))
        if stop < start:
            continue
        text = f"{start}:{stop}:{step}"
        grid = np.asarray(parse_grid(text))
        assert np.array_equal(grid, _range_rounded(text, 10)), text
        assert np.array_equal(grid, _range_rounded(text, 12)), text
        checked += 1
    assert checked > 1000


def test_grid_values_are_the_decimals_as_written():
    assert parse_grid("0:0.3:0.05") == (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3)
    assert parse_grid("0.1:0.35:0.1") == (0.1, 0.2, 0.3)  # STOP off the grid: not included
    assert parse_grid("2:2:1") == (2.0,)
    assert parse_grid(" -1:1:1 ") == (-1.0, 0.0, 1.0)
    assert parse_grid("1e-3:3e-3:1e-3") == (0.001, 0.002, 0.003)


def test_lists_are_sorted_and_repeats_dropped():
    assert parse_grid("1.5, 0.5,1,0.5") == (0.5, 1.0, 1.5)
    assert parse_grid("3") == (3.0,)
    assert parse_grid("0.1234567890123456") == (0.1234567890123456,)


@pytest.mark.parametrize("text,match", [
    ("nan,1", "must be finite"),
    ("0,inf", "must be finite"),
    ("0:nan:0.1", "must be finite"),
    ("0:4", "expected 3 numbers"),
    ("0:4:0.1:1", "expected 3 numbers"),
    ("0:4:0", "need STEP > 0 and STOP >= START"),
    ("0:4:-1", "need STEP > 0"),
    ("4:0:1", "STOP >= START"),
    ("", "is not valid"),
    ("0,,1", "is not valid"),
    ("a:b:c", "is not valid"),
    (f"0:{MAX_VALUES}:1", "at most 100,000"),
])
def test_bad_grids_are_one_line_errors_naming_the_parameter(text, match):
    with pytest.raises(InputError, match=match) as info:
        parse_grid(text, name="--thresholds")
    message = str(info.value)
    assert message.startswith(f"--thresholds {text!r}") and "\n" not in message


def test_the_largest_grid_is_accepted():
    assert len(parse_grid(f"1:{MAX_VALUES}:1")) == MAX_VALUES


def test_ranges():
    assert parse_range("45:80", positive=True) == (45.0, 80.0)
    assert parse_range("-1:1") == (-1.0, 1.0)
    assert parse_range("5:5", positive=True) == (5.0, 5.0)
    for text, match in (("80:45", "need MIN <= MAX"), ("45", "is not valid"),
                        ("1:2:3", "is not valid"), ("x:2", "is not valid"),
                        ("1:inf", "must be finite")):
        with pytest.raises(InputError, match=match):
            parse_range(text, name="--radius-range")
    with pytest.raises(InputError, match=r"need 0 < MIN <= MAX \[pixels\]"):
        parse_range("0:80", name="--radius-range", unit="pixels", positive=True)


def test_positive_numbers():
    messages = dict(not_a_number="no number", not_positive="not > 0")
    for text, value in (("0.5", 0.5), (" 2 ", 2.0), ("1e-300", 1e-300), ("5e-324", 5e-324)):
        assert parse_positive(text, **messages) == value
    for text, message in (("x", "no number"), ("", "no number"), ("1,5", "no number"),
                          ("0", "not > 0"), ("-0.0", "not > 0"), ("-3", "not > 0"),
                          ("nan", "not > 0"), ("inf", "not > 0"), ("-inf", "not > 0")):
        with pytest.raises(InputError) as info:
            parse_positive(text, **messages)
        assert str(info.value) == message


def test_imports_no_numpy():
    code = ("import sys, forcetopo.grids, forcetopo.defaults\n"
            "forcetopo.grids.parse_grid('0:4:0.02')\n"
            "assert 'numpy' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
