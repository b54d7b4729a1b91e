"""Force images: paint simulated snapshots, read photoelastic photos, export images.

- :mod:`.disks` — paint disk packings (``F/<F>`` per disk) with contact connectivity kept.
- :mod:`.photo` — read photos, pick a channel, force proxies (intensity, ``G^2``, per-disk
  ``G^2``).
- :mod:`.g2` — the per-disk ``G^2`` force proxy (blur, clip at the unloaded level, rim mask;
  ``docs/photoelastic.md``).
- :mod:`.detect` — disks from a centres CSV or OpenCV's Hough transform; matching.
- :mod:`.export` — 16-bit PNG / float TIFF with the scale recorded; Fig. 1-like rendering.

See ``docs/raster.md``.
"""

from .detect import (
    DEFAULT_DETECT_BLUR,
    DEFAULT_EDGE_THRESHOLD,
    DEFAULT_SENSITIVITY,
    DiskMatch,
    detect_disks,
    match_disks,
    read_centers,
)
from .disks import (
    CONTACT_NECK,
    DEFAULT_MAX_PIXELS,
    DEFAULT_RESOLUTION,
    DISK_SHRINK,
    JOIN_GAP,
    ForceImage,
    contact_pairs,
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
from .g2 import (
    DEFAULT_G2_BLUR,
    DEFAULT_G2_CLIP,
    FIELDS,
    RIM_BLUR_REACH,
    averaging_radii,
    clip_unloaded,
    disk_g2,
    disk_interior_mask,
    photo_field,
)
from .photo import (
    CHANNELS,
    DEFAULT_CONTACT_TOLERANCE,
    DEFAULT_INTERIOR,
    DEFAULT_SMOOTH,
    PROXIES,
    PhotoForceImage,
    disk_means,
    gradient_squared,
    image_header,
    photo_force_image,
    read_image,
    select_channel,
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
    "force_image",
    "paint_disks",
    "snapshot_image",
    "wall_disks",
    # photo
    "CHANNELS",
    "DEFAULT_CONTACT_TOLERANCE",
    "DEFAULT_INTERIOR",
    "DEFAULT_SMOOTH",
    "PROXIES",
    "PhotoForceImage",
    "disk_g2",
    "disk_means",
    "gradient_squared",
    "image_header",
    "photo_force_image",
    "read_image",
    "select_channel",
    # g2
    "DEFAULT_G2_BLUR",
    "DEFAULT_G2_CLIP",
    "FIELDS",
    "RIM_BLUR_REACH",
    "averaging_radii",
    "clip_unloaded",
    "disk_interior_mask",
    "photo_field",
    # detect
    "DEFAULT_DETECT_BLUR",
    "DEFAULT_EDGE_THRESHOLD",
    "DEFAULT_SENSITIVITY",
    "DiskMatch",
    "detect_disks",
    "match_disks",
    "read_centers",
    # export
    "DEFAULT_PNG_SCALE",
    "atomic_write",
    "read_png16",
    "read_tiff_float",
    "render_force_image",
    "write_png16",
    "write_tiff_float",
]
