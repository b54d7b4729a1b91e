"""Outputs of ``forcetopo analyze``, each written atomically: ``betti.csv``, ``disks.csv``,
``analyze.json`` (per input: the field and why, how the disks were had, warnings), the plots
and the force images (``docs/analyze.md``)."""

from __future__ import annotations

import csv
import os
from collections.abc import Iterable, Sequence

from .._atomic import atomic_file
from .files import FileAnalysis

__all__ = ["BETTI_COLUMNS", "DISK_COLUMNS", "output_names", "write_betti_csv",
           "write_disks_csv", "write_analyze_json", "write_results"]

#: Columns of ``betti.csv``: one row per file, snapshot and threshold.
BETTI_COLUMNS = (
    "file", "kind", "mode", "snapshot", "rho", "threshold", "b0", "b1", "b1_raw",
    "foreground_pixels", "normalize", "normalization", "min_hole_area", "n_disks",
    "resolution", "field", "b1_wrap",
)

#: Columns of ``disks.csv``: one row per disk per ``g2-disks`` photo.
DISK_COLUMNS = ("file", "disk", "x", "y", "r", "g2", "f_bar")


def output_names(paths: Iterable[str]) -> dict[str, str]:
    """A distinct file name stem per input (``x``, ``x-2``, ... for inputs named alike)."""
    names, seen = {}, {}
    for path in paths:
        stem = os.path.splitext(os.path.basename(path))[0] or "input"
        count = seen.get(stem, 0) + 1
        seen[stem] = count
        names[path] = stem if count == 1 else f"{stem}-{count}"
    return names


def _rows(analysis: FileAnalysis):
    """The rows of one file, made when written (a dict per row for every snapshot and
    threshold held at once would take ~1 kB a row: 0.87 GB for 855 000 rows)."""
    blank = lambda value: "" if value is None else value  # noqa: E731
    for record in analysis.records:
        curve = record.curve
        for k in range(len(curve.thresholds)):
            yield {
                "file": analysis.path, "kind": analysis.kind, "mode": analysis.mode,
                "snapshot": blank(record.snapshot), "rho": blank(record.rho),
                "threshold": float(curve.thresholds[k]), "b0": int(curve.b0[k]),
                "b1": int(curve.b1[k]), "b1_raw": int(curve.b1_raw[k]),
                "foreground_pixels": int(curve.foreground[k]),
                "normalize": analysis.normalize, "normalization": record.normalization,
                "min_hole_area": int(curve.min_hole_area),
                "n_disks": blank(record.n_disks), "resolution": blank(record.resolution),
                "field": blank(analysis.field),
                # periodic runs: the torus's own loops, apart from b1 (empty when walled)
                "b1_wrap": "" if curve.b1_wrap is None else int(curve.b1_wrap[k]),
            }


def write_betti_csv(path: str | os.PathLike, analyses: Sequence[FileAnalysis]) -> int:
    """``betti.csv`` (columns :data:`BETTI_COLUMNS`), streamed, atomically; the row count."""
    count = 0
    with atomic_file(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=BETTI_COLUMNS, lineterminator="\n")
        writer.writeheader()
        for analysis in analyses:
            for row in _rows(analysis):
                for key in ("rho", "normalization"):
                    if isinstance(row[key], float):
                        row[key] = repr(row[key])
                writer.writerow(row)
                count += 1
    return count


def write_disks_csv(path: str | os.PathLike, analyses: Sequence[FileAnalysis],
                    index_base: int = 1) -> int:
    """``disks.csv``: one row per disk per ``g2-disks`` photo, ``file, disk, x, y, r, g2,
    f_bar``, with ``x`` = column and ``y`` = row in pixels in the ``index_base`` convention
    (so the file can be given back as a centres CSV), ``disk`` 0-based in the order of the
    centres file or of the Hough detection, ``g2`` the per-disk G^2 before normalization
    and ``f_bar`` the value painted (``g2`` divided as the force image is). Atomic; returns
    the number of disks."""
    count = 0
    with atomic_file(path, "w", newline="") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(DISK_COLUMNS)
        for analysis in analyses:
            d = analysis.disks
            if d is None:
                continue
            for k in range(d.radii.shape[0]):
                writer.writerow([analysis.path, k, repr(float(d.centers[k, 1]) + index_base),
                                 repr(float(d.centers[k, 0]) + index_base),
                                 repr(float(d.radii[k])), repr(float(d.g2[k])),
                                 repr(float(d.f_bar[k]))])
                count += 1
    return count


def write_analyze_json(path: str | os.PathLike, analyses: Sequence[FileAnalysis]) -> None:
    """``analyze.json``: the forcetopo version and, per input, its kind and mode, the field
    used and why (``field``, ``field_reason``: ``given`` or what ``--field auto`` chose it
    on), how its disks were had (``detection``: method, count, radii, range searched,
    warning; null without disks) and its ``warnings``. Atomic."""
    import json

    from .. import __version__
    from .._atomic import write_text_atomically

    record = {"forcetopo": __version__,
              "inputs": [{"file": a.path, "kind": a.kind, "mode": a.mode, "field": a.field,
                          "field_reason": a.field_reason, "detection": a.detection,
                          "warnings": list(a.warnings)} for a in analyses]}
    write_text_atomically(os.fspath(path), json.dumps(record, indent=1) + "\n")


def write_results(out: str | os.PathLike, analyses: Sequence[FileAnalysis], *,
                  index_base: int = 1, plots: bool = True,
                  names: dict[str, str] | None = None) -> list[str]:
    """Write ``betti.csv``, ``disks.csv`` (if some photo has per-disk values),
    ``analyze.json``, and unless ``plots`` is False ``plots/NAME.png`` per file and
    ``overlay.png`` into ``out``.

    Returns
    -------
    list of str
        What was written, one line each, e.g. ``"out/betti.csv (61 rows, 1 input(s))"``.
    """
    from .plots import plot_file, plot_overlay

    out = os.fspath(out)
    os.makedirs(out, exist_ok=True)
    written = []
    csv_path = os.path.join(out, "betti.csv")
    rows = write_betti_csv(csv_path, analyses)
    written.append(f"{csv_path} ({rows} rows, {len(analyses)} input(s))")
    with_disks = [a for a in analyses if a.disks is not None]
    if with_disks:
        disks_path = os.path.join(out, "disks.csv")
        n_disks = write_disks_csv(disks_path, with_disks, index_base)
        written.append(f"{disks_path} ({n_disks} disks, {len(with_disks)} photo(s))")
    json_path = os.path.join(out, "analyze.json")
    write_analyze_json(json_path, analyses)
    written.append(json_path)
    if plots:
        names = names or output_names([a.path for a in analyses])
        plot_dir = os.path.join(out, "plots")
        os.makedirs(plot_dir, exist_ok=True)
        for analysis in analyses:
            plot_file(analysis, os.path.join(plot_dir, names[analysis.path] + ".png"))
        overlay = os.path.join(out, "overlay.png")
        plot_overlay(analyses, overlay)
        written.append(f"{plot_dir}/ ({len(analyses)} plot(s)) and {overlay}")
    return written
