"""Photoelastic photos: read them, pick a channel, find the disks, compute force proxies; the
forward model (stress of loaded disks, fringe intensity, synthetic photos) in :mod:`.render` and
the force solver in :mod:`.solve`.

Measuring photos (this package):

- :mod:`.read` — format from the signature, size from the header, pixels (PNG, JPEG, TIFF).
- :mod:`.channels` — one channel as intensity in ``[0, 1]``.
- :mod:`.gradient` — the squared intensity gradient ``G^2``; means over disks.
- :mod:`.g2` — the per-disk ``G^2`` force proxy (blur, clip at the unloaded level, rim mask),
  light or dark field (``docs/photoelastic.md``).
- :mod:`.centers` — disks from a centres CSV.
- :mod:`.detect` — disks from OpenCV's Hough transform; matching found and reference disks.
- :mod:`.disk_detection` — disks found from the photo, measured at their outer edges
  (``forcetopo detect``).
- :mod:`.overlay` — the photo with disks, contacts and walls drawn on it.
- :mod:`.proxy` — force-proxy images (``intensity``, ``g2``, ``g2-disks``).
- :mod:`.pipeline` — a photo and its options into disks and proxy values (what ``analyze``
  and ``compare`` run).

The forward model (:mod:`.render`):

- :mod:`.render.stress` — the stress of a disk under point contact forces (sum of Flamant
  solutions), ``sigma_1 - sigma_2`` and the polariscope intensity; :mod:`.render.fringe` —
  fringe intensity in monochrome or white light.
- :mod:`.render.scene` — disks [pixels] and contact forces [N] to render; their CSV files.
- :mod:`.render.image` — synthetic photos: optics, camera effects, supersampling.
- :mod:`.render.from_snapshot` — a simulated snapshot as a scene (run lengths to pixels, model
  forces to newtons, signs of the stored tangential magnitudes).
- :mod:`.render.files` — photos written as PNG with provenance, from run files or CSVs.
- :mod:`.render.proxy_calibration` — the ``G^2`` proxy against rendered photos of known forces.

The force solver (:mod:`.solve`):

- :mod:`.solve.walls` — container walls: straight edges found from the disks and the photo, or
  given in pixels.
- :mod:`.solve.photo_contacts` — contacts from the geometry confirmed by the photo, wall contacts.
- :mod:`.solve.disk_fit` — contact forces of one disk fitted to its fringes (balanced by
  construction).
- :mod:`.solve.packing_fit` — contact forces of a whole packing (per-disk fits, then one joint
  fit).
- :mod:`.solve.files` — a solution written as CSV files, a residual image and a run file.
- :mod:`.solve.from_photo` — a photo into contact forces and its result files (what ``solve``
  runs).

Painting the disks once their values are known is :func:`forcetopo.raster.paint_disks`. See
``docs/raster.md``, ``docs/photoelastic.md``, ``docs/render.md`` and ``docs/solve.md``.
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
from .disk_detection import FoundDisks, estimate_radius_range, find_disks
from .g2 import (
    DEFAULT_G2_BLUR,
    DEFAULT_G2_CLIP,
    FIELDS,
    RIM_BLUR_REACH,
    averaging_radii,
    clip_unloaded,
    disk_g2,
    disk_interior_mask,
    field_evidence,
    photo_field,
)
from .gradient import DEFAULT_INTERIOR, DEFAULT_SMOOTH, disk_means, gradient_squared
from .pipeline import PhotoOptions, photo_proxy
from .proxy import DEFAULT_CONTACT_TOLERANCE, PROXIES, PhotoForceImage, photo_force_image
from .solve.photo_contacts import ContactScore, EvidenceMap, match_contacts, photo_contacts
from .overlay import draw_overlay, packing_overlay, write_overlay_png
from .read import PHOTO_FORMATS, image_format, image_header, read_image

from .render.image import MAX_PIXELS, Optics, RenderedPhoto, render_photo
from .render.files import RenderSummary, render_csv_files, render_run_file, write_photo_png
from .render.scene import (
    ContactForces,
    DiskLoads,
    Scene,
    disk_loads,
    read_contacts_csv,
    write_contacts_csv,
    write_disks_csv,
)
from .render.from_snapshot import (
    SnapshotScene,
    auto_force_unit,
    balance_forces,
    disk_imbalance,
    snapshot_scene,
)
from .solve.walls import Wall, find_walls, walls_from_pixels
from .render.stress import (
    DEFAULT_CORE,
    contact_forces,
    disk_stress,
    fringe_intensity,
    hertz_nodes,
    principal_difference,
    stress_basis,
    stress_difference,
)
from .render.fringe import fringe_base, fringe_slope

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
    "field_evidence",
    # detect
    "DEFAULT_DETECT_BLUR",
    "DEFAULT_EDGE_THRESHOLD",
    "DEFAULT_SENSITIVITY",
    "DiskMatch",
    "detect_disks",
    "match_disks",
    "FoundDisks",
    "estimate_radius_range",
    "find_disks",
    # overlay
    "draw_overlay",
    "packing_overlay",
    "write_overlay_png",
    # centers
    "read_centers",
    # proxy
    "DEFAULT_CONTACT_TOLERANCE",
    "PROXIES",
    "PhotoForceImage",
    "photo_force_image",
    # walls and contacts from the photo
    "Wall",
    "find_walls",
    "walls_from_pixels",
    "EvidenceMap",
    "ContactScore",
    "photo_contacts",
    "match_contacts",
    # pipeline
    "PhotoOptions",
    "photo_proxy",
    # forward model: stress
    "DEFAULT_CORE",
    "contact_forces",
    "disk_stress",
    "fringe_intensity",
    "principal_difference",
    "stress_basis",
    "hertz_nodes",
    "fringe_base",
    "fringe_slope",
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
