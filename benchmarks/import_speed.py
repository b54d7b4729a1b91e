"""Speed and memory of ``forcetopo import lammps`` on a generated dump (run by hand).

Writes (once, into ``--workdir``) a LAMMPS-style dump pair of ``--particles`` disks and
``--frames`` frames: ``dump custom`` atoms (``id type x y radius vx vy omegaz``, rows
shuffled, ``%.17g``) and ``dump local`` contacts (``c_pair[1] c_pair[2] c_force[1]
c_force[2]``, two lattice neighbours per disk, ``%.17g``), then measures in the same run:

1. parsing the contacts dump alone (``forcetopo.importers.lammps.iter_dump``): contact rows
   per second, median of ``--repeats``;
2. the peers: a plain-Python reader (split and float per value) on the first frames, and
   ``numpy.loadtxt`` on the first 500,000 rows, rows per second (and per CPU second); with
   ``--pandas``, ``pandas.read_csv`` (C engine) on all the data rows of both dumps, the
   measure of the whole import's speed, alternating in the same window with the whole
   import (its rows parsed by pandas' reader, the default), the whole import with the rows
   parsed by forcetopo's own kernel, and the parse alone with both (CPU seconds, the ratio
   of each pair; the two imports' run files are checked to hold the same arrays bit for bit);
3. the whole import (``import_lammps``, both dumps, run file written): seconds, frames per
   second, and the peak of memory allocated meanwhile (``tracemalloc``: numpy's arrays
   included) against the bytes of one frame's arrays and text.

Example: ``python benchmarks/import_speed.py`` (40,000 disks, 100 frames: about 1.2 GB of
dumps; the generation takes a minute) or ``--particles 4000 --frames 10`` for a quick look;
``--particles 40000 --frames 20 --pandas --repeats 5`` for the comparison with pandas.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import platform
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from forcetopo.importers import ImportOptions, import_lammps  # noqa: E402
from forcetopo.importers._text import TextSource  # noqa: E402
from forcetopo.importers.lammps import iter_dump  # noqa: E402


def _body(rows: np.ndarray, fmt: str) -> bytes:
    buf = io.StringIO()
    np.savetxt(buf, rows, fmt=fmt)
    return buf.getvalue().encode()


def generate(workdir: Path, n: int, frames: int, seed: int = 0) -> tuple[Path, Path, dict]:
    """The two dumps (reused if present with the same sizes)."""
    atoms = workdir / f"atoms-{n}x{frames}.dump"
    contacts = workdir / f"contacts-{n}x{frames}.dump"
    info_path = workdir / f"info-{n}x{frames}.json"
    if atoms.exists() and contacts.exists() and info_path.exists():
        return atoms, contacts, json.loads(info_path.read_text())
    rng = np.random.default_rng(seed)
    side = int(np.ceil(np.sqrt(n)))
    k = np.arange(n)
    ids = k + 1
    x, y = (k % side).astype(float), (k // side).astype(float)
    r = 0.5 * (1 + 0.2 * (rng.random(n) - 0.5))
    order = rng.permutation(n)  # rows in any order
    atom_rows = np.column_stack([ids, np.ones(n), x + 1e-3 * rng.random(n),
                                 y + 1e-3 * rng.random(n), r, 1e-3 * rng.random((n, 3))])[order]
    right = k[((k % side) < side - 1) & (k + 1 < n)]
    up = k[k + side < n]
    i = np.concatenate([right, up]) + 1
    j = np.concatenate([right + 1, up + side]) + 1
    m = i.size
    fn = rng.exponential(1.0, m)
    contact_rows = np.column_stack([i, j, fn, 0.5 * fn * rng.random(m)])  # |ft| <= 0.5 |fn|
    a_body = _body(atom_rows, "%d %d %.17g %.17g %.17g %.17g %.17g %.17g")
    c_body = _body(contact_rows, "%d %d %.17g %.17g")
    box = f"ITEM: BOX BOUNDS ff ff pp\n-1 {side + 1}\n-1 {side + 1}\n-0.5 0.5\n"
    with open(atoms, "wb") as fa, open(contacts, "wb") as fc:
        for f in range(frames):
            step = 100 * f
            fa.write((f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ATOMS\n{n}\n{box}"
                      "ITEM: ATOMS id type x y radius vx vy omegaz\n").encode() + a_body)
            fc.write((f"ITEM: TIMESTEP\n{step}\nITEM: NUMBER OF ENTRIES\n{m}\n{box}"
                      "ITEM: ENTRIES c_pair[1] c_pair[2] c_force[1] c_force[2]\n").encode()
                     + c_body)
    info = {"particles": n, "frames": frames, "contact_rows_per_frame": int(m),
            "atoms_bytes": atoms.stat().st_size, "contacts_bytes": contacts.stat().st_size,
            "frame_text_bytes": len(a_body) + len(c_body),
            "frame_array_bytes": int(atom_rows.nbytes + contact_rows.nbytes)}
    info_path.write_text(json.dumps(info))
    return atoms, contacts, info


def parse_contacts(path: Path) -> tuple[int, float, float]:
    """Rows, wall seconds and CPU seconds of parsing the contacts dump."""
    t0, c0 = time.perf_counter(), time.process_time()
    rows = 0
    with TextSource(path, "contacts dump") as src:
        for frame in iter_dump(src, kind="ENTRIES", warn=print):
            rows += frame.data.shape[0]
    return rows, time.perf_counter() - t0, time.process_time() - c0


def plain_python(path: Path, max_rows: int) -> tuple[int, float]:
    """The peer: split each line and convert each value with float()."""
    t0 = time.perf_counter()
    rows = 0
    with open(path, "rb") as fh:
        for line in fh:
            if line.startswith(b"ITEM") or len(line.split()) != 4:
                continue
            [float(v) for v in line.split()]
            rows += 1
            if rows >= max_rows:
                break
    return rows, time.perf_counter() - t0


def numpy_loadtxt(path: Path, max_rows: int) -> tuple[int, float, float]:
    """The other peer: ``numpy.loadtxt`` (its C parser) on the first frames' contact rows."""
    with open(path, "rb") as fh:
        lines = [ln for ln in (fh.readline() for _ in range(max_rows + 100))
                 if ln and not ln.startswith(b"ITEM") and len(ln.split()) == 4][:max_rows]
    t0, c0 = time.perf_counter(), time.process_time()
    data = np.loadtxt(lines, ndmin=2)
    return data.shape[0], time.perf_counter() - t0, time.process_time() - c0


