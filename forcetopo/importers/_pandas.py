"""Blocks of white-space separated numbers parsed by pandas' C reader (``pandas.read_csv``,
``engine="c"``), the maintained parser of the field for rows of numbers.

The importers keep the structure of the files (headers, ``ITEM:`` blocks, frames, the
checks) and hand only the rows of numbers to pandas. A block is handed over only if its
bytes are plain decimal syntax (digits, ``+ - . e E``, space, tab, line feed), and pandas'
answer is taken only if it is exactly ``nrows`` rows of ``ncols`` float64 values, none of
them an empty field; anything else (``nan``, ``inf``, CR line ends, a word, a short or long
row, a blank line) returns None and the caller parses the block with the project's own
kernel (:mod:`._parse`), which reads what it always read and finds and names the bad line.

Bit for bit: pandas >= 3.1 converts with the fast_float library, correctly rounded (one
converter for every ``float_precision``), so the numbers are those of ``float()`` and of the
kernel (``tests/test_import_pandas.py``). Older pandas is not used: its default converter
misses correct rounding in the last bit on about a third of random decimal strings, and its
exact ``float_precision="round_trip"`` is several times slower than the kernel
(``docs/import.md``, "Speed"); the kernel then parses every block.
"""

from __future__ import annotations

import csv
import io

import numpy as np

__all__ = ["pandas_block", "usable", "MIN_BYTES"]

#: The bytes of a block pandas is given: decimal numbers and white space, nothing else.
_PLAIN = b"0123456789+-.eE \t\n"

#: Blocks smaller than this go to the kernel: below it pandas' fixed cost per call (about a
#: millisecond) is more than the parse, and a small file does not pay for importing pandas.
MIN_BYTES = 1 << 18

_READER = None  # the pandas module, or False when it is missing or older than 3.1


def _reader():
    global _READER
    if _READER is None:
        try:
            import pandas as pd
        except ImportError:  # Python 3.10: pandas 3.1 needs 3.11
            _READER = False
        else:
            version = tuple(int(v) for v in pd.__version__.split(".")[:2])
            _READER = pd if version >= (3, 1) else False
    return _READER


def usable() -> bool:
    """Whether pandas >= 3.1 is there to parse rows (imports it on the first call)."""
    return _reader() is not False


def pandas_block(data: bytes | memoryview, nrows: int, ncols: int) -> np.ndarray | None:
    r"""``nrows`` lines of ``ncols`` white-space separated numbers as an ``(nrows, ncols)``
    float64 array parsed by ``pandas.read_csv``, or None if the block is not plain numbers
    of that shape, is smaller than :data:`MIN_BYTES` (pandas' fixed cost per call, and its
    import, do not pay there), or pandas is missing or older than 3.1: the caller then
    parses it.

    One call of the reader with ``sep=" "`` (pandas' fastest tokenizer) if the first line
    is single-spaced (LAMMPS's own layout, a space after the last value or not), else (or
    if that does not give the shape) with ``sep=r"\s+"`` (tabs, padded columns).
    The array is pandas' own (Fortran order: its columns are contiguous), not a copy.

    Parameters
    ----------
    data : bytes or memoryview
        The lines, each ending with a line feed.
    nrows, ncols : int
        The shape the block must have.
    """
    if nrows <= 0 or len(data) < MIN_BYTES:
        return None
    pd = _reader()
    if pd is False:
        return None
    raw = data if isinstance(data, bytes) else bytes(data)
    if raw.translate(None, _PLAIN):  # a byte outside plain decimal syntax
        return None
    head = raw[:raw.find(b"\n")]  # the first line tells the layout
    if not (b"\t" in head or b"  " in head or head.startswith(b" ")):
        values = _read(pd, raw, nrows, ncols, True)
        if values is not None:
            return values
    return _read(pd, raw, nrows, ncols, False)  # tabs, padded columns; or a mixed layout


def _read(pd, raw: bytes, nrows: int, ncols: int, single: bool):
    r"""The block read with ``sep=" "`` (``single``) or ``sep=r"\s+"``, or None."""
    try:
        frame = pd.read_csv(io.BytesIO(raw), sep=" " if single else r"\s+", header=None,
                            engine="c", dtype=np.float64, quoting=csv.QUOTE_NONE,
                            keep_default_na=False, na_values=[""], low_memory=False)
    except (ValueError, pd.errors.ParserError, pd.errors.EmptyDataError):
        return None  # a token that is not a number, a row too long
    values = frame.to_numpy(dtype=np.float64, copy=False)
    if single and values.shape == (nrows, ncols + 1) and np.isnan(values[:, ncols]).all():
        values = values[:, :ncols]  # the empty field after a line's last space
    # the shape (pandas skips blank lines: a short block) and no empty field (a short row)
    if values.shape != (nrows, ncols) or np.isnan(values).any():
        return None
    return values
