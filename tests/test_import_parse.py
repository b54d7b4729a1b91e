"""The importers' number parser against Python's float(), bit for bit, on many random numbers
in the formats simulators write (%.17g, %.16g, %g, %.6e, integers), and its failures."""

from __future__ import annotations

import numpy as np
import pytest

from forcetopo.errors import FormatError
from forcetopo.importers._parse import parse_block
from forcetopo.importers._text import parse_rows


def _random_doubles(rng, n):
    mant = rng.random(n) * 2 - 1
    expo = rng.integers(-300, 300, n)
    wide = np.ldexp(mant, expo)
    dem = rng.standard_normal(n) * 10.0 ** rng.integers(-20, 10, n)  # DEM-like magnitudes
    return np.concatenate([wide, dem])


@pytest.mark.parametrize("fmt", ["%.17g", "%.16g", "%.15g", "%g", "%.6e", "%r"])
def test_bit_for_bit_like_float(fmt):
    rng = np.random.default_rng(sum(fmt.encode()))
    values = _random_doubles(rng, 100_000)
    texts = [(fmt % v) if fmt != "%r" else repr(float(v)) for v in values]
    data = ("\n".join(" ".join(texts[k:k + 4]) for k in range(0, len(texts), 4)) + "\n").encode()
    got = parse_block(data, len(texts) // 4, 4)
    want = np.array([float(t) for t in texts]).reshape(-1, 4)
    assert got is not None
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


def test_special_tokens_and_edges():
    texts = ["0", "-0", "+1", "1e5", "1E-5", "-nan", "inf", "-inf", "1e-320", "5e-324",
             "1.7976931348623157e308", "0.000000000000000000000123", "123456789012345678901234",
             "00012.5000", "9007199254740993", "2.2250738585072014e-308", "-1.5", "7."]
    data = (" ".join(texts) + "\n").encode()
    got = parse_block(data, 1, len(texts))
    want = np.array([float(t) for t in texts])
    assert np.array_equal(got.view(np.uint64)[0][~np.isnan(want)],
                          want.view(np.uint64)[~np.isnan(want)])
    assert np.isnan(got[0][np.isnan(want)]).all()
    assert np.signbit(got[0, 1])


def test_structure_errors_are_none():
    assert parse_block(b"1 2\n3\n", 2, 2) is None  # a short row
    assert parse_block(b"1 2\n3 4 5\n", 2, 2) is None
    assert parse_block(b"1 2\n3 x\n", 2, 2) is None
    assert parse_block(b"1 2\n", 2, 2) is None  # fewer rows
    assert parse_block(b"1,2\n3,4\n", 2, 2, comma=True).tolist() == [[1, 2], [3, 4]]
    assert parse_block(b"1 2\r\n3 4", 2, 2).tolist() == [[1, 2], [3, 4]]


def test_parse_rows_names_the_line():
    with pytest.raises(FormatError, match=r"f.dump: line 12: '1\.2\.3' is not a number"):
        parse_rows([b"1 2\n", b"1 1.2.3\n"], 2, path="f.dump", first_line=11)
    with pytest.raises(FormatError, match=r"f.dump: line 11: 3 values where the header names 2"):
        parse_rows([b"1 2 3\n", b"1 2\n"], 2, path="f.dump", first_line=11)
