"""Force images: paint disk packings (simulated snapshots, and a photo's disks once their
values are known) and export images.

- :mod:`.disks` — paint disk packings (``F/<F>`` per disk) with contact connectivity kept.
- :mod:`.export` — 16-bit PNG / float TIFF with the scale recorded; Fig. 1-like rendering.

Reading photos and their force proxies are in :mod:`forcetopo.photo`; their old names here
(``forcetopo.raster.read_image``, ``disk_g2``, ...) still work but warn
(:class:`DeprecationWarning`): import them from :mod:`forcetopo.photo` or :mod:`forcetopo`.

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


#: Names that moved to :mod:`forcetopo.photo` (still importable from here, with a warning).
_MOVED = {
    "CHANNELS": "forcetopo.photo",
    "DEFAULT_CONTACT_TOLERANCE": "forcetopo.photo",
    "DEFAULT_INTERIOR": "forcetopo.photo",
    "DEFAULT_SMOOTH": "forcetopo.photo",
    "PROXIES": "forcetopo.photo",
    "PhotoForceImage": "forcetopo.photo",
    "disk_g2": "forcetopo.photo",
    "disk_means": "forcetopo.photo",
    "gradient_squared": "forcetopo.photo",
    "image_header": "forcetopo.photo",
    "photo_force_image": "forcetopo.photo",
    "read_image": "forcetopo.photo",
    "select_channel": "forcetopo.photo",
    "DEFAULT_G2_BLUR": "forcetopo.photo",
    "DEFAULT_G2_CLIP": "forcetopo.photo",
    "FIELDS": "forcetopo.photo",
    "RIM_BLUR_REACH": "forcetopo.photo",
    "averaging_radii": "forcetopo.photo",
    "clip_unloaded": "forcetopo.photo",
    "disk_interior_mask": "forcetopo.photo",
    "photo_field": "forcetopo.photo",
    "DEFAULT_DETECT_BLUR": "forcetopo.photo",
    "DEFAULT_EDGE_THRESHOLD": "forcetopo.photo",
    "DEFAULT_SENSITIVITY": "forcetopo.photo",
    "DiskMatch": "forcetopo.photo",
    "detect_disks": "forcetopo.photo",
    "match_disks": "forcetopo.photo",
    "read_centers": "forcetopo.photo",
}


def __getattr__(name: str):
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module 'forcetopo.raster' has no attribute {name!r}")
    import importlib
    import warnings

    warnings.warn(f"forcetopo.raster.{name} moved to {module}.{name}; import it from there "
                  f"(or from forcetopo)", DeprecationWarning, stacklevel=2)
    return getattr(importlib.import_module(module), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MOVED))
