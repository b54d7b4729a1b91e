"""Rows of numbers parsed by pandas' C reader: bit for bit Python's float() (and the project's
own kernel) on many random decimal strings, blocks that are not plain numbers left to the
kernel, and whole imports with pandas' rows equal to imports with the kernel's."""

from __future__ import annotations

from decimal import Decimal, getcontext

import h5py
import numpy as np
import pytest

pytest.importorskip("pandas", minversion="3.1")

from forcetopo.errors import FormatError  # noqa: E402
from forcetopo.importers import ImportOptions, _pandas, import_lammps  # noqa: E402
from forcetopo.importers._pandas import pandas_block  # noqa: E402
from forcetopo.importers._parse import parse_block  # noqa: E402
from forcetopo.importers._text import TextSource, parse_rows  # noqa: E402
from forcetopo.importers.lammps import iter_dump  # noqa: E402


@pytest.fixture(autouse=True)
def _pandas_for_small_blocks(monkeypatch):
    """pandas is given blocks of any size here (by default only those of 256 KiB on)."""
    monkeypatch.setattr(_pandas, "MIN_BYTES", 0)


def _digits(rng, lo, hi):
    return "".join(rng.choice(list("0123456789"), int(rng.integers(lo, hi))))


def _tokens(rng, n):
    """Decimal strings of every kind a simulator or a hand-made file may hold."""
    getcontext().prec = 900
    out = []
    for kind in rng.integers(0, 8, n):
        sign = "-" if rng.random() < 0.5 else ""
        if kind == 0:  # %.17g over the whole range of doubles
            out.append("%.17g" % (rng.standard_normal() * 10.0 ** int(rng.integers(-300, 300))))
        elif kind == 1:  # the shortest repr of random bit patterns
            v = np.int64(rng.integers(0, 2**63 - 2**52, dtype=np.int64)).view(np.float64)
            out.append(sign + repr(float(v)))
        elif kind == 2:  # long digit strings, with and without a fraction
            frac = _digits(rng, 0, 40)
            out.append(sign + _digits(rng, 1, 40) + ("." + frac if frac else ""))
        elif kind == 3:  # explicit exponents, many digits
            d = _digits(rng, 1, 25)
            out.append(sign + d[0] + "." + d[1:] + str(rng.choice(["e", "E"]))
                       + str(rng.choice(["", "+", "-"])) + str(int(rng.integers(0, 330))))
        elif kind == 4:  # short decimals
            out.append("%.*f" % (int(rng.integers(0, 8)), rng.standard_normal() * 100))
        elif kind == 5:  # exact midpoints between neighbouring doubles, and cuts of them
            v = abs(rng.standard_normal()) * 10.0 ** int(rng.integers(-30, 30))
            mid = format((Decimal(v) + Decimal(np.nextafter(v, np.inf))) / 2, "f")
            out.append(mid if rng.random() < 0.5 else mid[: int(rng.integers(18, 60))])
        elif kind == 6:  # subnormals and the edges of the range
            out.append("%.*g" % (int(rng.integers(1, 20)),
                                 rng.random() * 10.0 ** int(rng.integers(-324, -300))))
        else:  # integers, zeros and signs
            out.append(str(rng.choice(["0", "-0", "+0", "-0.0", "0e0", "00012", ".5", "5.",
                                       "+.5e-3", str(2**53 + 1), str(2**63), str(2**64 + 1),
                                       "1" * 25, str(int(rng.integers(-2**62, 2**62)))])))
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_bit_for_bit_like_float_on_random_decimal_strings(seed):
    rng = np.random.default_rng(seed)
    # overflows (inf): below
    texts = [t for t in _tokens(rng, 30_000) if abs(float(t)) != np.inf]
    ncols = 6
    texts = texts[: len(texts) // ncols * ncols]
    data = ("\n".join(" ".join(texts[k:k + ncols]) for k in range(0, len(texts), ncols))
            + "\n").encode()
    want = np.array([float(t) for t in texts]).reshape(-1, ncols)
    got = pandas_block(data, want.shape[0], ncols)
    assert got is not None  # pandas read it: the block is plain numbers
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))
    kernel = parse_block(data, want.shape[0], ncols)
    assert np.array_equal(got.view(np.uint64), kernel.view(np.uint64))


