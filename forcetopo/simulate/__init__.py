"""DEM simulation of slowly compressed 2D disks (Kondic et al. 2012) writing HDF5 snapshots.

The engine (:class:`Engine`) advances one packing; the driver (:func:`simulate`,
:func:`resume_run`) builds the start, follows the packing-fraction schedule, averages forces over
the exposure window and writes the run file (``docs/file-format.md``, ``docs/simulate.md``).
"""

from .config import KN_DEFAULT, PRESETS, SimulationConfig, build_config, load_toml
from .engine import Engine
from .initial import InitialState, check_overlaps, load_csv, load_initial, square_lattice
from .run import CornerCrushWarning, RunSummary, resume_run, simulate, take_snapshot
from .schedule import build_events, rho_targets, step_reaching

__all__ = [
    "Engine",
    "SimulationConfig",
    "PRESETS",
    "KN_DEFAULT",
    "build_config",
    "load_toml",
    "InitialState",
    "square_lattice",
    "load_csv",
    "load_initial",
    "check_overlaps",
    "simulate",
    "resume_run",
    "RunSummary",
    "CornerCrushWarning",
    "take_snapshot",
    "rho_targets",
    "step_reaching",
    "build_events",
]
