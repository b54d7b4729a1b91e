"""Import other simulators' output as forcetopo run files (``forcetopo import``).

Readers, one module per format, each yielding frames in the source's units:

- :mod:`.lammps` — LAMMPS / LIGGGHTS ``dump custom`` (atoms) + ``dump local`` (contacts);
  :mod:`.lammps_log` reads the run's log or input script (columns, ``fix wall/gran`` walls).
- :mod:`.mercurydpm` — MercuryDPM ``.data`` + ``.fstat`` (2D).
- :mod:`.table` — ``particles.csv`` + ``contacts.csv`` (YADE and anything else).

:mod:`.frames` turns the frames into snapshots (walls, box, ρ, units, exposure averaging) and
streams them into an ordinary run file whose ``provenance`` records where it came from; every
forcetopo command reads it like a simulated run. See ``docs/import.md``.
"""

from .frames import (BOX_RULES, ImportOptions, ImportResult, RawFrame, frame_selection,
                     write_import)
from .lammps import CONTACT_PRESETS, import_lammps, parse_columns
from .lammps_log import parse_walls, read_lammps_script
from .mercurydpm import import_mercurydpm
from .table import import_table

__all__ = [
    "BOX_RULES",
    "CONTACT_PRESETS",
    "ImportOptions",
    "ImportResult",
    "RawFrame",
    "frame_selection",
    "import_lammps",
    "import_mercurydpm",
    "import_table",
    "parse_columns",
    "parse_walls",
    "read_lammps_script",
    "write_import",
]
