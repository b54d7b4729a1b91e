"""Text input for the importers: plain or gzip'd files read line by line with line numbers,
and numeric blocks parsed in one call (pandas' C reader or the project's kernel; no Python
loop over rows).

Every error is a :class:`~forcetopo.errors.FormatError` whose message starts with
``FILE: line L:``, so the CLI prints it as one line naming the place to look.
"""

from __future__ import annotations

import io
import os
import zlib
from pathlib import Path

import numpy as np

from ..errors import FormatError, InputError

__all__ = ["TextSource", "parse_rows", "file_record", "as_ids", "snippet", "num"]

_GZIP_MAGIC = b"\x1f\x8b"
_ID_LIMIT = float(2**53)
#: Bytes read at a time; a frame the kernel parses is parsed chunk by chunk, so this (not the
#: frame) is the text held in memory (pandas is given whole frames: ``_WHOLE_BYTES``).
_CHUNK_BYTES = 1 << 20
#: The most text of one frame's rows handed to pandas in one call (whole frames up to it: the
#: reader's fixed cost per call paid once per frame).
_WHOLE_BYTES = 64 << 20


def snippet(text: bytes | str, n: int = 40) -> str:
    """The start of a line of a file, quoted for a message (text, never ``b'...'``)."""
    if isinstance(text, (bytes, bytearray, memoryview)):
        text = bytes(text).decode("latin-1")
    return repr(text[:n])


