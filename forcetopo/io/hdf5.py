"""The HDF5 file of a simulation run: writer (crash-safe) and reader.

The layout is specified in ``docs/file-format.md``. In short: root attributes ``format``,
``format_version`` (``"major.minor"``), ``forcetopo_version``, ``config`` (JSON) and a few run
attributes; one group per snapshot ``/snapshots/00000, 00001, ...``; an optional
``/checkpoint`` group holding the state a run resumes from.

Crash safety: a file is never modified in place. Every change (new snapshot, checkpoint,
status) is made on a copy in memory, written under a temporary name in the same directory,
flushed, ``fsync``-ed and renamed over the original (``os.replace`` is atomic on POSIX and
Windows). A crash or ``SIGKILL`` at any moment leaves either the old or the new file, never a
corrupt one; at worst a stale ``.NAME.tmp-PID-RANDOM`` file remains next to it. Space freed by
a replaced checkpoint is reused (HDF5 persistent free-space tracking), so the file does not
grow with checkpoints. A full disk is one :class:`OSError` naming the file (HDF5 writes only to
memory, :mod:`.integrity`).

Checksums (since 1.3): every dataset carries a Fletcher-32 checksum (scalars are stored in
their checksummed object header); a damaged file fails to read with
:class:`~forcetopo.errors.FormatError` naming it, and :func:`verify_run_file` reads all of it.
"""

from __future__ import annotations

import json
import math
import os
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np

from .._atomic import remove_stale_temp_files
from ..errors import FormatError, InputError
from .format_check import open_hdf5_checked
from .integrity import reseal
from .integrity import (STRINGS_ATTRIBUTE, create_dataset, edit_hdf5, file_image, memory_file,
                        reading, string_item, verify_hdf5, write_hdf5)
from .snapshot import Snapshot

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "RunData",
    "Checkpoint",
    "create_run_file",
    "update_run_file",
    "read_run",
    "read_snapshot",
    "iter_snapshots",
    "snapshot_count",
    "snapshot_table",
    "read_checkpoint",
    "read_run_attrs",
    "remove_stale_temp_files",
    "RunFileWriter",
    "read_provenance",
    "verify_run_file",
    "reseal",
]

#: Value of the root attribute ``format``.
FORMAT_NAME = "forcetopo-simulation"
#: Format version this module writes, ``(major, minor)``; it reads any ``1.x``.
FORMAT_VERSION = (1, 3)

#: Snapshot datasets: name -> (dtype, trailing shape); the leading dimension is N or M.
SNAPSHOT_DATASETS: dict[str, tuple[str, tuple[int, ...]]] = {
    "positions": ("float64", (2,)),
    "radii": ("float64", ()),
    "velocities": ("float64", (2,)),
    "angular_velocities": ("float64", ()),
    "force": ("float64", ()),
    "force_instant": ("float64", ()),
    "contacts": ("int64", (2,)),
    "contact_normal_force": ("float64", ()),
    "contact_tangential_force": ("float64", ()),
    "wall_positions": ("float64", ()),
}


@dataclass
class Checkpoint:
    """The state a run resumes from.

    Attributes
    ----------
    attrs : dict
        Driver bookkeeping (``step``, ``snapshot_count``, ...).
    state : dict of str to ndarray
        The engine state (:meth:`forcetopo.simulate.Engine.get_state`), arrays as stored.
    """

    attrs: dict[str, Any]
    state: dict[str, np.ndarray]


@dataclass
class RunData:
    """A whole run file in memory.

    Attributes
    ----------
    path : str
    config : dict
        The run parameters (root attribute ``config``).
    attrs : dict
        The other root attributes (``format_version``, ``status``, ``rho_start``, ...).
    snapshots : list of Snapshot
    """

    path: str
    config: dict[str, Any]
    attrs: dict[str, Any]
    snapshots: list[Snapshot] = field(default_factory=list)

    @property
    def status(self) -> str:
        """``"running"``, ``"complete"``, ``"interrupted"`` or ``"failed"``."""
        return str(self.attrs.get("status", ""))


def _h5py():
    import h5py

    return h5py


# ----------------------------------------------------------------------------- writing


def _set_attr(obj, name: str, value: Any) -> None:
    if isinstance(value, str):
        obj.attrs[name] = value
    elif isinstance(value, (bool, np.bool_)):
        obj.attrs[name] = np.bool_(value)
    elif isinstance(value, (int, np.integer)):
        obj.attrs[name] = np.int64(value)
    elif isinstance(value, (float, np.floating)):
        obj.attrs[name] = np.float64(value)
    else:
        obj.attrs[name] = np.asarray(value)


