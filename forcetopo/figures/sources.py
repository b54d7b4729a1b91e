"""Find the ensembles a figure is drawn from: :func:`load_sources` → :class:`FigureSources`.

An input path is an ensemble directory (it holds ``summary.h5``), a sweep directory, a
reproduction directory (``systems/``, ``mu/``, ``rp/``, ``size/``, as written by
``forcetopo.reproduce`` or exported to ``data/reproduction/<budget>/``), or any directory searched
recursively for ``summary.h5``. Every ensemble becomes an :class:`EnsembleEntry`, classified from
the parameters stored in its summary (not from directory names): the preset, N, rp, μ, kt, vc and
the sweep key/value.

ρ_c with 68 % bootstrap bounds is taken from a ``rho_c.csv`` in the input directory or one of its
parents (the ``ensemble`` column is the ensemble directory relative to that file's directory);
otherwise from the summary (``rho_c_b0``, ``rho_c_z``) with NaN bounds.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..ensemble.layout import RHO_C_CSV, SUMMARY_H5, first_run_file, summary_dirs
from ..errors import InputError

__all__ = ["MissingData", "EnsembleEntry", "FigureSources", "load_sources", "nearest_snapshot",
           "BASE_SYSTEM"]

#: The system a sweep varies one parameter of (the paper's ρ_c study): poly-static, μ = 0.5,
#: rp = 0.2. Its own value is added to :meth:`FigureSources.sweep`.
BASE_SYSTEM = "poly-static"

_NAN3 = (math.nan, math.nan, math.nan)


class MissingData(InputError):
    """The data a figure needs is not among the sources (e.g. "no mono-static ensemble");
    :func:`forcetopo.figures.draw_figures` reports it as a skipped figure."""


@dataclass
class EnsembleEntry:
    """One ensemble directory and what it is.

    Attributes
    ----------
    path : Path
        The ensemble directory.
    summary : EnsembleSummary
        Its ``summary.h5`` (:func:`forcetopo.ensemble.read_summary`).
    label : str
        Short name for legends: the preset (``"poly-kinetic"``), a sweep member
        (``"mu=0.1"``, ``"rp=0.3"``), or ``"n=2000"`` for a size-check ensemble (same preset
        as a smaller-N one).
    preset : str or None
        Preset name from the simulation config.
    n : int
        Number of disks.
    rp : float
        Polydispersity (radius spread, dimensionless).
    mu : float
        Friction coefficient (dimensionless).
    kt : float
        Tangential spring constant [m/tau_c^2]; 0 for kinetic-only friction.
    vc : float
        Wall compression speed [d_ave/tau_c].
    static : bool
        ``kt > 0`` (static friction).
    sweep : dict or None
        ``{"key": ..., "value": ...}`` for a sweep member, else None.
    snapshots : Path or None
        A run file with snapshots: ``r0000.h5`` if present, else the lowest-numbered
        ``rNNNN.h5``, else ``snapshots.h5`` (an exported reproduction), else None.
    rho_c : dict
        ``{"b0": (value, lo, hi), "z": (value, lo, hi)}``; ``lo``/``hi`` the 68 % bootstrap
        interval, NaN if unknown.
    """

    path: Path
    summary: Any
    label: str
    preset: str | None
    n: int
    rp: float
    mu: float
    kt: float
    vc: float
    static: bool
    sweep: dict | None
    snapshots: Path | None
    rho_c: dict = field(default_factory=dict)

    @property
    def description(self) -> str:
        """Legend text naming the system: ``"poly-static (rp=0.2, kt=3.95, mu=0.5)"``."""
        return (f"{self.preset or '?'} (rp={self.rp:g}, kt={self.kt:.3g}, mu={self.mu:g}, "
                f"N={self.n})")

    def sweep_value(self, key: str) -> float:
        """This ensemble's value of the swept parameter ``key`` ("mu", "rp", "n", ...)."""
        if self.sweep is not None and self.sweep.get("key") == key:
            return float(self.sweep["value"])
        value = getattr(self, key, None)
        if value is None:
            value = self.summary.parameters.get("config", {}).get(key, math.nan)
        return float(value)


