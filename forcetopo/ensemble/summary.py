"""The ensemble summary: one small HDF5 file and the same numbers as a tidy CSV table.

``summary.h5`` (format ``forcetopo-ensemble-summary`` 1.0; see ``docs/ensemble.md``)::

    /                 attrs: format, format_version, forcetopo_version, parameters (JSON),
                      realizations, rho_c_b0, rho_c_z, rho_c_z_no_rattlers, notes (JSON)
    /grid/            rho_target (P,), thresholds (T,), force_bins (B+1,), r_bins (G+1,)
    /mean/KEY, /std/KEY, /count/KEY     one per measure (attr ``axis``)
    /derived/         span_fraction (P, T), percolation_threshold (P,), fm (P,), b0_at_fm (P,)
    /realizations/    used (R,) indices, seeds (R,) of those, failed (F,) indices,
                      failed_messages (F,), missing (M,) indices not finished

``summary.csv`` has one row per grid point: ``quantity, rho_target, axis, x, mean, std, count``
(``x`` is the threshold or the bin centre; empty for scalars), then rows for the derived
curves and the three ρ_c values. Both files are written under a temporary name and renamed.
Since 1.1 every dataset of ``summary.h5`` carries a Fletcher-32 checksum
(:mod:`forcetopo.io.integrity`): a damaged file fails to read with ``FormatError``.

``write_summary(..., compact=True)`` (used by ``forcetopo.reproduce.export``) writes the same
layout with float32 means, standard deviations and derived curves, small unsigned-integer
counts, one chunk per dataset and the root attribute ``compact = "float32"``; ``read_summary``
returns float64 / int64 arrays for both kinds of file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from ..errors import InputError
from ._h5 import open_checked, text
from .layout import SUMMARY_H5
from .reduce import EnsembleReduction

__all__ = ["SUMMARY_FORMAT", "SUMMARY_VERSION", "EnsembleSummary", "write_summary",
           "read_summary", "summary_rows"]

SUMMARY_FORMAT = "forcetopo-ensemble-summary"
SUMMARY_VERSION = (1, 1)

#: HDF5 dataset options: lossless compression (the summary's curves compress 3-5x).
_COMPRESS = {"compression": "gzip", "compression_opts": 4, "shuffle": True}

_CSV_FIELDS = ("quantity", "rho_target", "axis", "x", "mean", "std", "count")


@dataclass
class EnsembleSummary:
    """A summary file read back (:func:`read_summary`): the reduction plus its bookkeeping.

    Attributes
    ----------
    reduction : EnsembleReduction
    parameters : dict
        The ensemble's parameters (as in its manifest).
    realizations : int
        Realizations requested.
    seeds : (R,) ndarray of int64
        Seeds of the realizations used (``reduction.indices``).
    failed : dict of int to str
        Realizations that failed after their retries, with the reason.
    missing : list of int
        Realizations neither finished nor failed (an interrupted ensemble).
    forcetopo_version : str
    """

    reduction: EnsembleReduction
    parameters: dict[str, Any]
    realizations: int
    seeds: np.ndarray
    failed: dict[int, str] = field(default_factory=dict)
    missing: list[int] = field(default_factory=list)
    forcetopo_version: str = ""

    def __getattr__(self, name: str):
        # summary.mean, summary.rho_c_b0, ... read through to the reduction
        if name == "reduction":
            raise AttributeError(name)
        return getattr(self.reduction, name)


def _centres(edges: np.ndarray) -> np.ndarray:
    return 0.5 * (edges[1:] + edges[:-1])


def _fmt(value: float) -> str:
    # 12 significant digits keep the table readable; summary.h5 holds the exact values
    return "" if not math.isfinite(value) else f"{float(value):.12g}"


def summary_rows(reduction: EnsembleReduction) -> list[dict[str, Any]]:
    """The tidy rows of ``summary.csv`` (values as Python floats / ints)."""
    axis_values = {
        "scalar": None,
        "threshold": reduction.thresholds,
        "force_bin": _centres(reduction.force_bins),
        "r_bin": _centres(reduction.r_bins),
    }
    rows = []
    nan = math.nan
    for key, axis in reduction.axes.items():
        mean, std, count = reduction.mean[key], reduction.std[key], reduction.count[key]
        xs = axis_values[axis]
        for p, rho in enumerate(reduction.rho_target):
            if xs is None:
                rows.append(dict(quantity=key, rho_target=rho, axis=axis, x=nan,
                                 mean=mean[p], std=std[p], count=int(count[p])))
                continue
            for k, x in enumerate(xs):
                rows.append(dict(quantity=key, rho_target=rho, axis=axis, x=x,
                                 mean=mean[p, k], std=std[p, k], count=int(count[p, k])))
    n_used = len(reduction.indices)
    for name in ("percolation_threshold", "fm", "b0_at_fm"):
        for rho, value in zip(reduction.rho_target, getattr(reduction, name)):
            rows.append(dict(quantity=name, rho_target=rho, axis="derived", x=nan, mean=value,
                             std=nan, count=n_used))
    for name in ("rho_c_b0", "rho_c_z", "rho_c_z_no_rattlers"):
        rows.append(dict(quantity=name, rho_target=nan, axis="derived", x=nan,
                         mean=getattr(reduction, name), std=nan, count=n_used))
    return rows


def _formatted(values: np.ndarray) -> list[str]:
    """``_fmt`` of every value, each distinct value (by its bits: ``-0.0`` is not ``0.0``)
    formatted once: 4-5x faster than formatting each value on the 190,000 rows of a
    tiny reproduction's summaries."""
    flat = np.ascontiguousarray(values, dtype=np.float64).ravel()
    bits, inverse = np.unique(flat.view(np.int64), return_inverse=True)
    texts = [_fmt(v) for v in bits.view(np.float64).tolist()]
    return [texts[i] for i in inverse.tolist()]