def create_run_file(
    path: str | Path,
    *,
    config: Mapping[str, Any],
    attrs: Mapping[str, Any] | None = None,
    checkpoint: Checkpoint | None = None,
    forcetopo_version: str | None = None,
) -> Path:
    """Create a run file with no snapshots, atomically (an existing file is replaced).

    Parameters
    ----------
    path : str or Path
    config : mapping
        Run parameters, stored as JSON in the root attribute ``config``.
    attrs : mapping, optional
        Further root attributes (str, int, float or arrays), e.g. ``status``, ``rho_start``.
    checkpoint : Checkpoint, optional
        The state to resume from, written in the same atomic step (so that no file of a run
        ever lacks one).
    forcetopo_version : str, optional
        Recorded as ``forcetopo_version``; default the running version.
    """
    path = Path(path)

    def build(f) -> None:
        _write_root_attrs(f, config, attrs, forcetopo_version)
        f.create_group("snapshots")
        if checkpoint is not None:
            _write_checkpoint(f, checkpoint)

    write_hdf5(path, build, fs_persist=True)
    return path


def _write_root_attrs(f, config: Mapping[str, Any], attrs: Mapping[str, Any] | None,
                      forcetopo_version: str | None) -> None:
    """The root attributes of a run file: format, versions (default the running forcetopo),
    ``config`` as JSON and the further ``attrs``."""
    if forcetopo_version is None:
        from .. import __version__ as forcetopo_version
    f.attrs["format"] = FORMAT_NAME
    f.attrs["format_version"] = f"{FORMAT_VERSION[0]}.{FORMAT_VERSION[1]}"
    f.attrs["forcetopo_version"] = str(forcetopo_version)
    f.attrs["config"] = json.dumps(dict(config))
    for name, value in (attrs or {}).items():
        _set_attr(f, name, value)


def _write_snapshot(group, snap: Snapshot) -> None:
    for name in ("rho", "time", "rho_target"):
        group.attrs[name] = np.float64(getattr(snap, name))
    group.attrs["step"] = np.int64(snap.step)
    group.attrs["exposure_steps"] = np.int64(snap.exposure_steps)
    group.attrs["kind"] = str(snap.kind)
    periodic = tuple(bool(v) for v in snap.periodic)
    if len(periodic) != 2:
        raise InputError(f"snapshot periodic must be two booleans (x, y), got {snap.periodic!r}")
    group.attrs["periodic"] = np.array(periodic, dtype=np.int8)
    group.attrs["box"] = np.asarray(snap.box, dtype=np.float64).reshape(4)
    for name, (dtype, trailing) in SNAPSHOT_DATASETS.items():
        data = np.ascontiguousarray(getattr(snap, name), dtype=dtype)
        if name == "wall_positions":
            data = data.reshape(4)
        elif trailing and data.size == 0:
            data = data.reshape((0,) + trailing)
        create_dataset(group, name, data)


def _write_checkpoint(f, checkpoint: Checkpoint) -> None:
    if "checkpoint" in f:
        del f["checkpoint"]
    g = f.create_group("checkpoint")
    for name, value in checkpoint.attrs.items():
        _set_attr(g, name, value)
    eng = g.create_group("engine")
    for name, value in checkpoint.state.items():
        create_dataset(eng, name, np.asarray(value))


def update_run_file(
    path: str | Path,
    *,
    snapshot: Snapshot | None = None,
    snapshots: Sequence[Snapshot] = (),
    checkpoint: Checkpoint | None = None,
    attrs: Mapping[str, Any] | None = None,
) -> int:
    """Append snapshots and/or replace the checkpoint and/or set root attributes, atomically.

    Works on a copy in memory, written under a temporary name and renamed over ``path`` only
    once everything is written and flushed, so ``path`` is always a complete file. The cost is
    a copy of the file, so callers batch snapshots (``snapshots=[...]``; ``snapshot`` appends
    just one, before them).

    Returns
    -------
    int
        The number of snapshots in the file afterwards.

    Raises
    ------
    OSError
        The file could not be written (``filename`` is ``path``); ``path`` is unchanged.
    """
    path = Path(path)

    def edit(f) -> int:
        snaps = f["snapshots"]
        for snap in ([snapshot] if snapshot is not None else []) + list(snapshots):
            _write_snapshot(snaps.create_group(f"{len(snaps):05d}"), snap)
        if checkpoint is not None:
            _write_checkpoint(f, checkpoint)
        for name, value in (attrs or {}).items():
            _set_attr(f, name, value)
        return len(snaps)

    return edit_hdf5(path, edit)


