"""The photo options shared by ``forcetopo analyze`` and ``forcetopo compare``: channel, disks
(a centres CSV, or found in the photo by ``find_disks`` or the older Hough transform) and the
per-disk G² proxy (``docs/photoelastic.md``); the
disk flags also serve ``forcetopo solve`` and ``forcetopo render``.

Defaults and choices come from :mod:`forcetopo.defaults`; the values are checked by
:class:`forcetopo.photo.PhotoOptions`, whose messages name its fields, shown here as flags
(:func:`forcetopo.errors.flags_in_messages`: ``g2_clip=`` is ``--g2-clip``)."""

from __future__ import annotations

from .. import defaults
from ..errors import flags_in_messages


def add_photo_disk_flags(p) -> None:
    """Declare ``--channel``, ``--centers``, ``--centers-index-base``, ``--detector``,
    ``--radius-range``, ``--sensitivity``, ``--detect-channel``, ``--contact-tolerance``,
    ``--statistic``, ``--field``, ``--g2-blur`` and ``--g2-clip`` on parser ``p``."""
    add_channel_flag(p)
    add_centers_flags(p, centers_note="; '{stem}' is replaced by each photo's file name "
                                       "without extension; without it the disks are found "
                                       "in the photo (--detector)")
    p.add_argument("--detector", choices=("find", "hough"), default="find",
                   help="without --centers: find the disks as forcetopo detect does "
                        "(find, default: radii at the disk's edge, the range estimated "
                        "unless --radius-range, a warning when disks were missed) or with "
                        "the older Hough transform (hough: --radius-range needed)")
    p.add_argument("--radius-range", metavar="MIN:MAX",
                   help="radii the detector searches [pixels] (default: estimated from the "
                        "photo; --detector hough needs it); analyze --mode g2 or intensity "
                        "finds disks only when it is given")
    p.add_argument("--sensitivity", type=float, default=defaults.SENSITIVITY, metavar="S",
                   help="detector sensitivity in (0, 1); higher finds more disks "
                        "(default: %(default)s)")
    p.add_argument("--detect-channel", choices=defaults.CHANNELS, metavar="CHANNEL",
                   help="channel for disk detection, where the disks stand out from the "
                        "background (default: --channel; PeGS photos: red)")
    p.add_argument("--contact-tolerance", type=float, default=defaults.CONTACT_TOLERANCE,
                   metavar="T",
                   help="g2-disks: disks closer than this fraction of the mean radius touch "
                        "(default: %(default)s)")
    p.add_argument("--statistic", choices=defaults.STATISTICS, default=defaults.STATISTIC,
                   help="g2-disks: per-disk mean (G^2 per unit area) or sum of G^2 "
                        "(default: %(default)s)")
    p.add_argument("--field", choices=defaults.FIELDS, default=defaults.FIELD,
                   help="g2-disks: dark field (black background, fringes bright), light "
                        "field (bright background, fringes dark), or auto: light if the "
                        "background around the disks is brighter than the disks "
                        "(default: %(default)s)")
    p.add_argument("--g2-blur", type=float, default=defaults.G2_BLUR, metavar="SIGMA",
                   help="g2-disks: Gaussian blur of the photo before the gradient [pixels]; "
                        "0 for none (default: %(default)s)")
    p.add_argument("--g2-clip", type=float, default=defaults.G2_CLIP, metavar="Q",
                   help="g2-disks: clip the intensity at this quantile of the disk "
                        "interiors, on the unloaded side (light field from above, dark "
                        "field from below); 1 for no clipping (default: %(default)s)")


def add_channel_flag(p) -> None:
    """Declare ``--channel``, the photo's photoelastic channel, on parser ``p``."""
    p.add_argument("--channel", choices=defaults.CHANNELS, default=defaults.CHANNEL,
                   help="photo channel carrying the photoelastic signal (default: %(default)s)")


def add_out_dir_flag(p, default: str) -> None:
    """Declare ``--out DIR`` (default ``default``) on parser ``p``."""
    p.add_argument("--out", default=default, metavar="DIR",
                   help="output directory (created if needed; default: %(default)s)")


def add_index_base_flag(p, note: str = "") -> None:
    """Declare ``--centers-index-base`` on parser or group ``p`` (``note`` ends its help)."""
    p.add_argument("--centers-index-base", type=int, choices=(0, 1),
                   default=defaults.CENTERS_INDEX_BASE,
                   help="1 if the first pixel's centre is (1, 1) as in MATLAB/PeGS files "
                        "(default), 0 if it is (0, 0)" + note)