def _csv_columns(reduction: EnsembleReduction):
    """The columns of ``summary.csv`` in :func:`summary_rows`'s order, as arrays."""
    axis_values = {
        "threshold": reduction.thresholds,
        "force_bin": _centres(reduction.force_bins),
        "r_bin": _centres(reduction.r_bins),
    }
    rho_target = np.asarray(reduction.rho_target, np.float64)
    n_rho, n_used = len(rho_target), len(reduction.indices)
    quantity, axes, counts = [], [], []
    rho, x, mean, std = [], [], [], []
    for key, axis in reduction.axes.items():
        xs = None if axis == "scalar" else np.asarray(axis_values[axis], np.float64)
        width = 1 if xs is None else len(xs)
        rows = n_rho * width
        quantity += [key] * rows
        axes += [axis] * rows
        rho.append(np.repeat(rho_target, width))
        x.append(np.full(rows, np.nan) if xs is None else np.tile(xs, n_rho))
        mean.append(np.asarray(reduction.mean[key], np.float64).reshape(rows))
        std.append(np.asarray(reduction.std[key], np.float64).reshape(rows))
        counts += np.asarray(reduction.count[key]).reshape(rows).astype(np.int64).tolist()
    for name in ("percolation_threshold", "fm", "b0_at_fm"):
        quantity += [name] * n_rho
        rho.append(rho_target)
        mean.append(np.asarray(getattr(reduction, name), np.float64).reshape(n_rho))
    for name in ("rho_c_b0", "rho_c_z", "rho_c_z_no_rattlers"):
        quantity.append(name)
        rho.append(np.array([np.nan]))
        mean.append(np.array([getattr(reduction, name)], np.float64))
    derived = len(quantity) - len(axes)
    axes += ["derived"] * derived
    x.append(np.full(derived, np.nan))
    std.append(np.full(derived, np.nan))
    counts += [n_used] * derived
    return quantity, rho, axes, x, mean, std, counts


