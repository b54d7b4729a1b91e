"""Betti curves of photos and simulation runs: the library behind ``forcetopo analyze``.

- :mod:`.files` — one file (photo or run) into a :class:`FileAnalysis`.
- :mod:`.photos` — one photo into its disks (given or found), its field and its proxy.
- :mod:`.images` — force images written beside the curves; axis labels.
- :mod:`.write` — ``betti.csv``, ``disks.csv``, names of outputs, everything at once.
- :mod:`.plots` — B0 and B1 against the threshold, per file and all inputs.
- :mod:`.resume` — each file's results kept as it finishes, reused by the same command again.

See ``docs/analyze.md``.
"""

from .files import (
    AnalyzeOptions,
    CurveRecord,
    DiskValues,
    FileAnalysis,
    analyze_file,
    file_kind,
)
from .images import axis_label, save_force_image
from .photos import DETECTORS, Detection, PhotoRead, read_photo
from .plots import plot_file, plot_overlay
from .resume import PartialResults, provenance
from .write import (
    BETTI_COLUMNS,
    DISK_COLUMNS,
    output_names,
    write_betti_csv,
    write_analyze_json,
    write_disks_csv,
    write_results,
)

__all__ = [
    "AnalyzeOptions",
    "CurveRecord",
    "DiskValues",
    "FileAnalysis",
    "analyze_file",
    "file_kind",
    "plot_file",
    "plot_overlay",
    "PartialResults",
    "provenance",
    "BETTI_COLUMNS",
    "DISK_COLUMNS",
    "axis_label",
    "output_names",
    "save_force_image",
    "write_betti_csv",
    "write_disks_csv",
    "write_analyze_json",
    "write_results",
    "DETECTORS",
    "Detection",
    "PhotoRead",
    "read_photo",
]
