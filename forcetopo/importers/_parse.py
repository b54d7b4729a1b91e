"""Numba parser of blocks of decimal numbers, correctly rounded (the numbers of a ``%.17g``
dump come back bit for bit, as ``float()`` gives them).

The rows of plain numbers go to pandas' C reader (:mod:`._pandas`); this kernel parses what
pandas is not given or refuses (``nan``, ``inf``, CR line ends, bad rows: the caller then
names the line), the lists of lines of the CSV and ``.fstat`` readers, and everything when
pandas is missing, so that every file reads to the numbers it always read.
``numpy.loadtxt`` parses about 8.5e5 four-column rows per CPU second here, below the 1e6
contact rows per second the importers must reach (``docs/benchmarks.md``, "Import").

Each token is read as a decimal mantissa ``m`` (at most 18 significant digits) and exponent
``e``. Then ``m * 10**e`` is rounded to the nearest double:

* ``m < 2**53`` and ``|e| <= 22``: one IEEE multiplication or division of two exact doubles,
  correctly rounded by IEEE arithmetic (Clinger's fast path; integers and short decimals);
* otherwise the Eisel-Lemire algorithm (Lemire, "Number parsing at a gigabyte per second",
  Software: Practice and Experience 51, 2021; the form of Go's ``strconv``): ``m``
  normalised to 64 bits times the top 128 bits of ``10**e`` (a table built from exact
  integers, rounded down) gives the 54 leading bits of the product; where the dropped bits
  could change the rounding (a near tie) the token is handed to Python's ``float()``, as are
  tokens the kernel does not read (``nan``, ``inf``, more than 18 digits, exponents outside
  the table, results that would be subnormal or infinite).

A block with a token that is not a number, or rows with another number of values than
``ncols``, is reported as a failure, and the caller finds and names the bad line.
"""

from __future__ import annotations

import numpy as np
from numba import literal_unroll

from .._numba import jit, jit_inline

__all__ = ["parse_block"]

#: Powers of ten of the table: ``10**e`` for ``_EMIN <= e <= _EMAX``.
_EMIN, _EMAX = -342, 308


def _power_table():
    """``10**e`` as the top 128 bits of its binary expansion, rounded down (two uint64,
    high and low): ``10**e = (hi * 2**64 + lo + delta) * 2**(floor(e log2 10) - 127)``,
    ``0 <= delta < 1``."""
    hi = np.zeros(_EMAX - _EMIN + 1, dtype=np.uint64)
    lo = np.zeros(_EMAX - _EMIN + 1, dtype=np.uint64)
    for e in range(_EMIN, _EMAX + 1):
        if e >= 0:
            v = 10**e
            b = v.bit_length()
            w = v >> (b - 128) if b > 128 else v << (128 - b)
        else:
            d = 10**-e
            k = d.bit_length() + 127  # 2**k // d has 128 or 129 bits
            w = (1 << k) // d
            if w.bit_length() > 128:
                w = (1 << (k - 1)) // d
        assert w.bit_length() == 128
        hi[e - _EMIN] = w >> 64
        lo[e - _EMIN] = w & ((1 << 64) - 1)
    return hi, lo


_P10_HI, _P10_LO = _power_table()
_EXACT = np.array([10.0**k for k in range(23)])
#: ``2**k`` for ``k = -1074 .. 971`` (index ``k + 1074``): a 53-bit mantissa times one of
#: these is the double of that mantissa and binary exponent, exactly.
_POW2 = np.ldexp(1.0, np.arange(-1074, 972))

_M32 = np.uint64(0xFFFFFFFF)
_ALL_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
_U1 = np.uint64(1)
_U0 = np.uint64(0)


@jit_inline
def _mul64(a, b):
    """The 128-bit product of two uint64 as (high, low) uint64."""
    s32 = np.uint64(32)
    a_lo = a & _M32
    a_hi = a >> s32
    b_lo = b & _M32
    b_hi = b >> s32
    p0 = a_lo * b_lo
    p1 = a_lo * b_hi
    p2 = a_hi * b_lo
    p3 = a_hi * b_hi
    mid = (p0 >> s32) + (p1 & _M32) + (p2 & _M32)
    low = (p0 & _M32) | (mid << s32)
    high = p3 + (p1 >> s32) + (p2 >> s32) + (mid >> s32)
    return high, low


@jit_inline
def _eisel_lemire(m, e, p_hi, p_lo):
    """The double nearest to ``m * 10**e`` (``0 < m < 10**19``, ``_EMIN <= e <= _EMAX``;
    ``p_hi, p_lo``: the table's 128 bits of ``10**e``) as a 53-bit mantissa and a biased
    binary exponent (the value is ``mant * 2**(exp2 - 1075)``), with ok=False where the
    128-bit product cannot decide (a near tie, a subnormal or infinite result)."""
    clz = 0  # leading zero bits of m, found by halving: w is m shifted left by clz
    w = m
    for bits in literal_unroll((32, 16, 8, 4, 2, 1)):  # unrolled: constant shifts
        if w <= _ALL_ONES >> np.uint64(bits):  # w's top `bits` bits are zero
            clz += bits
            w <<= np.uint64(bits)
    exp2 = ((217706 * e) >> 16) + 64 + 1023 - clz  # floor(e log2 10) = (217706 e) >> 16
    x_hi, x_lo = _mul64(w, p_hi)
    mask9 = np.uint64(0x1FF)
    if (x_hi & mask9) == mask9 and x_lo + w < w:  # the low bits may carry: widen
        y_hi, y_lo = _mul64(w, p_lo)
        merged_hi = x_hi
        merged_lo = x_lo + y_hi
        if merged_lo < x_lo:
            merged_hi += _U1
        if (merged_hi & mask9) == mask9 and merged_lo + _U1 == _U0 and y_lo + w < w:
            return _U0, 0, False
        x_hi = merged_hi
        x_lo = merged_lo
    msb = x_hi >> np.uint64(63)
    mant = x_hi >> (msb + np.uint64(9))
    exp2 -= 1 - int(msb)
    if x_lo == _U0 and (x_hi & mask9) == _U0 and (mant & np.uint64(3)) == _U1:
        return _U0, 0, False  # a tie (or nearly): undecided here
    mant += mant & _U1
    mant >>= _U1
    if mant >> np.uint64(53) > _U0:
        mant >>= _U1
        exp2 += 1
    if exp2 <= 0 or exp2 >= 0x7FF:
        return _U0, 0, False  # subnormal, overflow
    return mant, exp2, True