@pytest.mark.parametrize("fmt", ["%.17g", "%.6e", "%g"])
def test_bit_for_bit_on_simulator_formats(fmt):
    rng = np.random.default_rng(len(fmt))
    values = np.concatenate([rng.standard_normal(40_000) * 10.0 ** rng.integers(-20, 10, 40_000),
                             np.ldexp(rng.random(40_000) * 2 - 1, rng.integers(-300, 300, 40_000))])
    texts = [fmt % v for v in values]
    data = ("\n".join(" ".join(texts[k:k + 4]) for k in range(0, len(texts), 4)) + "\n").encode()
    want = np.array([float(t) for t in texts]).reshape(-1, 4)
    got = pandas_block(data, want.shape[0], 4)
    assert got is not None
    assert np.array_equal(got.view(np.uint64), want.view(np.uint64))


@pytest.mark.parametrize("block, nrows, ncols", [
    (b"1 nan\n", 1, 2), (b"1 -inf\n", 1, 2), (b"1 True\n", 1, 2), (b"1 2\r\n3 4\n", 2, 2),
    (b"1 2\n\n3 4\n", 3, 2), (b"1 2\n   \n", 2, 2), (b"1 2\n3\n", 2, 2), (b"1 2\n3 4 5\n", 2, 2),
    (b'1 "2"\n', 1, 2), (b"1 1_0\n", 1, 2), (b"1 1.2.3\n", 1, 2), (b"1 1e\n", 1, 2),
    (b"1 2 3\n", 1, 2), (b"1 2\n", 1, 3),
])
def test_blocks_that_are_not_plain_numbers_are_left_to_the_kernel(block, nrows, ncols):
    assert pandas_block(block, nrows, ncols) is None
    kernel = parse_block(block, nrows, ncols)
    try:
        rows = parse_rows(block, ncols, path="f.dump", first_line=7, nrows=nrows)
    except FormatError as exc:  # refused as before, naming a line
        assert kernel is None and str(exc).startswith("f.dump: line ")
    else:  # read as before (the kernel's values: nan, inf, CR line ends, 1_0 = float())
        assert kernel is not None
        assert np.array_equal(rows.view(np.uint64), kernel.view(np.uint64))


@pytest.mark.parametrize("block", [
    b"1 2.5 \n-3 4e-3 \n", b"1 2.5\n-3 4e-3\n", b"1 2.5 \n-3 4e-3\n", b"  1   2.5\n -3  4e-3  \n",
    b"1\t2.5\n-3\t 4e-3\t\n",
])
def test_layouts_of_white_space_go_to_pandas(block):
    got = pandas_block(block, 2, 2)
    assert got is not None
    assert np.array_equal(got, [[1, 2.5], [-3, 4e-3]])


@pytest.mark.parametrize("token", ["1e400", "-2.5E+309", "1e-400", "4.9e-324", "2.4e-324"])
def test_overflow_and_underflow_read_as_float_gives_them(token):
    block = f"1 {token}\n".encode()
    rows = parse_rows(block, 2, path="f.dump", first_line=1, nrows=1)
    want = np.array([[1.0, float(token)]])
    assert np.array_equal(rows.view(np.uint64), want.view(np.uint64))


