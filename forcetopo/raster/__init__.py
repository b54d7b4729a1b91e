"""Force images: paint disk packings (simulated snapshots, and a photo's disks once their
values are known) and export images.

- :mod:`.disks` — paint disk packings (``F/<F>`` per disk) with contact connectivity kept.
- :mod:`.export` — 16-bit PNG / float TIFF with the scale recorded; Fig. 1-like rendering.

Reading photos and their force proxies are in :mod:`forcetopo.photo`.

See ``docs/raster.md``.
"""

from .disks import (
    CONTACT_NECK,
    DEFAULT_MAX_PIXELS,
    DEFAULT_RESOLUTION,
    DISK_SHRINK,
    JOIN_GAP,
    ForceImage,
    contact_pairs,
    periodic_contact_pairs,
    force_image,
    paint_disks,
    snapshot_image,
    wall_disks,
)
from .export import (
    DEFAULT_PNG_SCALE,
    atomic_write,
    read_png16,
    read_tiff_float,
    render_force_image,
    write_png16,
    write_tiff_float,
)

__all__ = [
    # disks
    "CONTACT_NECK",
    "DEFAULT_MAX_PIXELS",
    "DEFAULT_RESOLUTION",
    "DISK_SHRINK",
    "JOIN_GAP",
    "ForceImage",
    "contact_pairs",
    "periodic_contact_pairs",
    "force_image",
    "paint_disks",
    "snapshot_image",
    "wall_disks",
    # export
    "DEFAULT_PNG_SCALE",
    "atomic_write",
    "read_png16",
    "read_tiff_float",
    "render_force_image",
    "write_png16",
    "write_tiff_float",
]

