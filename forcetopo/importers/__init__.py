"""Import other simulators' output as forcetopo run files (``forcetopo import``).

Readers, one module per format, each yielding frames in the source's units:

- :mod:`.lammps` — LAMMPS / LIGGGHTS ``dump custom`` (atoms) + ``dump local`` (contacts);
  :mod:`.lammps_log` reads the run's log or input script (columns, ``fix wall/gran`` walls).
- :mod:`.mercurydpm` — MercuryDPM ``.data`` + ``.fstat`` (2D).
- :mod:`.table` — ``particles.csv`` + ``contacts.csv`` (YADE and anything else).

:mod:`.frames` turns the frames into snapshots (walls, box, ρ, units, exposure averaging) and
streams them into an ordinary run file whose ``provenance`` records where it came from; every
forcetopo command reads it like a simulated run. See ``docs/import.md``.

The formats and their importers are registered once, in :mod:`.formats`. Names are resolved
lazily: importing this package (as the command line does to build its parser) loads neither
NumPy nor h5py.
"""

from .._lazy import lazy_names
from .formats import IMPORT_FORMATS

#: Defining module -> its public names (the importers come from the registry of formats).
_MODULES = {
    "frames": ("BOX_RULES", "ImportOptions", "ImportResult", "RawFrame", "frame_selection",
               "write_import"),
    "lammps": ("CONTACT_PRESETS", "parse_columns", "parse_radius"),
    "lammps_log": ("parse_walls", "read_lammps_script"),
}

#: Public name -> defining module.
_LAZY = {**{name: f"{__name__}.{module}" for module, names in _MODULES.items() for name in names},
         **{fmt.function: fmt.module for fmt in IMPORT_FORMATS}}

__all__ = sorted(_LAZY)

__getattr__, __dir__ = lazy_names(__name__, _LAZY, globals())