@dataclass
class FigureSources:
    """All ensembles found by :func:`load_sources`, with the look-ups the figures use."""

    entries: list[EnsembleEntry]

    def system(self, preset: str) -> EnsembleEntry | None:
        """The main ensemble of one system: not a sweep member, that preset; of several N the
        smallest (the others are the size check). None if there is none."""
        found = [e for e in self.entries if e.sweep is None and e.preset == preset]
        return min(found, key=lambda e: (e.n, str(e.path))) if found else None

    def require(self, preset: str, figure: str = "") -> EnsembleEntry:
        """:meth:`system`, or raise :class:`MissingData` naming the preset."""
        entry = self.system(preset)
        if entry is None:
            where = f"{figure}: " if figure else ""
            raise MissingData(f"{where}no {preset} ensemble")
        return entry

    def sweep(self, key: str) -> list[EnsembleEntry]:
        """Members of the sweep over ``key`` ("mu" or "rp") sorted by value, plus the base
        system (:data:`BASE_SYSTEM`, non-sweep) at its own value if present and if no member
        has that value. Empty if there is no member."""
        members = [e for e in self.entries if e.sweep is not None and e.sweep.get("key") == key]
        if not members:
            return []
        base = self.system(BASE_SYSTEM)
        if base is not None:
            value = base.sweep_value(key)
            if not any(math.isclose(m.sweep_value(key), value, abs_tol=1e-12)
                       for m in members):
                members.append(base)
        return sorted(members, key=lambda e: (e.sweep_value(key), str(e.path)))

    def sizes(self) -> list[EnsembleEntry]:
        """poly-kinetic non-sweep ensembles (the system and its size check), sorted by N."""
        found = [e for e in self.entries if e.sweep is None and e.preset == "poly-kinetic"]
        return sorted(found, key=lambda e: (e.n, str(e.path)))


def _float(text: str) -> float:
    try:
        return float(text) if text.strip() else math.nan
    except ValueError:
        return math.nan


def _read_rho_c_csv(csv_path: Path) -> dict[Path, dict]:
    """``{ensemble dir (resolved): {"b0": (v, lo, hi), "z": (v, lo, hi)}}`` from rho_c.csv."""
    table: dict[Path, dict] = {}
    try:
        with open(csv_path, newline="") as fh:
            for row in csv.DictReader(fh):
                name = (row.get("ensemble") or "").strip()
                if not name:
                    continue
                table[(csv_path.parent / name).resolve()] = {
                    q: tuple(_float(row.get(f"rho_c_{q}{s}", "")) for s in ("", "_lo", "_hi"))
                    for q in ("b0", "z")
                }
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"{csv_path}: cannot read ({exc}); fix or remove the file") from None
    return table


def _rho_c_tables(roots: Sequence[Path]) -> list[dict[Path, dict]]:
    seen, tables = set(), []
    for root in roots:
        for directory in (root, *root.parents):
            candidate = directory / RHO_C_CSV
            if candidate in seen:
                continue
            seen.add(candidate)
            if candidate.is_file():
                tables.append(_read_rho_c_csv(candidate))
    return tables


def _entry(path: Path, tables: list[dict[Path, dict]]) -> EnsembleEntry:
    from ..ensemble import read_summary

    try:
        summary = read_summary(path)
    except InputError as exc:
        raise type(exc)(f"{exc}; remove {path} from the inputs or re-run its ensemble") from None
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(f"{path / SUMMARY_H5}: unreadable summary ({exc}); remove it from "
                         "the inputs or re-run forcetopo ensemble") from None
    config = summary.parameters.get("config") or {}
    sweep = summary.parameters.get("sweep") or None
    kt = float(config.get("kt", math.nan))
    preset = config.get("preset")
    if sweep is not None:
        label = f"{sweep['key']}={float(sweep['value']):g}"
    else:
        label = str(preset or path.name)
    rho_c = {"b0": (float(summary.rho_c_b0), math.nan, math.nan),
             "z": (float(summary.rho_c_z), math.nan, math.nan)}
    resolved = path.resolve()
    for table in tables:
        if resolved in table:
            rho_c = dict(table[resolved])
            break
    return EnsembleEntry(
        path=path, summary=summary, label=label, preset=preset,
        n=int(config.get("n", 0)), rp=float(config.get("rp", math.nan)),
        mu=float(config.get("mu", math.nan)), kt=kt, vc=float(config.get("vc", math.nan)),
        static=bool(kt > 0), sweep=dict(sweep) if sweep else None,
        snapshots=first_run_file(path), rho_c=rho_c,
    )