def add_centers_flags(p, *, centers_note: str = "", index_base_note: str = "") -> None:
    """Declare ``--centers`` and ``--centers-index-base`` on parser ``p`` (each note ends
    that flag's help)."""
    p.add_argument("--centers", metavar="CSV",
                   help="disks as CSV x,y,r [pixels] (x = column, y = row)" + centers_note)
    add_index_base_flag(p, index_base_note)


def add_max_pixels_flag(p, help: str) -> None:
    """Declare ``--max-pixels`` on parser ``p`` (``help`` ends with the default)."""
    p.add_argument("--max-pixels", type=float, default=float(defaults.MAX_PIXELS), metavar="N",
                   help=help)


def parse_radius_range(spec: str) -> tuple[float, float]:
    """``--radius-range MIN:MAX`` [pixels] as two floats; an InputError naming the fix."""
    from ..grids import parse_range

    return parse_range(spec, name="--radius-range", unit="pixels", example="45:80",
                       positive=True)


def photo_options(args, **fixed):
    """The :class:`forcetopo.photo.PhotoOptions` of the flags :func:`add_photo_disk_flags`
    declares (and ``--max-pixels``, ``--mode`` and ``--normalize`` where the command has
    them), with ``fixed`` fields; an InputError in flags for a bad value, for both
    ``--centers`` and ``--radius-range``, or for ``--detector hough`` without
    ``--radius-range`` in ``g2-disks`` mode."""
    import dataclasses

    from ..photo import PhotoOptions

    given = vars(args)
    with flags_in_messages(given):
        radius_range = (parse_radius_range(args.radius_range) if args.radius_range
                        else None)
        fields = {f.name: given[f.name] for f in dataclasses.fields(PhotoOptions)
                  if f.name in given}
        fields.update(radius_range=radius_range, centers=args.centers or None)
        fields.update(fixed)
        options = PhotoOptions(**fields)
    if (getattr(args, "detector", "find") == "hough" and options.mode == "g2-disks"
            and options.centers is None and radius_range is None):
        from ..errors import InputError

        raise InputError("--detector hough needs --radius-range MIN:MAX [pixels]; or drop "
                         "--detector (the default finds the disks and estimates the range)")
    return options


def file_error(path: str, exc: BaseException, flags) -> str:
    """``FILE: reason`` on one line, in flags, whether or not the message names the file."""
    from ..errors import flag_message

    text = flag_message(" ".join(str(exc).split()), flags)
    for named in (f"{path}: ", f"{path!r} ", f"'{path}' "):
        if text.startswith(named):
            return f"{path}: {text[len(named):]}"
    return text if path in text else f"{path}: {text}"


def check_out_dir(out: str) -> None:
    """Check ``--out`` before any work: an InputError (exit code 2) if it is, or lies in,
    something that is not a directory; an :class:`OSError` naming the directory (exit code 1,
    ``forcetopo.cli``'s I/O boundary) if it cannot be created or written (a read-only
    filesystem, no permission)."""
    import errno
    import os

    from ..errors import InputError

    if os.path.exists(out) and not os.path.isdir(out):
        raise InputError(f"--out {out!r} exists and is not a directory")
    existing = os.path.abspath(out)
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise InputError(f"--out {out!r}: cannot create or write files in {existing!r}; "
                         "choose a writable directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        code = errno.EACCES
        try:
            if os.statvfs(existing).f_flag & os.ST_RDONLY:
                code = errno.EROFS
        except (OSError, AttributeError):
            pass
        raise OSError(code, os.strerror(code), existing)


def write_as_set(out: str, command: str, write, *, debug: bool = False) -> list:
    """Write a command's results into ``--out`` as one set
    (:func:`forcetopo._atomic.staged_outputs`: all of this run's files or, on a failure, all
    the old ones): ``write(directory)`` writes them into the staging directory and returns
    their paths. Returns the paths where they landed; an :class:`OSError` is raised naming the
    file (:func:`out_write_error`; ``debug``: as it came)."""
    from .._atomic import staged_outputs

    try:
        with staged_outputs(out, command) as stage:
            written = write(stage.path)
    except OSError as exc:
        if debug:
            raise
        raise out_write_error(out, exc) from None
    return [stage.final(path) for path in written]


def out_write_error(out: str, exc: OSError) -> OSError:
    """The error to raise for results that could not be written into ``--out``: ``exc``
    naming the file that failed (``--out`` itself if ``exc`` names none), for
    ``forcetopo.cli``'s I/O boundary (one ``Error:`` line, exit code 1)."""
    from .._atomic import named

    return named(exc, exc.filename if exc.filename else out)