def num(value) -> str:
    """A number for a message in plain digits (never ``np.float64(...)``): integers as
    integers, others as Python's shortest ``repr`` of the float."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    return repr(float(value))


class TruncatedInput(Exception):
    """The file ended (or its gzip stream broke off) in the middle of a record."""


class GzipStream(io.RawIOBase):
    """Decompress a gzip file (one or more members) as a raw stream that delivers every byte
    up to where a cut-off file ends, then raises EOFError (:class:`gzip.GzipFile` may drop
    the last decompressed block of a truncated file)."""

    def __init__(self, path: str):
        self._raw = open(path, "rb")
        self._z = zlib.decompressobj(wbits=31)
        self._pending = b""
        self._done = False

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        while not self._pending and not self._done:
            chunk = self._raw.read(1 << 20)
            if not chunk:
                self._done = True
                if not self._z.eof:
                    self._pending = self._z.flush()
                    if not self._pending:
                        raise EOFError("the gzip stream ends early (a truncated file)")
                break
            try:
                self._pending = self._z.decompress(chunk)
                while self._z.eof and self._z.unused_data:  # a further gzip member
                    rest = self._z.unused_data
                    self._z = zlib.decompressobj(wbits=31)
                    self._pending += self._z.decompress(rest)
            except zlib.error as exc:
                raise OSError(f"corrupt gzip data ({exc})") from None
        if not self._pending:
            return 0
        n = min(len(buffer), len(self._pending))
        buffer[:n] = self._pending[:n]
        self._pending = self._pending[n:]
        return n

    def close(self) -> None:
        self._raw.close()
        super().close()


class TextSource:
    """A text file opened for sequential reading, counting lines (1-based).

    Gzip'd files (``.gz`` or the gzip signature) are decompressed on the fly. A file holding
    NUL bytes or bytes that are not ASCII/UTF-8 in its first 64 KiB is refused as binary.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file should be, for messages (e.g. ``"LAMMPS atoms dump"``).
    """

    def __init__(self, path: str | os.PathLike, what: str):
        self.path = str(path)
        self.what = what
        if os.path.isdir(self.path):
            raise InputError(f"{self.path}: is a directory; give the {what} file")
        if not os.path.exists(self.path):
            raise InputError(f"{self.path}: no such file; check the path of the {what}")
        with open(self.path, "rb") as fh:
            head = fh.read(2)
        self.compressed = head == _GZIP_MAGIC
        self._fh = GzipStream(self.path) if self.compressed else open(self.path, "rb")
        self._buf = b""  # read ahead; self._pos: where the unread part starts
        self._pos = 0
        self._eof = False
        self._error = None  # why the stream broke off (a cut gzip file), raised when reached
        self.line = 0  # number of the last line read
        self.last_line_unterminated = False
        self._check_text()

    def _check_text(self) -> None:
        with open(self.path, "rb") as fh:
            head = fh.read(65536)
        if self.compressed:  # the start of the text, even of a cut-off file
            try:
                head = zlib.decompressobj(wbits=31).decompress(head, 65536)
            except zlib.error as exc:
                raise FormatError(f"{self.path}: line 1: unreadable gzip data ({exc}); "
                                  f"expected a {self.what}") from None
        if b"\0" in head:
            raise FormatError(f"{self.path}: line 1: binary data, not a text {self.what}; "
                              "check the file (LAMMPS: dump style custom/local, not binary)")
        try:
            head.decode("utf-8")
        except UnicodeDecodeError as exc:
            if exc.start < len(head) - 4:  # not just a character cut at the peek's end
                line = head[: exc.start].count(b"\n") + 1
                raise FormatError(f"{self.path}: line {line}: bytes that are not text; "
                                  f"expected a {self.what}") from None

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> "TextSource":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def where(self, line: int | None = None) -> str:
        """``"FILE: line L"`` for ``line`` (default: the last line read)."""
        return f"{self.path}: line {self.line if line is None else line}"

    def _fill(self, size: int = _CHUNK_BYTES) -> int:
        """Read the next ``size`` bytes of the file into the buffer; return the bytes added."""
        try:
            chunk = self._fh.read(size)
        except (EOFError, zlib.error, OSError) as exc:
            chunk, self._error = b"", str(exc)
        if not chunk:
            self._eof = True
        self._buf = self._buf[self._pos:] + chunk if self._pos < len(self._buf) else chunk
        self._pos = 0
        return len(chunk)

    def readline(self) -> bytes | None:
        """The next line without its newline, or None at the end of the file.

        Raises
        ------
        TruncatedInput
            If the file ends inside the line (no line end) or a gzip stream ends early.
        """
        while True:
            end = self._buf.find(b"\n", self._pos)
            if end >= 0:
                text = self._buf[self._pos:end]
                self._pos = end + 1
                self.line += 1
                return text.rstrip(b"\r")
            if self._eof:
                if self._error is not None:
                    raise TruncatedInput(self._error)
                if self._pos < len(self._buf):
                    self._pos = len(self._buf)
                    raise TruncatedInput(f"line {self.line + 1} has no line end")
                return None
            self._fill()

    def read_block(self, count: int) -> tuple[memoryview, int, int]:
        """The next ``count`` lines as one block of text (fewer at the end of the file), how
        many there are and the number of the first. Sets ``last_line_unterminated``.

        The lines are found with numpy on the buffer (no Python loop over them).

        Raises
        ------
        TruncatedInput
            If a gzip stream ends early.
        """
        first = self.line + 1
        have = self._buf.count(b"\n", self._pos)
        while have < count and not self._eof:
            start = len(self._buf) - self._pos
            if self._fill():
                have += self._buf.count(b"\n", start)
        if self._error is not None and have < count:
            raise TruncatedInput(self._error)
        view = memoryview(self._buf)
        if count == 0:
            data, n = view[self._pos:self._pos], 0
        elif have >= count:
            marks = np.frombuffer(self._buf, dtype=np.uint8, offset=self._pos) == 10
            end = self._pos + int(np.flatnonzero(marks)[count - 1]) + 1
            del marks
            data, n = view[self._pos:end], count
            self._pos = end
        else:  # the end of the file: what is left
            data, n = view[self._pos:], have + int(len(self._buf) > self._pos and
                                                   not self._buf.endswith(b"\n"))
            self._pos = len(self._buf)
        self.last_line_unterminated = n > 0 and bytes(data[-1:]) != b"\n"
        self.line += n
        return data, n, first

    def read_rows(self, count: int, ncols: int) -> tuple[np.ndarray, int, bool]:
        """Parse the next ``count`` lines of ``ncols`` numbers into a ``(rows, ncols)`` array.

        With pandas (>= 3.1) a frame of plain numbers of between ``_pandas.MIN_BYTES`` and
        :data:`_WHOLE_BYTES` of text is read whole, in one call of its C reader (the array
        is then pandas', in Fortran order); everything else is parsed chunk by chunk by the
        project's kernel (the text of a whole frame is then never held), which also finds
        and names a bad line.

        Returns the array (fewer rows at the end of the file), the number of the first line,
        and whether the file ended inside a line (``last_line_unterminated``; that line is
        not parsed).

        Raises
        ------
        FormatError
            Naming the line that is not ``ncols`` numbers.
        TruncatedInput
            If a gzip stream ends early.
        """
        first = self.line + 1
        self.last_line_unterminated = False
        whole = self._whole_block(count, ncols)
        if whole is not None:
            return whole, first, False
        out = np.empty((count, ncols), dtype=np.float64)
        done = 0
        while done < count:
            have = self._buf.count(b"\n", self._pos)
            if have == 0:
                if self._eof:
                    if self._error is not None:
                        raise TruncatedInput(self._error)
                    self.last_line_unterminated = self._pos < len(self._buf)
                    self._pos = len(self._buf)
                    break
                self._fill()
                continue
            k = min(have, count - done)
            if k == have:
                end = self._buf.rfind(b"\n") + 1
            else:
                marks = np.frombuffer(self._buf, dtype=np.uint8, offset=self._pos) == 10
                end = self._pos + int(np.flatnonzero(marks)[k - 1]) + 1
                del marks
            part = out[done:done + k]  # parsed in place (rows of a C array: C-contiguous)
            got = parse_rows(memoryview(self._buf)[self._pos:end], ncols, path=self.path,
                             first_line=first + done, nrows=k, out=part)
            if got is not part:
                part[...] = got
            done += k
            self._pos = end
            self.line += k
        return out[:done], first, self.last_line_unterminated

    def _whole_block(self, count: int, ncols: int) -> np.ndarray | None:
        """The next ``count`` lines parsed by pandas in one call, if they are at least
        ``_pandas.MIN_BYTES`` and at most :data:`_WHOLE_BYTES` of text and pandas reads
        them (plain numbers of that shape); else None, nothing consumed, and the caller
        parses them chunk by chunk with the kernel."""
        from . import _pandas

        if _pandas._READER is False or count * ncols * 2 < _pandas.MIN_BYTES:
            return None
        have = self._buf.count(b"\n", self._pos)
        while have < count and not self._eof and len(self._buf) - self._pos < _WHOLE_BYTES:
            start = len(self._buf) - self._pos
            # the rest of the frame at the mean line length so far, in one read (a little
            # more, so that one read mostly does)
            need = (count - have) * (start // have if have else 64) * 41 // 40 + 4096
            if self._fill(max(_CHUNK_BYTES, min(need, _WHOLE_BYTES))):
                have += self._buf.count(b"\n", start)
        if have < count:
            return None  # a frame of more text, or the end of the file: the chunked path
        if have - count < 4096:  # the lines after the frame, stepped back over
            end = self._buf.rfind(b"\n", self._pos) + 1
            for _ in range(have - count):
                end = self._buf.rfind(b"\n", self._pos, end - 1) + 1
        else:
            marks = np.frombuffer(self._buf, dtype=np.uint8, offset=self._pos) == 10
            end = self._pos + int(np.flatnonzero(marks)[count - 1]) + 1
            del marks
        if end - self._pos > _WHOLE_BYTES or not _pandas.usable():
            return None
        data = _pandas.pandas_block(memoryview(self._buf)[self._pos:end], count, ncols)
        if data is not None:
            self._pos = end
            self.line += count
        return data

    def read_lines(self, count: int) -> tuple[list[bytes], int]:
        """The next ``count`` lines (fewer at the end of the file), each with its line end,
        and the number of the first.

        Raises
        ------
        TruncatedInput
            If a gzip stream ends early.
        """
        data, _, first = self.read_block(count)
        return bytes(data).splitlines(keepends=True), first


def parse_rows(lines: list[bytes] | bytes, ncols: int, *, path: str, first_line: int,
               delimiter: str | None = None, nrows: int | None = None,
               out: np.ndarray | None = None) -> np.ndarray:
    """Parse ``lines`` of ``ncols`` numbers each into an ``(len(lines), ncols)`` float64 array.

    One call of the project's Numba kernel (:mod:`._parse`, correctly rounded), so the
    numbers written with ``%.17g`` come back bit for bit; ``numpy.loadtxt`` for what it does
    not read. On failure the offending line is found and named. (Whole frames of plain
    numbers may have gone to pandas' C reader before: :meth:`TextSource.read_rows`.)

    Parameters
    ----------
    lines : list of bytes, or bytes
        The lines, or their text joined (then ``nrows`` says how many).
    ncols : int
        Numbers per line.
    path : str
        File name for messages.
    first_line : int
        Line number of ``lines[0]`` in the file (1-based).
    delimiter : str, optional
        Column separator (default: any whitespace).
    out : ndarray, optional
        Joined text only: a C-contiguous ``(nrows, ncols)`` float64 array the numbers are
        parsed into (the result is then ``out``, or a new array on the slow path).
    """
    from ._parse import parse_block

    if isinstance(lines, (bytes, memoryview)):
        count = int(nrows)
        if count:
            data = parse_block(lines, count, ncols, comma=delimiter == ",", out=out)
            if data is not None:
                return data
        lines = bytes(lines).splitlines(keepends=True)  # the slow path: find what is wrong
    else:
        count = len(lines)
        if count:
            data = parse_block(b"".join(lines), count, ncols, comma=delimiter == ",")
            if data is not None:
                return data
    if not lines:
        return np.empty((0, ncols), dtype=np.float64)
    try:
        data = np.loadtxt(lines, dtype=np.float64, delimiter=delimiter, ndmin=2,
                          comments=None, encoding="latin-1")
    except ValueError:
        data = None
    if data is not None and data.shape == (len(lines), ncols):
        return data
    for k, raw in enumerate(lines):  # error path only: find the first bad line
        text = raw.decode("latin-1").strip()
        fields = [v for v in (text.split(delimiter) if delimiter else text.split())]
        line = first_line + k
        if len(fields) != ncols:
            raise FormatError(f"{path}: line {line}: {len(fields)} values where the header "
                              f"names {ncols} columns; check the file (a cut or mixed-up "
                              "frame?)")
        for v in fields:
            try:
                float(v)
            except ValueError:
                raise FormatError(f"{path}: line {line}: {snippet(v, 30)} is not a "
                                  "number") from None
    raise FormatError(f"{path}: line {first_line}: unreadable numbers")  # pragma: no cover


def file_record(path: str, role: str) -> dict:
    """Provenance of one input file: path as given, absolute path, size and mtime (UTC)."""
    from datetime import datetime, timezone

    st = os.stat(path)
    return {
        "role": role, "path": str(path), "absolute_path": str(Path(path).resolve()),
        "bytes": int(st.st_size),
        "modified_utc": datetime.fromtimestamp(st.st_mtime, timezone.utc).isoformat(
            timespec="seconds"),
    }


def as_ids(column: np.ndarray, path: str, first_line: int) -> np.ndarray:
    """A parsed column of ids (written as integers or floats) as int64; a value that is not a
    whole number is a FormatError naming its line (``first_line`` is row 0's)."""
    # ids up to 2**53 are exact in the parsed doubles; beyond, two ids may read as one
    big = ~(np.abs(column) <= _ID_LIMIT)
    if big.any():
        k = int(np.argmax(big))
        raise FormatError(f"{path}: line {first_line + k}: id {num(column[k])} is beyond "
                          f"2**53 = {int(_ID_LIMIT)}, the largest id read exactly; renumber "
                          "the particles (LAMMPS: reset_atom_ids)")
    ids = column.astype(np.int64)
    bad = ids != column
    if bad.any():
        k = int(np.argmax(bad))
        raise FormatError(f"{path}: line {first_line + k}: id {num(column[k])} is not a whole "
                          "number")
    return ids