def _csv_text(reduction: EnsembleReduction) -> str:
    """``summary.csv``: the rows of :func:`summary_rows`, numbers as ``_fmt`` writes them.

    Built column by column (the names hold no comma, quote or line break, so no field needs
    quoting; ``tests/test_ensemble_summary.py`` checks the text against ``csv.writer`` over
    ``summary_rows``)."""
    quantity, rho, axes, x, mean, std, counts = _csv_columns(reduction)
    columns = [quantity, _formatted(np.concatenate(rho)), axes, _formatted(np.concatenate(x)),
               _formatted(np.concatenate(mean)), _formatted(np.concatenate(std)),
               [str(c) for c in counts]]
    body = "\n".join(map(",".join, zip(*columns)))
    return ",".join(_CSV_FIELDS) + "\n" + body + "\n"


def write_summary(
    path: str | Path,
    reduction: EnsembleReduction,
    *,
    parameters: Mapping[str, Any],
    realizations: int,
    seeds: list[int],
    failed: Mapping[int, str] | None = None,
    csv_path: str | Path | None = None,
    compact: bool = False,
) -> Path:
    """Write ``summary.h5`` (and ``summary.csv`` if ``csv_path``), each atomically.

    Parameters
    ----------
    path : str or Path
    reduction : EnsembleReduction
    parameters : mapping
        The ensemble's parameters (stored as JSON).
    realizations : int
        Realizations requested (used, failed and missing ones together).
    seeds : list of int
        Seeds of realizations ``0 .. realizations - 1``.
    failed : mapping of int to str, optional
        Realizations that failed for good, with their reasons.
    csv_path : str or Path, optional
    compact : bool, optional
        Store ``/mean``, ``/std`` and ``/derived`` as float32 and ``/count`` as the smallest
        unsigned integer type that holds it, with the root attribute ``compact = "float32"``
        (for exported data: about half the size; :func:`read_summary` returns float64 and
        int64 either way). Only the quantities in ``reduction.mean`` are written, so a
        reduction trimmed to a few keys gives a small file.
    """
    import h5py

    from .. import __version__
    from .._atomic import write_text_atomically
    from ..io.integrity import create_dataset, write_hdf5

    path = Path(path)
    failed = dict(sorted((failed or {}).items()))
    used = [int(i) for i in reduction.indices]
    missing = [i for i in range(realizations) if i not in set(used) and i not in failed]

    def build(f) -> None:
        f.attrs["format"] = SUMMARY_FORMAT
        f.attrs["format_version"] = f"{SUMMARY_VERSION[0]}.{SUMMARY_VERSION[1]}"
        f.attrs["forcetopo_version"] = __version__
        f.attrs["parameters"] = json.dumps(dict(parameters), sort_keys=True)
        f.attrs["realizations"] = np.int64(realizations)
        for name in ("rho_c_b0", "rho_c_z", "rho_c_z_no_rattlers"):
            f.attrs[name] = np.float64(getattr(reduction, name))
        f.attrs["notes"] = json.dumps(reduction.notes, sort_keys=True)
        if compact:
            f.attrs["compact"] = "float32"
        values = np.float32 if compact else np.float64
        g = f.create_group("grid")
        for name in ("rho_target", "thresholds", "force_bins", "r_bins"):
            create_dataset(g, name, np.asarray(getattr(reduction, name), np.float64))
        for group, table in (("mean", reduction.mean), ("std", reduction.std),
                             ("count", reduction.count)):
            grp = f.create_group(group)
            for key, value in table.items():
                opts = dict(_COMPRESS)
                if compact:
                    value = (_small_counts(value) if group == "count"
                             else np.asarray(value, dtype=np.float32))
                    opts["chunks"] = value.shape if value.size else None
                if np.ndim(value) == 0:
                    opts = {}
                create_dataset(grp, key, value, **opts).attrs["axis"] = reduction.axes[key]
        d = f.create_group("derived")
        for name in ("span_fraction", "percolation_threshold", "fm", "b0_at_fm"):
            data = np.asarray(getattr(reduction, name), values)
            create_dataset(d, name, data, **({**_COMPRESS, "chunks": data.shape}
                                             if compact and data.size else {}))
        r = f.create_group("realizations")
        create_dataset(r, "used", np.asarray(used, dtype=np.int64))
        create_dataset(r, "seeds", np.asarray([seeds[i] for i in used], dtype=np.int64))
        create_dataset(r, "failed", np.asarray(list(failed), dtype=np.int64))
        create_dataset(r, "failed_messages", [m.encode() for m in failed.values()],
                       dtype=h5py.string_dtype())
        create_dataset(r, "missing", np.asarray(missing, dtype=np.int64))

    # the HDF5 1.10 object format: checksummed metadata, and (compact) smaller object
    # headers, so that per-dataset overhead does not dominate a small file
    write_hdf5(path, build)
    if csv_path is not None:
        write_text_atomically(csv_path, _csv_text(reduction))
    return path


