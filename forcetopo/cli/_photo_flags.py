"""The photo options shared by ``forcetopo analyze`` and ``forcetopo compare``: channel, disks
(a centres CSV or Hough detection) and the per-disk G² proxy (``docs/photoelastic.md``)."""

from __future__ import annotations

import math

CHANNELS = ("luminance", "red", "green", "blue")
FIELDS = ("auto", "dark", "light")
DEFAULT_G2_BLUR = 2.0
DEFAULT_G2_CLIP = 0.5


def add_photo_disk_flags(p) -> None:
    """Declare ``--channel``, ``--centers``, ``--centers-index-base``, ``--radius-range``,
    ``--sensitivity``, ``--detect-channel``, ``--contact-tolerance``, ``--statistic``,
    ``--field``, ``--g2-blur`` and ``--g2-clip`` on parser ``p``."""
    p.add_argument("--channel", choices=CHANNELS, default="luminance",
                   help="photo channel carrying the photoelastic signal (default: %(default)s)")
    p.add_argument("--centers", metavar="CSV",
                   help="disks as CSV x,y,r [pixels] (x = column, y = row); '{stem}' is "
                        "replaced by each photo's file name without extension")
    p.add_argument("--centers-index-base", type=int, choices=(0, 1), default=1,
                   help="1 if the first pixel's centre is (1, 1) as in MATLAB/PeGS files "
                        "(default), 0 if it is (0, 0)")
    p.add_argument("--radius-range", metavar="MIN:MAX",
                   help="detect disks with the Hough transform, radii MIN..MAX pixels "
                        "(needed for g2-disks without --centers)")
    p.add_argument("--sensitivity", type=float, default=0.8, metavar="S",
                   help="Hough sensitivity in (0, 1); higher finds more circles "
                        "(default: %(default)s)")
    p.add_argument("--detect-channel", choices=CHANNELS, metavar="CHANNEL",
                   help="channel for disk detection (default: --channel; PeGS photos: red)")
    p.add_argument("--contact-tolerance", type=float, default=0.15, metavar="T",
                   help="g2-disks: disks closer than this fraction of the mean radius touch "
                        "(default: %(default)s)")
    p.add_argument("--statistic", choices=("mean", "sum"), default="mean",
                   help="g2-disks: per-disk mean (G^2 per unit area) or sum of G^2 "
                        "(default: %(default)s)")
    p.add_argument("--field", choices=FIELDS, default="auto",
                   help="g2-disks: dark field (black background, fringes bright), light "
                        "field (bright background, fringes dark), or auto: light if the "
                        "background around the disks is brighter than the disks "
                        "(default: %(default)s)")
    p.add_argument("--g2-blur", type=float, default=DEFAULT_G2_BLUR, metavar="SIGMA",
                   help="g2-disks: Gaussian blur of the photo before the gradient [pixels]; "
                        "0 for none (default: %(default)s)")
    p.add_argument("--g2-clip", type=float, default=DEFAULT_G2_CLIP, metavar="Q",
                   help="g2-disks: clip the intensity at this quantile of the disk "
                        "interiors, on the unloaded side (light field from above, dark "
                        "field from below); 1 for no clipping (default: %(default)s)")


def parse_radius_range(spec: str) -> tuple[float, float]:
    """``--radius-range MIN:MAX`` [pixels] as two floats; an InputError naming the fix."""
    from ..errors import InputError

    try:
        lo, hi = (float(v) for v in str(spec).split(":"))
    except ValueError:
        raise InputError(f"--radius-range {spec!r} is not valid; use MIN:MAX in pixels, "
                         "e.g. 45:80") from None
    if not (0 < lo <= hi and math.isfinite(hi)):
        raise InputError(f"--radius-range {spec!r}: need 0 < MIN <= MAX [pixels]")
    return lo, hi


def check_photo_disk_flags(args) -> None:
    """InputError for a bad value of the options :func:`add_photo_disk_flags` declares (and
    ``--max-pixels``), or for both ``--centers`` and ``--radius-range``."""
    from ..errors import InputError

    if not (0 < args.sensitivity < 1):
        raise InputError(f"--sensitivity must be in (0, 1), got {args.sensitivity}")
    if not (math.isfinite(args.g2_blur) and args.g2_blur >= 0):
        raise InputError(f"--g2-blur must be >= 0 pixels, got {args.g2_blur}")
    if not (0 < args.g2_clip <= 1):
        raise InputError(f"--g2-clip must be a quantile in (0, 1] (1: no clipping), got "
                         f"{args.g2_clip}")
    if not (math.isfinite(args.contact_tolerance) and args.contact_tolerance >= 0):
        raise InputError(f"--contact-tolerance must be >= 0, got {args.contact_tolerance}")
    if args.centers and args.radius_range:
        raise InputError("give --centers (disks from a CSV) or --radius-range (Hough "
                         "detection), not both")
    if not (args.max_pixels >= 1):
        raise InputError(f"--max-pixels must be >= 1, got {args.max_pixels}")


def check_out_dir(out: str) -> None:
    """InputError unless ``--out`` is, or can be created as, a writable directory."""
    import os

    from ..errors import InputError

    if os.path.exists(out) and not os.path.isdir(out):
        raise InputError(f"--out {out!r} exists and is not a directory")
    existing = os.path.abspath(out)
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing) or not os.access(existing, os.W_OK | os.X_OK):
        raise InputError(f"--out {out!r}: cannot create or write files in {existing!r}; "
                         "choose a writable directory")


def out_write_error(out: str, exc: OSError):
    """The one-line InputError for results that could not be written into ``--out``."""
    from ..errors import InputError

    where = f": {exc.filename}" if exc.filename else ""
    return InputError(f"--out {out!r}: cannot write results ({exc.strerror or exc}{where}); "
                      "choose a writable directory")
