"""Opening the ensemble's own HDF5 files (summary, per-realization measures) for reading:
the format check every forcetopo file shares (:mod:`forcetopo.io.format_check`)."""

from __future__ import annotations

from ..io.format_check import open_hdf5_checked as open_checked
from ..io.format_check import text

__all__ = ["open_checked", "text"]
