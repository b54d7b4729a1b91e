"""Numba parser of blocks of decimal numbers, correctly rounded (the numbers of a ``%.17g``
dump come back bit for bit, as ``float()`` gives them).

Measured need: ``numpy.loadtxt`` parses about 8.5e5 four-column rows per CPU second here,
below the 1e6 contact rows per second the importers must reach; this kernel does 3.9e6
(``docs/benchmarks.md``, "Import").

Each token is read as a decimal mantissa ``m`` (at most 18 significant digits) and exponent
``e``. Then ``m * 10**e`` is rounded to the nearest double:

* ``m < 2**53`` and ``|e| <= 22``: one IEEE multiplication or division of two exact doubles,
  correctly rounded by IEEE arithmetic (Clinger's fast path; integers and short decimals);
* otherwise ``m`` (split exactly into two doubles) times ``10**e`` as a double-double (a table
  built from exact rationals, relative error below 2**-105) in double-double arithmetic (Dekker
  products, error below 2**-100 of the result); the rounded sum is the correctly rounded value
  unless the exact residual lies within that error of a rounding midpoint, in which case the
  token is handed to Python's ``float()``, as are tokens the kernel does not read (``nan``,
  ``inf``, more than 18 digits, exponents beyond +-290, results that would be subnormal).

A block with a token that is not a number, or rows with another number of values than
``ncols``, is reported as a failure, and the caller finds and names the bad line.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from .._numba import jit

__all__ = ["parse_block"]

_EMIN, _EMAX = -330, 310


def _power_table():
    hi = np.zeros(_EMAX - _EMIN + 1)
    lo = np.zeros(_EMAX - _EMIN + 1)
    for e in range(_EMIN, _EMAX + 1):
        exact = Fraction(10) ** e
        try:
            h = float(exact)
        except OverflowError:  # pragma: no cover - outside the range used
            continue
        hi[e - _EMIN] = h
        lo[e - _EMIN] = float(exact - Fraction(h))
    return hi, lo


_P10_HI, _P10_LO = _power_table()
_EXACT = np.array([10.0**k for k in range(23)])

_SPLIT = 134217729.0  # 2**27 + 1, Veltkamp splitting


@jit
def _two_prod(a, b):
    p = a * b
    t = _SPLIT * a
    ah = t - (t - a)
    al = a - ah
    t = _SPLIT * b
    bh = t - (t - b)
    bl = b - bh
    err = ((ah * bh - p) + ah * bl + al * bh) + al * bl
    return p, err


@jit
def _to_double(m, e, p_hi, p_lo, exact):
    """m * 10**e rounded to nearest, or NaN with ok=False when undecided."""
    if m == 0:
        return 0.0, True
    if m < 9007199254740992 and -22 <= e <= 22:
        if e >= 0:
            return float(m) * exact[e], True
        return float(m) / exact[-e], True
    if e < -290 or e > 290:
        return 0.0, False
    mh = float(m)
    ml = float(np.int64(m) - np.int64(mh))
    ph = p_hi[e - _EMIN]
    pl = p_lo[e - _EMIN]
    p, perr = _two_prod(mh, ph)
    t = perr + (mh * pl + ml * ph) + ml * pl
    s = p + t
    bb = s - p
    err = (p - (s - bb)) + (t - bb)  # exact: p + t = s + err
    if not (abs(s) > 1e-290 and abs(s) < 1e290):
        return 0.0, False
    f, k = math.frexp(s)
    half_up = math.ldexp(0.5, k - 53)
    half_dn = half_up * 0.5 if abs(f) == 0.5 else half_up
    bound = abs(s) * 1.0e-30  # ~2**-100
    if s > 0:
        d = min(abs(err - half_up), abs(err + half_dn))
    else:
        d = min(abs(err + half_up), abs(err - half_dn))
    if d <= bound:
        return 0.0, False
    return s, True


@jit
def _parse(buf, nrows, ncols, comma, out, todo, p_hi, p_lo, exact):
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
            value, ok = _to_double(m, e, p_hi, p_lo, exact)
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


def parse_block(data: bytes, nrows: int, ncols: int, *, comma: bool = False):
    """``nrows`` lines of ``ncols`` numbers in ``data`` as an (nrows, ncols) float64 array,
    or None if the block is not that (the caller then names the bad line).

    Parameters
    ----------
    data : bytes
        The lines, each ending with a newline (the last may lack it).
    comma : bool
        Values separated by commas (CSV) instead of white space.
    """
    buf = np.frombuffer(data, dtype=np.uint8)
    out = np.empty((nrows, ncols), dtype=np.float64)
    cap = 64
    while True:
        todo = np.empty((cap, 4), dtype=np.int64)
        status, nfall = _parse(buf, nrows, ncols, comma, out, todo, _P10_HI, _P10_LO, _EXACT)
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