class RunFileWriter:
    """Write a new run file snapshot by snapshot, made visible only when complete.

    For files made in one pass (``forcetopo import``): snapshots go into the file in memory as
    they come (memory: the converted file), the root attributes are written by :meth:`finish`,
    which then writes the file under a temporary name and renames it over ``path``
    atomically. If :meth:`finish` is not reached (an exception, Ctrl-C), nothing is written and
    ``path`` is left as it was.

    Examples
    --------
    Two touching disks in a 2 x 1 box [d_ave], one snapshot:

    >>> import pathlib, tempfile
    >>> from forcetopo.io import Snapshot
    >>> z = np.zeros
    >>> snap = Snapshot(rho=0.8, step=0, time=0.0, positions=np.array([[0.5, 0.5], [1.5, 0.5]]),
    ...                 radii=np.array([0.5, 0.5]), velocities=z((2, 2)), angular_velocities=z(2),
    ...                 force=np.ones(2), force_instant=np.ones(2), contacts=np.array([[0, 1]]),
    ...                 contact_normal_force=np.ones(1), contact_tangential_force=z(1),
    ...                 wall_positions=np.array([0.0, 2.0, 0.0, 1.0]))
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "run.h5"
    >>> with RunFileWriter(path) as writer:
    ...     writer.append(snap)
    ...     _ = writer.finish(config={"n": 2}, attrs={"status": "complete"},
    ...                       provenance={"source_format": "table"})
    >>> run = read_run(path)
    >>> run.config["n"], len(run.snapshots), run.snapshots[-1].rho
    (2, 1, 0.8)
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file = None
        self.count = 0

    def __enter__(self) -> "RunFileWriter":
        self._file = memory_file(self.path, fs_persist=True)
        self._file.create_group("snapshots")
        self._strings: list[tuple[str, str, str]] = []  # below the root, for the seal
        return self

    def append(self, snapshot: Snapshot) -> None:
        """Write ``snapshot`` as the next ``/snapshots/NNNNN`` group."""
        name = f"snapshots/{self.count:05d}"
        _write_snapshot(self._file.create_group(name), snapshot)
        # a snapshot's one string (_write_snapshot): its kind; the seal need not visit them
        self._strings.append(string_item(name, "kind", str(snapshot.kind)))
        self.count += 1

    def finish(self, *, config: Mapping[str, Any], attrs: Mapping[str, Any] | None = None,
               provenance: Mapping[str, Any] | None = None,
               forcetopo_version: str | None = None) -> Path:
        """Write the root attributes (``provenance`` as JSON, since 1.2), close and rename."""
        from .._atomic import write_bytes_atomically

        f = self._file
        _write_root_attrs(f, config, attrs, forcetopo_version)
        if provenance is not None:
            f.attrs["provenance"] = json.dumps(dict(provenance))
        image = file_image(f, self._strings)
        f.close()
        self._file = None
        write_bytes_atomically(self.path, image)
        return self.path

    def __exit__(self, exc_type, exc, tb) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


# ----------------------------------------------------------------------------- reading


@contextmanager
def open_run(path: str | Path) -> Iterator[Any]:
    """Open a run file for reading, checking its format name and version."""
    path = str(path)
    if not os.path.exists(path):
        raise InputError(f"run file {path!r} not found; check the path")
    f = open_hdf5_checked(path, format_name=FORMAT_NAME, version=FORMAT_VERSION,
                          what="forcetopo simulation file")
    try:
        with reading(path):  # a checksum mismatch or damaged structure: FormatError
            if "snapshots" not in f or "config" not in f.attrs:
                raise FormatError(f"{path!r} lacks the 'snapshots' group or 'config' attribute")
            yield f
    finally:
        f.close()


def _decode(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _root_attrs(f, path: str) -> tuple[dict[str, Any], dict[str, Any]]:
    attrs = {k: _decode(v) for k, v in f.attrs.items() if k not in ("config", STRINGS_ATTRIBUTE)}
    try:
        config = json.loads(_decode(f.attrs["config"]))
    except (TypeError, ValueError):
        raise FormatError(f"{path!r}: the 'config' attribute is not valid JSON") from None
    return config, attrs


def snapshot_names(f: Any) -> list[str]:
    """The snapshot group names of an open run file, in order (``s00000``, ``s00001``, ...)."""
    return sorted(f["snapshots"].keys())


def _read_snapshot_group(group, path: str) -> Snapshot:
    values: dict[str, Any] = {}
    for name, (dtype, trailing) in SNAPSHOT_DATASETS.items():
        if name not in group:
            raise FormatError(f"{path!r}: snapshot {group.name} lacks dataset {name!r}")
        values[name] = np.asarray(group[name][()], dtype=dtype)
    for name in ("rho", "step", "time"):
        if name not in group.attrs:
            raise FormatError(f"{path!r}: snapshot {group.name} lacks attribute {name!r}")
    periodic = group.attrs.get("periodic")  # since 1.3
    periodic = (False, False) if periodic is None else \
        tuple(bool(v) for v in np.asarray(periodic).reshape(2))
    box = group.attrs.get("box")
    box = np.full(4, np.nan) if box is None else np.asarray(box, dtype=np.float64).reshape(4)
    return Snapshot(
        periodic=periodic, box=box,
        rho=float(group.attrs["rho"]),
        step=int(group.attrs["step"]),
        time=float(group.attrs["time"]),
        exposure_steps=int(group.attrs.get("exposure_steps", 0)),
        kind=str(_decode(group.attrs.get("kind", ""))),
        rho_target=float(group.attrs.get("rho_target", math.nan)),
        **values,
    )


def read_run_attrs(path: str | Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``config`` dict and the other root attributes of a run file, without snapshots."""
    with open_run(path) as f:
        return _root_attrs(f, str(path))


