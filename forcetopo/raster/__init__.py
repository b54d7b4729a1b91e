"""Force images: paint simulated snapshots, read photoelastic photos, export images.

Public names are re-exported from the modules of this package; see ``docs/raster.md``.
"""

from .disks import (
    CONTACT_NECK,
    DEFAULT_MAX_PIXELS,
    DEFAULT_RESOLUTION,
    DISK_SHRINK,
    ForceImage,
    contact_pairs,
    force_image,
    paint_disks,
    snapshot_image,
    wall_disks,
)

__all__ = [
    "CONTACT_NECK",
    "DEFAULT_MAX_PIXELS",
    "DEFAULT_RESOLUTION",
    "DISK_SHRINK",
    "ForceImage",
    "contact_pairs",
    "force_image",
    "paint_disks",
    "snapshot_image",
    "wall_disks",
]
