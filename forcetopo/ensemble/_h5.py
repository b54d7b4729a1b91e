"""Opening the ensemble's own HDF5 files (summary, per-realization measures) for reading:
the format check every forcetopo file shares (:mod:`forcetopo.io._format`)."""

from __future__ import annotations

from ..io._format import open_hdf5_checked as open_checked
from ..io._format import text

__all__ = ["open_checked", "text"]