def load_sources(paths: Sequence[str | os.PathLike]) -> FigureSources:
    """Find and read every ensemble under ``paths``.

    Parameters
    ----------
    paths : sequence of str or path-like
        Ensemble directories, sweep directories, or any directories to search recursively for
        ``summary.h5`` (e.g. a reproduction directory).

    Returns
    -------
    FigureSources
        One entry per ensemble directory (duplicates removed), in the order found.

    Raises
    ------
    InputError
        A path that does not exist, no ``summary.h5`` under any path, or an unreadable summary.

    Examples
    --------
    The committed reproduction (from a checkout's root): B0/N per ρ target and threshold.

    >>> sources = load_sources(["data/reproduction/machine"])
    >>> sources.system("poly-kinetic").summary.mean["b0_per_n"].shape
    (57, 201)
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    roots = []
    for raw in paths:
        root = Path(raw)
        if not root.exists():
            raise InputError(f"{str(root)!r} does not exist; give an ensemble or reproduction "
                             "directory")
        if not root.is_dir():
            raise InputError(f"{str(root)!r} is not a directory; give an ensemble directory "
                             "(the one holding summary.h5) or a reproduction directory")
        roots.append(root)
    if not roots:
        raise InputError("no input directories; give an ensemble or reproduction directory")
    tables = _rho_c_tables([r.resolve() for r in roots])
    entries, seen = [], set()
    for root in roots:
        for directory in summary_dirs(root):
            key = directory.resolve()
            if key in seen:
                continue
            seen.add(key)
            entries.append(_entry(directory, tables))
    if not entries:
        names = ", ".join(repr(str(r)) for r in roots)
        raise InputError(f"no summary.h5 found under {names}; run forcetopo ensemble (or "
                         "forcetopo reproduce) first, or give the directory that holds them")
    _label_size_checks(entries)
    return FigureSources(entries)


def _label_size_checks(entries: list[EnsembleEntry]) -> None:
    """Non-sweep ensembles sharing a preset with a smaller-N one are labelled ``n=N``."""
    smallest: dict[str | None, int] = {}
    for e in entries:
        if e.sweep is None:
            smallest[e.preset] = min(smallest.get(e.preset, e.n), e.n)
    for e in entries:
        if e.sweep is None and e.n > smallest[e.preset]:
            e.label = f"n={e.n}"


def nearest_snapshot(path: str | os.PathLike, rho: float):
    """The snapshot of run file ``path`` whose packing fraction is nearest ``rho``.

    Parameters
    ----------
    path : str or path-like
        A run file (``rNNNN.h5`` or an exported ``snapshots.h5``).
    rho : float
        Target packing fraction (dimensionless).

    Returns
    -------
    index : int
        Its index in the file.
    snapshot : forcetopo.io.Snapshot

    Raises
    ------
    MissingData
        The file holds no snapshots.
    """
    from ..io import read_snapshot, snapshot_table

    table = snapshot_table(path)
    if not table:
        raise MissingData(f"{path}: the run file holds no snapshots")
    rhos = [float(row.get("rho", math.nan)) for row in table]
    index = min(range(len(rhos)), key=lambda k: (abs(rhos[k] - float(rho))
                                                  if math.isfinite(rhos[k]) else math.inf))
    return index, read_snapshot(path, index)
