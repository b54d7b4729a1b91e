"""Reading and writing forcetopo files (HDF5 snapshots; see ``docs/file-format.md``)."""

from .hdf5 import (
    FORMAT_NAME,
    FORMAT_VERSION,
    Checkpoint,
    RunData,
    RunFileWriter,
    create_run_file,
    iter_snapshots,
    read_checkpoint,
    read_provenance,
    read_run,
    read_run_attrs,
    read_snapshot,
    snapshot_count,
    snapshot_table,
    update_run_file,
    verify_run_file,
    reseal,
)
from .snapshot import WALL_IDS, Snapshot

__all__ = [
    "Snapshot",
    "WALL_IDS",
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "RunData",
    "Checkpoint",
    "read_run",
    "read_snapshot",
    "iter_snapshots",
    "snapshot_count",
    "snapshot_table",
    "read_run_attrs",
    "read_checkpoint",
    "create_run_file",
    "update_run_file",
    "RunFileWriter",
    "read_provenance",
    "verify_run_file",
    "reseal",
]