def _dumps(tmp_path, n=3000, frames=10):
    """A dump pair of ``n`` disks, ``frames`` frames (1.3 MB of contacts: the rows of the
    later frames come after the first 1 MiB chunk), floats in three formats."""
    rng = np.random.default_rng(5)
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    box = f"ITEM: BOX BOUNDS ff ff pp\n-1 {side + 1}\n-1 {side + 1}\n-0.5 0.5\n"
    right = k[((k % side) < side - 1) & (k + 1 < n)]
    a_lines, c_lines = [], []
    for f in range(frames):
        x = (k % side) + 1e-3 * rng.random(n)
        y = (k // side) + 1e-3 * rng.random(n)
        r = 0.5 + 0.001 * rng.random(n)
        a_lines += [f"ITEM: TIMESTEP\n{10 * f}\nITEM: NUMBER OF ATOMS\n{n}\n{box}"
                    "ITEM: ATOMS id type x y radius\n"]
        a_lines += [f"{i + 1} 1 {float(x[i])!r} {y[i]:.17g} {r[i]:.6e}\n" for i in k]
        fn = rng.exponential(1.0, right.size)
        c_lines += [f"ITEM: TIMESTEP\n{10 * f}\nITEM: NUMBER OF ENTRIES\n{right.size}\n{box}"
                    "ITEM: ENTRIES c_pair[1] c_pair[2] c_force[1] c_force[2]\n"]
        c_lines += [f"{a + 1} {a + 2} {fn[m]:.17g} {0.3 * fn[m]:.17g}\n"
                    for m, a in enumerate(right)]
    atoms, contacts = tmp_path / "atoms.dump", tmp_path / "contacts.dump"
    atoms.write_text("".join(a_lines))
    contacts.write_text("".join(c_lines))
    return atoms, contacts


_OPTS = dict(box="file")


def _arrays(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def test_import_with_pandas_rows_is_the_import_with_the_kernel(tmp_path, monkeypatch):
    atoms, contacts = _dumps(tmp_path)
    read = []
    real = _pandas.pandas_block
    monkeypatch.setattr(_pandas, "pandas_block", lambda *a: read.append(real(*a)) or read[-1])
    import_lammps(atoms, contacts, tmp_path / "pandas.h5", options=ImportOptions(**_OPTS))
    assert read and all(r is not None for r in read)  # every block went to pandas
    monkeypatch.setattr(_pandas, "_READER", False)  # the kernel only
    import_lammps(atoms, contacts, tmp_path / "kernel.h5", options=ImportOptions(**_OPTS))
    a, b = _arrays(tmp_path / "pandas.h5"), _arrays(tmp_path / "kernel.h5")
    assert a.keys() == b.keys() and len(a) > 50
    for name in a:
        if isinstance(a[name], np.ndarray) and a[name].dtype.kind == "f":
            assert np.array_equal(a[name].view(np.uint64), b[name].view(np.uint64)), name
        else:
            assert np.array_equal(a[name], b[name]), name


def test_a_bad_row_deep_in_the_file_is_named_and_out_untouched(tmp_path):
    atoms, contacts = _dumps(tmp_path)
    lines = contacts.read_text().splitlines(keepends=True)
    heads = [i for i, ln in enumerate(lines) if ln.startswith("ITEM: ENTRIES")]
    bad = heads[8] + 1500  # 0-based: a row of the ninth frame, past the first 1 MiB
    fields = lines[bad].split()
    lines[bad] = f"{fields[0]} {fields[1]} 1.2.3 {fields[3]}\n"
    contacts.write_text("".join(lines))
    assert len("".join(lines[:bad])) > 1 << 20
    out = tmp_path / "run.h5"
    out.write_bytes(b"an earlier run")
    with pytest.raises(FormatError, match=rf"contacts.dump: line {bad + 1}: '1\.2\.3' is not "
                                          "a number"):
        import_lammps(atoms, contacts, out, options=ImportOptions(**_OPTS))
    assert out.read_bytes() == b"an earlier run"


def test_a_small_file_is_parsed_without_pandas(tmp_path, monkeypatch):
    atoms, contacts = _dumps(tmp_path, n=300, frames=3)  # frames of 15 kB
    monkeypatch.setattr(_pandas, "MIN_BYTES", 1 << 18)
    monkeypatch.setattr(_pandas, "_READER", None)  # not yet looked for
    import_lammps(atoms, contacts, tmp_path / "run.h5", options=ImportOptions(**_OPTS))
    assert _pandas._READER is None  # pandas was not even imported for it


def test_a_frame_pandas_refuses_is_read_by_the_kernel(tmp_path):
    atoms, contacts = _dumps(tmp_path)
    text = contacts.read_text()
    heads = [i for i, ln in enumerate(text.splitlines()) if ln.startswith("ITEM: ENTRIES")]
    lines = text.splitlines(keepends=True)
    lines[heads[3] + 10] = lines[heads[3] + 10].replace(" ", "  ", 1)  # padded, then nan
    lines[heads[5] + 10] = " ".join(lines[heads[5] + 10].split()[:3] + ["nan"]) + "\n"
    contacts.write_text("".join(lines))
    with TextSource(contacts, "contacts dump") as src:
        frames = list(iter_dump(src, kind="ENTRIES", warn=print))
    want = [parse_block("".join(lines[h + 1:h + 1 + frames[0].data.shape[0]]).encode(),
                        frames[0].data.shape[0], 4) for h in heads]
    assert len(frames) == len(heads)
    for frame, rows in zip(frames, want):
        assert np.array_equal(frame.data.view(np.uint64), rows.view(np.uint64))
