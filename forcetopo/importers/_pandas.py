"""Blocks of white-space separated numbers parsed by pandas' C reader (``pandas.read_csv``,
``engine="c"``), the maintained parser of the field for rows of numbers.

The importers keep the structure of the files (headers, ``ITEM:`` blocks, frames, the
checks) and hand only the rows of numbers to pandas. A block is handed over only if its
bytes are plain decimal syntax (digits, ``+ - . e E``, space, tab, line feed), and pandas'
answer is taken only if it is exactly ``nrows`` rows of ``ncols`` float64 values, none of
them an empty field; anything else (``nan``, ``inf``, CR line ends, a word, a short or long
row, a blank line) returns None and the caller parses the block with the project's own kernel (:mod:`._parse`), which
reads what it always read and finds and names the bad line.

Bit for bit: pandas >= 3.1 converts with the fast_float library (correctly rounded, one
converter for every ``float_precision``); before 3.1 the default converter may differ from
correct rounding in the last bit, so there ``float_precision="round_trip"`` (Python's own
conversion) is asked for. Either way the numbers are those of ``float()`` and of the kernel
(``tests/test_import_parse.py``).
"""

from __future__ import annotations

import csv
import io

import numpy as np

__all__ = ["pandas_block"]

#: The bytes of a block pandas is given: decimal numbers and white space, nothing else.
_PLAIN = b"0123456789+-.eE \t\n"

_READER = None  # (pandas module, extra keywords), or False once pandas is found missing


def _reader():
    global _READER
    if _READER is None:
        try:
            import pandas as pd
        except ImportError:  # pragma: no cover - pandas is a dependency
            _READER = False
        else:
            major, minor = (int(v) for v in pd.__version__.split(".")[:2])
            extra = {} if (major, minor) >= (3, 1) else {"float_precision": "round_trip"}
            _READER = (pd, extra)
    return _READER


def pandas_block(data: bytes | memoryview, nrows: int, ncols: int) -> np.ndarray | None:
    r"""``nrows`` lines of ``ncols`` white-space separated numbers as an ``(nrows, ncols)``
    float64 array parsed by ``pandas.read_csv``, or None if the block is not plain numbers
    of that shape (or pandas is missing): the caller then parses it itself.

    The block is read first with ``sep=" "``, pandas' fastest tokenizer, which fits lines of
    single spaces (LAMMPS's own layout, a space after the last value or not); if that does
    not give the shape, again with ``sep=r"\s+"`` (tabs, padded columns).

    Parameters
    ----------
    data : bytes or memoryview
        The lines, each ending with a line feed.
    nrows, ncols : int
        The shape the block must have.
    """
    reader = _reader()
    if not reader or nrows <= 0:
        return None
    pd, extra = reader
    raw = bytes(data)
    if raw.translate(None, _PLAIN):  # a byte outside plain decimal syntax
        return None
    for single in (True, False):
        values = _read(pd, raw, nrows, ncols, single, extra)
        if values is not None:
            return values
    return None


def _read(pd, raw: bytes, nrows: int, ncols: int, single: bool, extra: dict):
    r"""The block read with ``sep=" "`` (``single``) or ``sep=r"\s+"``, or None."""
    try:
        frame = pd.read_csv(io.BytesIO(raw), sep=" " if single else r"\s+", header=None,
                            engine="c", dtype=np.float64, quoting=csv.QUOTE_NONE,
                            keep_default_na=False, na_values=[""], **extra)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return None  # a token that is not a number, a row too long
    values = frame.to_numpy(dtype=np.float64)
    if single and values.shape == (nrows, ncols + 1) and np.isnan(values[:, ncols]).all():
        values = values[:, :ncols]  # the empty field after a line's last space
    # the shape (pandas skips blank lines: a short block) and no empty field (a short row,
    # two spaces in a row read with sep=" ")
    if values.shape != (nrows, ncols) or np.isnan(values).any():
        return None
    return values