def _data_rows(atoms: Path, contacts: Path) -> list[bytes]:
    """The data rows of both dumps (ITEM lines and their values taken out), as two texts."""
    texts = []
    for path in (atoms, contacts):
        with open(path, "rb") as fh:
            lines = [ln for ln in fh if not ln.startswith(b"ITEM") and b" " in ln.strip()]
        ncols = len(lines[-1].split())
        texts.append(b"".join(ln for ln in lines if len(ln.split()) == ncols))
    return texts


def _arrays_digest(run: Path) -> str:
    """SHA-256 of every dataset of a run file (names, dtypes, shapes and bytes, in order)."""
    import hashlib

    import h5py

    h = hashlib.sha256()
    with h5py.File(run, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                a = obj[()]
                h.update(name.encode() + str(a.dtype).encode() + str(np.shape(a)).encode())
                h.update(np.ascontiguousarray(a).tobytes() if isinstance(a, np.ndarray)
                         else repr(a).encode())
        f.visititems(visit)
    return h.hexdigest()


def _kernel_only(on: bool) -> None:
    """Route the rows to forcetopo's own kernel (True) or to pandas' reader (False)."""
    from forcetopo.importers import _pandas

    _pandas._READER = False if on else None


def _parse_both(atoms: Path, contacts: Path) -> float:
    """CPU seconds of parsing both dumps frame by frame (no conversion, no run file)."""
    c0 = time.process_time()
    for path, kind in ((atoms, "ATOMS"), (contacts, "ENTRIES")):
        with TextSource(path, "dump") as src:
            for frame in iter_dump(src, kind=kind, warn=print):
                del frame
    return time.process_time() - c0


def pandas_vs_import(atoms: Path, contacts: Path, run: Path, repeats: int) -> dict:
    """CPU seconds of ``pandas.read_csv`` (C engine, white space) on the data rows of both
    dumps (ITEM lines taken out beforehand, not timed), the speed the whole import is held
    to, alternating in the same window with the whole import (both dumps parsed, converted,
    the run file written) with its rows parsed by pandas' reader (the default), the same with
    the rows parsed by forcetopo's own kernel, and the parse of both dumps alone (pandas'
    rows, then the kernel's): each repeat times them one after the other, so a change of the
    machine's load falls on all; the ratios are those of each repeat. The two imports' run
    files are checked to hold the same arrays, bit for bit."""
    import pandas as pd

    texts = _data_rows(atoms, contacts)
    rows = sum(t.count(b"\n") for t in texts)
    keys = ("pandas_cpu_seconds", "import_cpu_seconds", "import_kernel_cpu_seconds",
            "parse_cpu_seconds", "parse_kernel_cpu_seconds", "ratio", "ratio_kernel")
    out = {"rows": rows, "version": pd.__version__, **{k: [] for k in keys}}
    kernel_run = run.with_name(run.stem + "-kernel.h5")
    for kernel in (True, False):  # warm-up (Numba's cache, pandas' import, the page cache)
        _kernel_only(kernel)
        import_lammps(atoms, contacts, kernel_run if kernel else run,
                      options=ImportOptions(box="file"))
    _kernel_only(False)
    out["same_arrays"] = _arrays_digest(run) == _arrays_digest(kernel_run)
    print(f"  run files with pandas' rows and with the kernel's: same arrays bit for bit: "
          f"{out['same_arrays']}", flush=True)
    for _ in range(repeats):
        c0 = time.process_time()
        parsed = sum(len(pd.read_csv(io.BytesIO(t), sep=" ", header=None, engine="c"))
                     for t in texts)
        cpu_pd = time.process_time() - c0
        assert parsed == rows
        c0 = time.process_time()
        import_lammps(atoms, contacts, run, options=ImportOptions(box="file"))
        cpu_imp = time.process_time() - c0
        _kernel_only(True)
        c0 = time.process_time()
        import_lammps(atoms, contacts, kernel_run, options=ImportOptions(box="file"))
        cpu_kern = time.process_time() - c0
        _kernel_only(False)
        cpu_parse = _parse_both(atoms, contacts)
        _kernel_only(True)
        cpu_parse_kern = _parse_both(atoms, contacts)
        _kernel_only(False)
        for key, value in zip(keys, (cpu_pd, cpu_imp, cpu_kern, cpu_parse, cpu_parse_kern,
                                     cpu_imp / cpu_pd, cpu_kern / cpu_pd)):
            out[key].append(value)
        print(f"  pandas.read_csv {cpu_pd:.2f} CPU s; whole import {cpu_imp:.2f} CPU s "
              f"({cpu_imp / cpu_pd:.2f} x), with forcetopo's kernel for the rows "
              f"{cpu_kern:.2f} CPU s ({cpu_kern / cpu_pd:.2f} x; pandas' rows / the kernel's "
              f"{cpu_imp / cpu_kern:.2f}); the parse of both dumps alone {cpu_parse:.2f} "
              f"CPU s, with the kernel {cpu_parse_kern:.2f}", flush=True)
    kernel_run.unlink(missing_ok=True)
    med = statistics.median
    out.update({k + "_median": med(out[k]) for k in keys})
    out["parse_ratio_median"] = med(a / b for a, b in zip(out["parse_cpu_seconds"],
                                                          out["pandas_cpu_seconds"]))
    out["import_pandas_over_kernel_median"] = med(
        a / b for a, b in zip(out["import_cpu_seconds"], out["import_kernel_cpu_seconds"]))
    out["parse_pandas_over_kernel_median"] = med(
        a / b for a, b in zip(out["parse_cpu_seconds"], out["parse_kernel_cpu_seconds"]))
    return out


def _pandas_section(atoms: Path, contacts: Path, run: Path, repeats: int) -> dict:
    print("pandas.read_csv on all data rows of both dumps, alternating with the whole import:",
          flush=True)
    res = pandas_vs_import(atoms, contacts, run, repeats)
    print(f"pandas.read_csv: {res['rows']} rows in {res['pandas_cpu_seconds_median']:.2f} CPU s, "
          f"the whole import {res['import_cpu_seconds_median']:.2f} CPU s, with the kernel "
          f"{res['import_kernel_cpu_seconds_median']:.2f} (medians); import / pandas "
          f"{res['ratio_median']:.2f}, with the kernel {res['ratio_kernel_median']:.2f} "
          f"(medians of the repeats' ratios); the parse alone "
          f"{res['parse_cpu_seconds_median']:.2f} CPU s, {res['parse_ratio_median']:.2f} x "
          f"pandas, with the kernel {res['parse_kernel_cpu_seconds_median']:.2f} CPU s; "
          f"pandas' rows / the kernel's: import {res['import_pandas_over_kernel_median']:.2f}"
          f", parse {res['parse_pandas_over_kernel_median']:.2f} (medians of the repeats' "
          f"ratios); load {os.getloadavg()[0]:.1f}", flush=True)
    return res


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=40_000)
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--workdir", default="import-bench")
    p.add_argument("--keep", action="store_true", help="keep the dumps and the run file")
    p.add_argument("--json", default=None, help="write the results here")
    p.add_argument("--pandas", action="store_true",
                   help="also time pandas.read_csv on the data rows of both dumps")
    p.add_argument("--pandas-only", action="store_true",
                   help="only the comparison with pandas.read_csv (implies --pandas)")
    args = p.parse_args(argv)
    work = Path(args.workdir)
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    atoms, contacts, info = generate(work, args.particles, args.frames)
    print(f"dumps: {info['atoms_bytes'] / 1e6:.0f} MB atoms, {info['contacts_bytes'] / 1e6:.0f}"
          f" MB contacts, {info['contact_rows_per_frame']} contact rows per frame "
          f"({time.perf_counter() - t0:.1f} s)", flush=True)
    out = {"machine": {"python": platform.python_version(), "numpy": np.__version__,
                       "cpus": os.cpu_count(), "load_at_start": os.getloadavg()},
           "info": info, "parse": [], "plain": [], "import": []}
    run = work / "run.h5"
    if args.pandas_only:
        out["pandas"] = _pandas_section(atoms, contacts, run, args.repeats)
        if args.json:
            Path(args.json).write_text(json.dumps(out, indent=1))
        if not args.keep:
            for path in (atoms, contacts, run,
                         work / f"info-{args.particles}x{args.frames}.json"):
                path.unlink(missing_ok=True)
        return 0
    parse_contacts(contacts)  # warm-up: Numba's cache, the page cache
    for rep in range(args.repeats):
        rows, sec, cpu = parse_contacts(contacts)
        out["parse"].append(rows / sec)
        out.setdefault("parse_cpu", []).append(rows / cpu)
        prow, psec = plain_python(contacts, max_rows=min(rows, 2_000_000))
        out["plain"].append(prow / psec)
        lrow, lsec, lcpu = numpy_loadtxt(contacts, max_rows=min(rows, 500_000))
        out.setdefault("loadtxt", []).append(lrow / lsec)
        out.setdefault("loadtxt_cpu", []).append(lrow / lcpu)
        print(f"[{rep}] contacts parse: {rows} rows in {sec:.2f} s = {rows / sec:.3g} rows/s "
              f"({rows / cpu:.3g} per CPU second); plain Python {prow / psec:.3g} rows/s; "
              f"numpy.loadtxt {lrow / lsec:.3g} rows/s ({lrow / lcpu:.3g} per CPU second)",
              flush=True)
    if args.pandas:
        out["pandas"] = _pandas_section(atoms, contacts, run, args.repeats)
    for rep in range(args.repeats):
        tracemalloc.start()
        t0, c0 = time.perf_counter(), time.process_time()
        result = import_lammps(atoms, contacts, run, options=ImportOptions(box="file"))
        sec, cpu = time.perf_counter() - t0, time.process_time() - c0
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        rows = info["frames"] * (info["contact_rows_per_frame"] + info["particles"])
        out["import"].append({"seconds": sec, "cpu_seconds": cpu, "peak_bytes": peak,
                              "rows_per_second": rows / sec, "snapshots": result.snapshots})
        print(f"[{rep}] import: {result.snapshots} snapshots in {sec:.1f} s ({cpu:.1f} CPU s) "
              f"({rows / sec:.3g} atom+contact rows/s), peak traced memory {peak / 1e6:.1f} MB "
              f"= {peak / info['frame_text_bytes']:.2f} x one frame's text "
              f"({info['frame_text_bytes'] / 1e6:.1f} MB), "
              f"{peak / info['frame_array_bytes']:.2f} x its arrays", flush=True)
    med = statistics.median
    summary = {
        "contact_rows_per_second_median": med(out["parse"]),
        "contact_rows_per_cpu_second_median": med(out["parse_cpu"]),
        "import_cpu_seconds_median": med(r["cpu_seconds"] for r in out["import"]),
        "plain_python_rows_per_second_median": med(out["plain"]),
        "ratio": med(a / b for a, b in zip(out["parse"], out["plain"])),
        "loadtxt_rows_per_second_median": med(out["loadtxt"]),
        "loadtxt_rows_per_cpu_second_median": med(out["loadtxt_cpu"]),
        "ratio_to_loadtxt_cpu": med(a / b for a, b in zip(out["parse_cpu"],
                                                          out["loadtxt_cpu"])),
        "import_seconds_median": med(r["seconds"] for r in out["import"]),
        "peak_bytes_max": max(r["peak_bytes"] for r in out["import"]),
        "load_at_end": os.getloadavg(),
    }
    out["summary"] = summary
    print(json.dumps(summary, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))
    if not args.keep:
        for path in (atoms, contacts, run, work / f"info-{args.particles}x{args.frames}.json"):
            path.unlink(missing_ok=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
