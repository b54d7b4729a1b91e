"""Reading and writing forcetopo files (HDF5 snapshots; see ``docs/file-format.md``)."""

from .snapshot import WALL_IDS, Snapshot

__all__ = ["Snapshot", "WALL_IDS"]