@jit
def _parse(buf, nrows, ncols, comma, out, todo, p_hi, p_lo, exact, pow2):
    """Fill ``out`` (nrows, ncols); return (status, count of fallbacks). Status 0 ok,
    1 a token that is not a number or a row of another length."""
    n = buf.size
    i = 0
    row = 0
    col = 0
    nfall = 0
    while i < n:
        c = buf[i]
        if c == 32 or c == 9 or c == 13 or (comma and c == 44 and col > 0):
            i += 1
            continue
        if c == 10:
            if col != 0:
                if col != ncols:
                    return 1, nfall
                row += 1
                col = 0
            i += 1
            continue
        if row >= nrows or col >= ncols:
            return 1, nfall
        start = i
        neg = False
        if c == 45 or c == 43:
            neg = c == 45
            i += 1
        m = np.uint64(0)
        digits = 0
        e = 0
        seen = False
        while i < n and 48 <= buf[i] <= 57:
            seen = True
            if digits > 0 or buf[i] != 48:
                if digits < 19:
                    m = m * np.uint64(10) + np.uint64(buf[i] - 48)
                else:
                    e += 1
                digits += 1
            i += 1
        if i < n and buf[i] == 46:
            i += 1
            while i < n and 48 <= buf[i] <= 57:
                seen = True
                if digits > 0 or buf[i] != 48:
                    if digits < 19:
                        m = m * np.uint64(10) + np.uint64(buf[i] - 48)
                        e -= 1
                    digits += 1
                else:
                    e -= 1
                i += 1
        good = seen
        if good and i < n and (buf[i] == 101 or buf[i] == 69):
            i += 1
            eneg = False
            if i < n and (buf[i] == 45 or buf[i] == 43):
                eneg = buf[i] == 45
                i += 1
            ev = 0
            edig = 0
            while i < n and 48 <= buf[i] <= 57:
                if ev < 100000:
                    ev = ev * 10 + (buf[i] - 48)
                edig += 1
                i += 1
            if edig == 0:
                good = False
            e += -ev if eneg else ev
        # the token must end here
        if i < n and not (buf[i] == 32 or buf[i] == 9 or buf[i] == 10 or buf[i] == 13
                          or (comma and buf[i] == 44)):
            good = False
            while i < n and not (buf[i] == 32 or buf[i] == 9 or buf[i] == 10
                                 or buf[i] == 13 or (comma and buf[i] == 44)):
                i += 1
        value = 0.0
        ok = False
        if good and digits <= 18:
            if m == _U0:
                ok = True
            elif m < np.uint64(9007199254740992) and -22 <= e <= 22:
                # Clinger: one correctly rounded operation on two exact doubles
                value = float(m) * exact[e] if e >= 0 else float(m) / exact[-e]
                ok = True
            elif _EMIN <= e <= _EMAX:
                mant, exp2, ok = _eisel_lemire(m, e, p_hi[e - _EMIN], p_lo[e - _EMIN])
                if ok:
                    value = float(mant) * pow2[exp2 - 1]  # mant * 2**(exp2 - 1075), exact
        if ok:
            out[row, col] = -value if neg else value
        else:  # Python decides (nan, inf, long mantissas, undecided, or not a number)
            todo[nfall, 0] = row
            todo[nfall, 1] = col
            todo[nfall, 2] = start
            todo[nfall, 3] = i
            nfall += 1
            if nfall >= todo.shape[0]:
                return 2, nfall
        col += 1
    if col != 0:
        if col != ncols:
            return 1, nfall
        row += 1
    if row != nrows:
        return 1, nfall
    return 0, nfall


def parse_block(data: bytes, nrows: int, ncols: int, *, comma: bool = False,
                out: np.ndarray | None = None):
    """``nrows`` lines of ``ncols`` numbers in ``data`` as an (nrows, ncols) float64 array,
    or None if the block is not that (the caller then names the bad line).

    Parameters
    ----------
    data : bytes
        The lines, each ending with a newline (the last may lack it).
    comma : bool
        Values separated by commas (CSV) instead of white space.
    out : ndarray, optional
        A C-contiguous (nrows, ncols) float64 array to fill and return (no copy of the
        numbers); on failure its content is undefined.
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    if out is None:
        out = np.empty((nrows, ncols), dtype=np.float64)
    cap = 64
    while True:
        todo = np.empty((cap, 4), dtype=np.int64)
        status, nfall = _parse(buf, nrows, ncols, comma, out, todo, _P10_HI, _P10_LO, _EXACT,
                                     _POW2)
        if status != 2:
            break
        cap *= 16
    if status != 0:
        return None
    for row, col, start, end in todo[:nfall]:
        try:
            out[row, col] = float(data[start:end])
        except ValueError:
            return None
    return out
