"""The directory of an ensemble: file names, and the manifest that records how it was made.

One ensemble directory holds::

    manifest.json          parameters, root seed, per-realization seeds, forcetopo version, status
    r0000.h5               realization 0: the simulation run file (docs/file-format.md)
    r0000.measures.h5      realization 0: the measures of each of its snapshots
    ...
    summary.h5, summary.csv   the ensemble reduction (written last)

A parameter sweep (``--sweep rp=0.1,0.2``) is a directory with ``sweep.json`` and one ensemble
directory per value, named ``rp=0.1``, ``rp=0.2``, ...

The manifest's ``parameters`` are the identity of the ensemble: running a command whose
parameters differ on the same directory is refused with a message naming the first difference.
The number of realizations is not part of it: seeds are derived per index
(:func:`~forcetopo.ensemble.seeds.realization_seeds`), so an ensemble can be extended (or a
summary made of its first realizations) by changing ``--realizations`` alone.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..errors import FormatError, InputError

__all__ = [
    "MANIFEST_FORMAT",
    "MANIFEST_VERSION",
    "EnsembleLayout",
    "SweepLayout",
    "member_name",
    "parameter_flag",
    "first_difference",
    "read_json",
    "write_json_atomically",
    "open_ensemble",
    "open_sweep",
    "MANIFEST_NAME",
    "SWEEP_NAME",
    "SWEEP_CSV",
    "SUMMARY_H5",
    "SUMMARY_CSV",
    "EXPORTED_RUN_NAME",
    "RUN_FILE",
    "MEASURES_GLOB",
    "RHO_C_CSV",
    "REPRODUCTION_JSON",
    "CONVERGENCE_JSON",
    "CLAIMS_JSON",
    "run_files",
    "first_run_file",
    "summary_dirs",
    "ensemble_dirs",
]

#: ``format`` of ``manifest.json`` and its ``major.minor`` version.
MANIFEST_FORMAT = "forcetopo-ensemble"
MANIFEST_VERSION = (1, 0)
#: ``format`` of ``sweep.json``.
SWEEP_FORMAT = "forcetopo-ensemble-sweep"

MANIFEST_NAME = "manifest.json"
SWEEP_NAME = "sweep.json"
SUMMARY_H5 = "summary.h5"
SUMMARY_CSV = "summary.csv"
SWEEP_CSV = "sweep.csv"
#: The run file of an exported ensemble: realization 0's snapshots nearest each ρ target
#: (:mod:`forcetopo.reproduce.export`).
EXPORTED_RUN_NAME = "snapshots.h5"
#: A realization's run file, ``rNNNN.h5``; group 1 is its index.
RUN_FILE = re.compile(r"^r(\d{4,})\.h5$")
#: Glob of the realizations' measures files (what marks a run directory).
MEASURES_GLOB = "r[0-9][0-9][0-9][0-9].measures.h5"

# Files of a reproduction directory or its export (:mod:`forcetopo.reproduce`).
#: ρ_c of every ensemble with its bootstrap interval.
RHO_C_CSV = "rho_c.csv"
#: The export's provenance, budget and timings.
REPRODUCTION_JSON = "reproduction.json"
#: A convergence study's reduced numbers.
CONVERGENCE_JSON = "convergence.json"
#: The claims evaluated on a reproduction (:mod:`forcetopo.reproduce.claims_json`).
CLAIMS_JSON = "claims.json"

#: Parameters of an ensemble that are not SimulationConfig fields -> their command-line flag.
_FLAGS = {
    "root_seed": "--seed",
    "thresholds": "--thresholds",
    "resolution": "--resolution",
    "min_hole_area": "--min-hole-area",
    "force_bins": "force_bins (Python API)",
    "r_bins": "r_bins (Python API)",
    "sweep": "--sweep",
}


@dataclass(frozen=True)
class EnsembleLayout:
    """File names inside one ensemble directory.

    Attributes
    ----------
    root : Path
        The ensemble directory.
    """

    root: Path

    @property
    def manifest(self) -> Path:
        """``manifest.json``."""
        return self.root / MANIFEST_NAME

    @property
    def summary(self) -> Path:
        """``summary.h5``, the ensemble reduction."""
        return self.root / SUMMARY_H5

    @property
    def summary_csv(self) -> Path:
        """``summary.csv``, the same reduction as a tidy table."""
        return self.root / SUMMARY_CSV

    def stem(self, index: int) -> str:
        """``r0003`` for realization 3 (at least four digits)."""
        return f"r{index:04d}"

    def run_path(self, index: int) -> Path:
        """The simulation run file of realization ``index``."""
        return self.root / f"{self.stem(index)}.h5"

    def measures_path(self, index: int) -> Path:
        """The per-snapshot measures of realization ``index``."""
        return self.root / f"{self.stem(index)}.measures.h5"

    def worker_path(self, index: int) -> Path:
        """Hidden note of the process working on realization ``index`` (its pid)."""
        return self.root / f".{self.stem(index)}.worker"


@dataclass(frozen=True)
class SweepLayout:
    """A sweep directory: ``sweep.json`` plus one ensemble directory per swept value."""

    root: Path

    @property
    def manifest(self) -> Path:
        """``sweep.json``."""
        return self.root / SWEEP_NAME

    @property
    def summary_csv(self) -> Path:
        """``sweep.csv``: rho_c and the other per-ensemble numbers against the swept value."""
        return self.root / SWEEP_CSV

    def member(self, key: str, value: Any) -> EnsembleLayout:
        """The ensemble directory of ``key=value``."""
        return EnsembleLayout(self.root / member_name(key, value))


def run_files(directory: str | os.PathLike) -> list[Path]:
    """The realizations' run files ``rNNNN.h5`` in ``directory``, by index."""
    directory = Path(directory)
    runs = sorted((int(m[1]), directory / name) for name in os.listdir(directory)
                  if (m := RUN_FILE.match(name)) and (directory / name).is_file())
    return [path for _, path in runs]


