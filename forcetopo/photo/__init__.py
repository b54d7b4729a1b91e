"""Photoelastic photos: the forward model (stress of loaded disks, fringe intensity, synthetic
photos).

- :mod:`.stress` — the stress of a disk under point contact forces (sum of Flamant solutions),
  ``sigma_1 - sigma_2`` and the polariscope intensity.
- :mod:`.scene` — disks [pixels] and contact forces [N] to render; their CSV files.
- :mod:`.render` — synthetic photos: optics, camera effects, supersampling.
- :mod:`.snapshot_scene` — a simulated snapshot as a scene (run lengths to pixels, model
  forces to newtons, signs of the stored tangential magnitudes).
- :mod:`.render_files` — photos written as PNG with provenance, from run files or CSVs.

See ``docs/render.md``.
"""

from .render import MAX_PIXELS, Optics, RenderedPhoto, render_photo
from .render_files import RenderSummary, render_csv_files, render_run_file, write_photo_png
from .scene import (
    ContactForces,
    DiskLoads,
    Scene,
    disk_loads,
    read_contacts_csv,
    write_contacts_csv,
    write_disks_csv,
)
from .snapshot_scene import (
    SnapshotScene,
    auto_force_unit,
    balance_forces,
    disk_imbalance,
    snapshot_scene,
)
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
    # forward model: scenes and synthetic photos
    "ContactForces",
    "DiskLoads",
    "Scene",
    "disk_loads",
    "read_contacts_csv",
    "write_contacts_csv",
    "write_disks_csv",
    "MAX_PIXELS",
    "Optics",
    "RenderedPhoto",
    "render_photo",
    "SnapshotScene",
    "auto_force_unit",
    "balance_forces",
    "disk_imbalance",
    "snapshot_scene",
    "RenderSummary",
    "render_csv_files",
    "render_run_file",
    "write_photo_png",
]
