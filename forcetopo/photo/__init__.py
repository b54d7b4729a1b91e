"""Photoelastic photos: read them, pick a channel, find the disks, compute force proxies.

- :mod:`.read` — format from the signature, size from the header, pixels (PNG, JPEG, TIFF).
- :mod:`.channels` — one channel as intensity in ``[0, 1]``.
- :mod:`.gradient` — the squared intensity gradient ``G^2``; means over disks.
- :mod:`.g2` — the per-disk ``G^2`` force proxy (blur, clip at the unloaded level, rim mask),
  light or dark field (``docs/photoelastic.md``).
- :mod:`.centers` — disks from a centres CSV.
- :mod:`.detect` — disks from OpenCV's Hough transform; matching found and reference disks.
- :mod:`.proxy` — force-proxy images (``intensity``, ``g2``, ``g2-disks``).
- :mod:`.pipeline` — a photo and its options into disks and proxy values (what ``analyze``
  and ``compare`` run).

Painting the disks once their values are known is :func:`forcetopo.raster.paint_disks`. See
``docs/raster.md`` and ``docs/photoelastic.md``.
"""

from .centers import read_centers
from .channels import CHANNELS, select_channel
from .detect import (
    DEFAULT_DETECT_BLUR,
    DEFAULT_EDGE_THRESHOLD,
    DEFAULT_SENSITIVITY,
    DiskMatch,
    detect_disks,
    match_disks,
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
from .gradient import DEFAULT_INTERIOR, DEFAULT_SMOOTH, disk_means, gradient_squared
from .pipeline import PhotoOptions, photo_proxy
from .proxy import DEFAULT_CONTACT_TOLERANCE, PROXIES, PhotoForceImage, photo_force_image
from .read import PHOTO_FORMATS, image_format, image_header, read_image

__all__ = [
    # read
    "PHOTO_FORMATS",
    "image_format",
    "image_header",
    "read_image",
    # channels
    "CHANNELS",
    "select_channel",
    # gradient
    "DEFAULT_INTERIOR",
    "DEFAULT_SMOOTH",
    "disk_means",
    "gradient_squared",
    # g2
    "DEFAULT_G2_BLUR",
    "DEFAULT_G2_CLIP",
    "FIELDS",
    "RIM_BLUR_REACH",
    "averaging_radii",
    "clip_unloaded",
    "disk_g2",
    "disk_interior_mask",
    "photo_field",
    # detect
    "DEFAULT_DETECT_BLUR",
    "DEFAULT_EDGE_THRESHOLD",
    "DEFAULT_SENSITIVITY",
    "DiskMatch",
    "detect_disks",
    "match_disks",
    # centers
    "read_centers",
    # proxy
    "DEFAULT_CONTACT_TOLERANCE",
    "PROXIES",
    "PhotoForceImage",
    "photo_force_image",
    # pipeline
    "PhotoOptions",
    "photo_proxy",
]