def first_run_file(directory: str | os.PathLike) -> Path | None:
    """A run file with snapshots in an ensemble directory: ``r0000.h5`` if present, else the
    lowest-numbered ``rNNNN.h5``, else an exported ``snapshots.h5``, else None."""
    directory = Path(directory)
    first = EnsembleLayout(directory).run_path(0)
    if first.is_file():
        return first
    runs = run_files(directory)
    if runs:
        return runs[0]
    if (directory / EXPORTED_RUN_NAME).is_file():
        return directory / EXPORTED_RUN_NAME
    return None


def summary_dirs(path: str | os.PathLike) -> list[Path]:
    """``path`` itself if it holds a ``summary.h5``, else every directory below it that does,
    walked in name order (hidden directories skipped)."""
    path = Path(path)
    if (path / SUMMARY_H5).is_file():
        return [path]
    found = []
    for root, dirs, files in os.walk(path):
        dirs[:] = sorted(d for d in dirs if not d.startswith("."))
        if SUMMARY_H5 in files:
            found.append(Path(root))
    return found


def ensemble_dirs(root: str | os.PathLike) -> list[Path]:
    """Every directory at or below ``root`` holding a ``summary.h5``, sorted by path."""
    return sorted(p.parent for p in Path(root).rglob(SUMMARY_H5))


def member_name(key: str, value: Any) -> str:
    """Directory name of a sweep member: ``rp=0.1``, ``n=2000`` (floats in shortest repr),
    ``wall_rows=affine``."""
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"sweep value {value!r} of {key} must be a number")
    if isinstance(value, str):
        if not value or "/" in value or value.startswith("."):
            raise InputError(f"sweep value {value!r} of {key} cannot name a directory")
        return f"{key}={value}"
    if isinstance(value, (int, np.integer)):
        return f"{key}={int(value)}"
    return f"{key}={float(value)!r}"


def parameter_flag(name: str) -> str:
    """The command-line flag of an ensemble parameter (``rho_max`` -> ``--rho-max``)."""
    return _FLAGS.get(name, "--" + name.replace("_", "-"))


def _short(value: Any) -> str:
    if isinstance(value, list) and len(value) > 4:
        nums = [v for v in value if isinstance(v, (int, float))]
        if len(nums) == len(value):
            return f"[{len(value)} values {value[0]:g}..{value[-1]:g}]"
        return f"[{len(value)} values]"
    if isinstance(value, dict):
        return ",".join(f"{k}={v}" for k, v in value.items())
    return "none" if value is None else str(value)


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return float(a) == float(b)
    return a == b


