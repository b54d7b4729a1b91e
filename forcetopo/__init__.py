"""forcetopo: topology of force networks in compressed granular media.

Reproduces and extends Kondic et al., "Topology of force networks in compressed granular
media", EPL 97, 54001 (2012): a DEM of slowly compressed 2D disks (:mod:`forcetopo.simulate`),
force images from snapshots and photoelastic photos (:mod:`forcetopo.raster`), and cubical
homology of those images (:mod:`forcetopo.homology`).

Importing forcetopo does not load matplotlib or Dask.
"""

from __future__ import annotations

__version__ = "0.1.0"

from . import errors  # noqa: E402
from .errors import (  # noqa: E402
    ForcetopoError,
    FormatError,
    FormatVersionError,
    InputError,
    SimulationError,
)

__all__ = [
    "__version__",
    "errors",
    "ForcetopoError",
    "FormatError",
    "FormatVersionError",
    "InputError",
    "SimulationError",
]