def snapshot_count(path: str | Path) -> int:
    """Number of snapshots in a run file."""
    with open_run(path) as f:
        return len(f["snapshots"])


def snapshot_table(path: str | Path) -> list[dict[str, Any]]:
    """The attributes (``rho``, ``step``, ``time``, ...) of every snapshot, without the data."""
    with open_run(path) as f:
        snaps = f["snapshots"]
        return [{k: _decode(v) for k, v in snaps[n].attrs.items()} for n in snapshot_names(f)]


def read_snapshot(path: str | Path, index: int = -1) -> Snapshot:
    """Read snapshot ``index`` (negative counts from the end) of a run file.

    Raises
    ------
    InputError
        If the file is missing or the index out of range.
    FormatError, FormatVersionError
        If the file is not a readable forcetopo run file of format 1.x.
    """
    with open_run(path) as f:
        names = snapshot_names(f)
        if not -len(names) <= index < len(names):
            raise InputError(
                f"{str(path)!r} holds {len(names)} snapshots; index {index} is out of range"
            )
        return _read_snapshot_group(f["snapshots"][names[index]], str(path))


def iter_snapshots(path: str | Path) -> Iterator[Snapshot]:
    """Yield the snapshots of a run file one at a time (the file stays open meanwhile)."""
    with open_run(path) as f:
        for name in snapshot_names(f):
            yield _read_snapshot_group(f["snapshots"][name], str(path))


def read_run(path: str | Path) -> RunData:
    """Read a whole run file: parameters, root attributes and every snapshot.

    Examples
    --------
    A format-1.2 fixture of the repository (three disks, two snapshots; from a checkout's root):

    >>> run = read_run("tests/data/run-v1.2.h5")
    >>> run.config["n"], len(run.snapshots), run.snapshots[-1].rho
    (3, 2, 0.625)
    """
    with open_run(path) as f:
        config, attrs = _root_attrs(f, str(path))
        snaps = [_read_snapshot_group(f["snapshots"][n], str(path)) for n in snapshot_names(f)]
    return RunData(str(path), config, attrs, snaps)


def read_provenance(path: str | Path) -> dict[str, Any] | None:
    """The ``provenance`` record of an imported run file (format 1.2: source format, files,
    units, scaling, averaging; ``docs/file-format.md``), or None for a file without one
    (written by ``forcetopo simulate``, or before 1.2)."""
    with open_run(path) as f:
        text = _decode(f.attrs.get("provenance"))
    if text is None:
        return None
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        raise FormatError(f"{str(path)!r}: the 'provenance' attribute is not valid JSON") from None


def verify_run_file(path: str | Path) -> None:
    """Read all of a run file, checking its format and every checksum (files of format 1.3
    on; older ones have none and pass if they read).

    Raises
    ------
    InputError
        The file is missing.
    FormatError, FormatVersionError
        Not a readable forcetopo run file of format 1.x, or damaged (naming the object).
    """
    with open_run(path):
        pass
    verify_hdf5(path)


def read_checkpoint(path: str | Path) -> Checkpoint | None:
    """The checkpoint of a run file, or None if it has none."""
    with open_run(path) as f:
        if "checkpoint" not in f:
            return None
        g = f["checkpoint"]
        attrs = {k: _decode(v) for k, v in g.attrs.items()}
        state = {k: np.asarray(ds[()]) for k, ds in g["engine"].items()} if "engine" in g else {}
    return Checkpoint(attrs, state)