def first_difference(stored: Mapping[str, Any], requested: Mapping[str, Any]) -> str | None:
    """Name of the first parameter (flattened: ``config`` fields first) that differs, or None."""
    def flat(params: Mapping[str, Any]) -> dict[str, Any]:
        out = dict(params.get("config", {}))
        out.update({k: v for k, v in params.items() if k != "config"})
        return out

    a, b = flat(stored), flat(requested)
    # the preset first: it sets several fields, so its flag is the fix when it differs
    names = list(a) + [k for k in b if k not in a]
    for name in sorted(names, key=lambda n: n != "preset"):
        if not _same(a.get(name), b.get(name)):
            return name
    return None


def _flat_value(params: Mapping[str, Any], name: str) -> Any:
    config = params.get("config", {})
    return config[name] if name in config else params.get(name)


def difference_message(where: Path, stored: Mapping[str, Any], requested: Mapping[str, Any],
                       name: str) -> str:
    """One line: which parameter differs, its two values, and the fix."""
    flag = parameter_flag(name)
    if name == "sweep":
        sweep = stored.get("sweep") or {}
        if sweep:
            return (f"{str(where)!r} is the {sweep.get('key')}={sweep.get('value')} member of a "
                    f"sweep; run the --sweep {sweep.get('key')}=... command on its parent "
                    "directory, or choose another --out")
    value = _flat_value(stored, name)
    old, new = _short(value), _short(_flat_value(requested, name))
    return (f"{str(where)!r} holds an ensemble made with {name}={old}, this command has "
            f"{name}={new}; {_rerun_hint(flag, value)} to continue that ensemble, or choose "
            "another --out")


def _rerun_hint(flag: str, value: Any) -> str:
    """``rerun with --rp 0.2`` in a form the command line accepts (a grid as START:STOP:STEP,
    a default as no flag)."""
    if value is None:
        return f"rerun without {flag}"
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        if len(value) > 2:
            steps = np.diff(np.asarray(value, dtype=np.float64))
            if np.allclose(steps, steps[0], rtol=1e-9, atol=1e-12):
                return f"rerun with {flag} {value[0]:.10g}:{value[-1]:.10g}:{steps[0]:.10g}"
        if len(value) <= 20:
            return f"rerun with {flag} " + ",".join(f"{v:.10g}" for v in value)
        return f"rerun with {flag} and the {len(value)} values in manifest.json"
    return f"rerun with {flag} {_short(value)}"


# ----------------------------------------------------------------------------- JSON files


#: The fix for a damaged manifest (every file is written atomically, so only an edit or a
#: foreign file gets here).
_FIX_JSON = "restore it, or move the directory away and choose another --out"


def read_json(path: Path, *, kind: str) -> dict[str, Any]:
    """Read a manifest-like JSON object, or raise a one-line FormatError."""
    try:
        text = path.read_text()
    except OSError as exc:
        raise InputError(f"cannot read {str(path)!r} ({exc.strerror or exc})") from None
    try:
        data = json.loads(text)
    except ValueError:
        raise FormatError(f"{str(path)!r} is not valid JSON; it is not a forcetopo {kind}: "
                          f"{_FIX_JSON}") from None
    if not isinstance(data, dict):
        raise FormatError(f"{str(path)!r} is not a forcetopo {kind} (not a JSON object): "
                          f"{_FIX_JSON}")
    return data


def write_json_atomically(path: Path, data: Mapping[str, Any]) -> None:
    """Write ``data`` as JSON atomically and durably (:mod:`forcetopo._atomic`)."""
    from .._atomic import write_text_atomically

    write_text_atomically(path, json.dumps(data, indent=1, allow_nan=True) + "\n")


def _check_format(data: Mapping[str, Any], path: Path, name: str) -> None:
    from ..io.format_check import check_format

    check_format(path, data.get("format"), data.get("format_version"), format_name=name,
                 version=MANIFEST_VERSION, what=f"{name} file")