def _small_counts(count: np.ndarray) -> np.ndarray:
    count = np.asarray(count, dtype=np.int64)
    top = int(count.max()) if count.size else 0
    if count.size and int(count.min()) < 0:
        return count
    for dtype in (np.uint8, np.uint16, np.uint32):
        if top <= np.iinfo(dtype).max:
            return count.astype(dtype)
    return count


def _as(data: np.ndarray, dtype) -> np.ndarray:
    # a compact file's float32 / uint8 arrays read as float64 / int64 like any other
    return data if data.dtype == dtype else data.astype(dtype)


def read_summary(path: str | Path) -> EnsembleSummary:
    """Read ``summary.h5`` (a file path, or an ensemble directory holding one).

    Raises
    ------
    InputError
        Missing file.
    FormatError, FormatVersionError
        Not a summary file, or a newer major version.

    Examples
    --------
    The committed reproduction's poly-kinetic ensemble (from a checkout's root):

    >>> s = read_summary("data/reproduction/machine/systems/poly-kinetic")
    >>> round(s.rho_c_b0, 4), s.mean["z"].shape, s.reduction.rho_target.shape
    (0.7874, (57,), (57,))
    """
    path = Path(path)
    if path.is_dir():
        path = path / SUMMARY_H5
    if not path.exists():
        raise InputError(f"summary file {str(path)!r} not found; run forcetopo ensemble first")
    from ..io.integrity import reading

    with open_checked(path, format_name=SUMMARY_FORMAT, version=SUMMARY_VERSION,
                      what="forcetopo ensemble summary") as f, reading(path):
        grid = {k: f["grid"][k][()] for k in f["grid"]}
        mean = {k: _as(ds[()], np.float64) for k, ds in f["mean"].items()}
        axes = {k: str(text(ds.attrs["axis"])) for k, ds in f["mean"].items()}
        std = {k: _as(ds[()], np.float64) for k, ds in f["std"].items()}
        count = {k: _as(ds[()], np.int64) for k, ds in f["count"].items()}
        derived = {k: _as(ds[()], np.float64) for k, ds in f["derived"].items()}
        r = f["realizations"]
        used = r["used"][()]
        reduction = EnsembleReduction(
            rho_target=grid["rho_target"], thresholds=grid["thresholds"],
            force_bins=grid["force_bins"], r_bins=grid["r_bins"], axes=axes, mean=mean,
            std=std, count=count, span_fraction=derived["span_fraction"],
            percolation_threshold=derived["percolation_threshold"], fm=derived["fm"],
            b0_at_fm=derived["b0_at_fm"], rho_c_b0=float(f.attrs["rho_c_b0"]),
            rho_c_z=float(f.attrs["rho_c_z"]),
            rho_c_z_no_rattlers=float(f.attrs["rho_c_z_no_rattlers"]),
            indices=used, notes=json.loads(text(f.attrs.get("notes", "{}"))),
        )
        failed = {int(i): str(text(m)) for i, m in zip(r["failed"][()],
                                                        r["failed_messages"][()])}
        return EnsembleSummary(
            reduction=reduction, parameters=json.loads(text(f.attrs["parameters"])),
            realizations=int(f.attrs["realizations"]), seeds=r["seeds"][()], failed=failed,
            missing=[int(i) for i in r["missing"][()]],
            forcetopo_version=str(text(f.attrs.get("forcetopo_version", ""))),
        )
