"""Photoelastic photos: the forward model (stress of loaded disks, fringe intensity, synthetic
photos).

- :mod:`.stress` — the stress of a disk under point contact forces (sum of Flamant solutions),
  ``sigma_1 - sigma_2`` and the polariscope intensity.

See ``docs/render.md``.
"""

from .stress import (
    DEFAULT_CORE,
    contact_forces,
    disk_stress,
    fringe_intensity,
    principal_difference,
    stress_basis,
    stress_difference,
)

__all__ = [
    # forward model: stress
    "DEFAULT_CORE",
    "contact_forces",
    "disk_stress",
    "fringe_intensity",
    "principal_difference",
    "stress_basis",
    "stress_difference",
]