def _prepare_directory(root: Path, *, marker: str, other: str, other_hint: str) -> bool:
    """Create ``root`` if needed; True if it already holds ``marker``. Refuse foreign content."""
    if root.exists() and not root.is_dir():
        raise InputError(f"--out {str(root)!r} is a file; give a directory for the ensemble")
    if (root / other).exists():
        raise InputError(f"--out {str(root)!r} holds {other_hint}; choose another --out")
    exists = (root / marker).exists()
    if root.exists() and not exists:
        visible = [p.name for p in root.iterdir() if not p.name.startswith(".")]
        if visible:
            raise InputError(
                f"--out {str(root)!r} is not empty and is not an ensemble directory (no {marker}); "
                "choose a new or empty directory"
            )
    try:
        root.mkdir(parents=True, exist_ok=True)
        probe = root / f".probe-{os.getpid()}"
        probe.open("xb").close()
        probe.unlink()
    except OSError as exc:
        if exists:  # e.g. a finished ensemble on read-only media: it can be read, not continued
            raise InputError(
                f"cannot write to {str(root)!r} ({exc.strerror or exc}); the ensemble there can "
                "be read (forcetopo.ensemble.read_summary) but not continued: copy it to a "
                "writable --out"
            ) from None
        raise InputError(
            f"cannot write to {str(root)!r} ({exc.strerror or exc}); choose a writable --out"
        ) from None
    return exists


def open_ensemble(layout: EnsembleLayout, parameters: Mapping[str, Any], *,
                  realizations: int, seeds: list[int], forcetopo_version: str,
                  normalize: Callable[[Mapping[str, Any]], Mapping[str, Any]] | None = None
                  ) -> dict[str, Any]:
    """Create the ensemble directory and its manifest, or check an existing one.

    Returns the manifest (a dict, already written) with ``realizations`` and ``seeds`` set to
    the requested count. ``normalize`` is applied to the stored parameters before they are
    compared (e.g. to fill in defaults of fields added since the manifest was written).

    Raises
    ------
    InputError
        The directory belongs to a different ensemble (the message names the first differing
        parameter), holds a sweep or unrelated files, or cannot be written.
    """
    exists = _prepare_directory(layout.root, marker=MANIFEST_NAME, other=SWEEP_NAME,
                                other_hint="a parameter sweep (sweep.json): add the same --sweep")
    if exists:
        manifest = read_json(layout.manifest, kind="ensemble manifest")
        _check_format(manifest, layout.manifest, MANIFEST_FORMAT)
        stored = manifest.get("parameters", {})
        if normalize is not None:
            stored = dict(normalize(stored))
        name = first_difference(stored, parameters)
        if name is not None:
            raise InputError(difference_message(layout.root, stored, parameters, name))
        old_seeds = manifest.get("seeds", [])
        common = min(len(old_seeds), len(seeds))
        if old_seeds[:common] != seeds[:common]:  # cannot happen unless the file was edited
            raise FormatError(f"{str(layout.manifest)!r}: the recorded seeds do not follow from "
                              "the root seed; the manifest was edited")
        versions = list(manifest.get("forcetopo_versions", [manifest.get("forcetopo_version")]))
        if forcetopo_version not in versions:
            versions.append(forcetopo_version)
        manifest["forcetopo_versions"] = versions
        if len(old_seeds) > len(seeds):
            seeds = old_seeds[: len(seeds)]
    else:
        manifest = {
            "format": MANIFEST_FORMAT,
            "format_version": f"{MANIFEST_VERSION[0]}.{MANIFEST_VERSION[1]}",
            "forcetopo_version": forcetopo_version,
            "forcetopo_versions": [forcetopo_version],
            "parameters": dict(parameters),
            "status": {},
        }
    manifest["realizations"] = int(realizations)
    manifest["seeds"] = list(seeds)
    write_json_atomically(layout.manifest, manifest)
    return manifest


def open_sweep(layout: SweepLayout, key: str, values: list[Any]) -> dict[str, Any]:
    """Create or check a sweep directory's ``sweep.json`` (the swept key must not change)."""
    exists = _prepare_directory(layout.root, marker=SWEEP_NAME, other=MANIFEST_NAME,
                                other_hint="a single ensemble (manifest.json), not a sweep: "
                                "drop --sweep")
    names = [member_name(key, v) for v in values]
    if exists:
        data = read_json(layout.manifest, kind="sweep manifest")
        _check_format(data, layout.manifest, SWEEP_FORMAT)
        if data.get("key") != key:
            raise InputError(
                f"{str(layout.root)!r} holds a sweep over {data.get('key')}, this command sweeps "
                f"{key}; rerun with --sweep {data.get('key')}=... or choose another --out"
            )
        members = list(data.get("members", []))
        members += [n for n in names if n not in members]
        data["members"] = members
    else:
        data = {
            "format": SWEEP_FORMAT,
            "format_version": f"{MANIFEST_VERSION[0]}.{MANIFEST_VERSION[1]}",
            "key": key,
            "members": names,
        }
    write_json_atomically(layout.manifest, data)
    return data
