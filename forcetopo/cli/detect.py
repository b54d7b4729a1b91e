"""``forcetopo detect``: the disks of a photo, found from the photo alone.

A thin shell over :func:`forcetopo.photo.find_disks`, with ``--force-channel``
:func:`forcetopo.photo.find_walls` and :func:`forcetopo.photo.photo_contacts`, and
:func:`forcetopo.photo.overlay.packing_overlay`. Writes into ``--out``, as one set (all or,
on a failure, none): ``centers.csv`` (``x,y,r`` [pixels], x = column, y = row,
``--centers-index-base``, r at the
disk's edge: what ``--centers`` of ``analyze``, ``solve`` and ``compare`` reads),
``overlay.png`` (the photo with the disks, and the walls and contacts when found, drawn),
``contacts.csv`` (with ``--force-channel``: ``i,j,angle``, what ``solve --contacts`` reads)
and ``detect.json`` (parameters, provenance, counts). See ``docs/detect.md``.
"""

from __future__ import annotations

import sys

from .. import defaults
from ._parser import command
from ._photo_flags import (
    add_index_base_flag,
    add_max_pixels_flag,
    check_out_dir,
    out_write_error,
    parse_radius_range,
)


#: ``forcetopo detect --help``: the one-line summary, the description and the example.
HELP = "find the disks of a photo; write centers.csv, overlay.png, detect.json"
DESCRIPTION = (
    "Find the disks of a photo: candidates from the Hough transform and the "
    "foreground's distance transform, each measured at its outer edge (a circle "
    "fitted to edge points along rays), overlaps suppressed. Writes centers.csv "
    "(x,y,r [pixels], as --centers reads it), overlay.png and detect.json; with "
    "--force-channel also the walls and contacts (contacts.csv)."
)
EPILOG = "Example: forcetopo detect Step09-0001.jpg --channel red --out disks/"


def _declare(p) -> None:
    """The options of ``forcetopo detect``."""
    p.add_argument("photo", metavar="PHOTO", help="photo (PNG, JPEG or TIFF)")
    p.add_argument("--out", "-o", metavar="DIR", required=True,
                   help="output directory (created if needed)")
    p.add_argument("--channel", choices=defaults.CHANNELS, default=defaults.DETECT_CHANNEL,
                   help="channel in which the disks stand out from the background (PeGS "
                        "photos: red) (default: %(default)s)")
    p.add_argument("--radius-range", metavar="MIN:MAX",
                   help="radii searched [pixels] (default: estimated from the photo)")
    p.add_argument("--sensitivity", type=float, default=defaults.DETECT_SENSITIVITY,
                   metavar="S",
                   help="in (0, 1): higher accepts disks less of whose edge is seen "
                        "(default: %(default)s)")
    p.add_argument("--polarity", choices=defaults.DETECT_POLARITIES,
                   default=defaults.DETECT_POLARITY,
                   help="disks brighter than the background (bright), darker (dark: light "
                        "field), or auto: both tried (default: %(default)s)")
    p.add_argument("--force-channel", choices=defaults.CHANNELS, metavar="CHANNEL",
                   help="also find the walls and the contacts in this photoelastic channel "
                        "(PeGS photos: green), draw them and write contacts.csv (i,j,angle, "
                        "as solve --contacts reads it)")
    p.add_argument("--walls", default=defaults.SOLVE_WALLS, metavar="auto|none|SPEC",
                   help="with --force-channel: the container's walls, found (auto), none, or "
                        "in pixels as top=R,bottom=R,left=C,right=C or r0,c0,r1,c1;... "
                        "(default: %(default)s)")
    add_index_base_flag(p, " (for x, y in centers.csv)")
    p.add_argument("--labels", action="store_true", help="number the disks in overlay.png")
    add_max_pixels_flag(p, "refuse photos larger than this many pixels (default: %(default).0f)")
    p.add_argument("--quiet", "-q", action="store_true", help="no summary")


add_parser = command("detect", _declare, help=HELP, description=DESCRIPTION,
                     epilog=EPILOG)


def _centers_csv(centers, radii, index_base: int) -> str:
    rows = ["x,y,r"]
    for (row, col), r in zip(centers, radii):
        rows.append(f"{col + index_base:.3f},{row + index_base:.3f},{r:.3f}")
    return "\n".join(rows) + "\n"


def _contacts_csv(contacts) -> str:
    rows = ["i,j,angle"]
    rows += [f"{i},{j},{a:.6f}" for i, j, a in zip(contacts.i, contacts.j, contacts.angle)]
    return "\n".join(rows) + "\n"


def run(args) -> int:
    """Run ``forcetopo detect``: read, :func:`find_disks`, write, print."""
    import datetime
    import hashlib
    import json
    import os
    import time

    import numpy as np

    from .. import __version__
    from .._atomic import write_text_atomically
    from ..errors import InputError, flags_in_messages
    from ..photo import read_image, select_channel
    from ..photo.disk_detection import find_disks
    from ..photo.overlay import packing_overlay, write_overlay_png

    with flags_in_messages(vars(args)):
        radius_range = parse_radius_range(args.radius_range) if args.radius_range else None
        if not (0 < args.sensitivity < 1):
            raise InputError(f"--sensitivity must be in (0, 1), got {args.sensitivity}")
        if args.force_channel:
            from ..photo.solve.from_photo import check_walls

            check_walls(args.walls)
    if not os.path.exists(args.photo):
        raise InputError(f"{args.photo}: no such photo")
    check_out_dir(args.out)
    photo = read_image(args.photo, max_pixels=int(args.max_pixels))
    image = select_channel(photo, args.channel)
    cpu = time.process_time()
    with flags_in_messages(vars(args)):
        found = find_disks(image, radius_range, sensitivity=args.sensitivity,
                           polarity=args.polarity)
    cpu = time.process_time() - cpu
    if found.n == 0:
        raise InputError(f"{args.photo}: no disks found in the {args.channel} channel; "
                         "try another --channel, a --radius-range MIN:MAX [pixels] or a "
                         "higher --sensitivity")
    with open(args.photo, "rb") as f:
        digest = hashlib.sha256(f.read()).hexdigest()
    record = {
        "command": "detect",
        "forcetopo": __version__,
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "photo": {"path": os.path.abspath(args.photo), "sha256": digest,
                  "shape": list(photo.shape)},
        "parameters": {"channel": args.channel,
                       "radius_range": list(radius_range) if radius_range else None,
                       "sensitivity": args.sensitivity, "polarity": args.polarity,
                       "centers_index_base": args.centers_index_base},
        "result": {"disks": found.n,
                   "radius_range_searched": list(found.radius_range),
                   "radius_range_estimated": radius_range is None,
                   "polarity": found.polarity, "threshold": found.threshold,
                   "radius_median": float(np.median(found.radii)),
                   "radius_min": float(found.radii.min()),
                   "radius_max": float(found.radii.max()),
                   "score_median": float(np.median(found.scores)),
                   "candidates": found.candidates,
                   "missed_regions": found.missed_regions,
                   "warning": found.warning,
                   "cpu_seconds": round(cpu, 3)},
    }
    contacts, walls = None, []
    if args.force_channel:
        from ..photo.solve.photo_contacts import EvidenceMap, photo_contacts
        from ..photo.solve.from_photo import photo_walls

        force = select_channel(photo, args.force_channel)
        emap = EvidenceMap(force, found.centers, found.radii)  # for walls and contacts
        with flags_in_messages(vars(args)):
            walls = photo_walls(args.walls, force, found.centers, found.radii,
                                evidence_map=emap)
        contacts = photo_contacts(force, found.centers, found.radii, walls=walls,
                                  evidence_map=emap)
        record["parameters"].update(force_channel=args.force_channel, walls=args.walls)
        record["result"].update(
            contacts=int((contacts.j >= 0).sum()), wall_contacts=int((contacts.j < 0).sum()),
            walls=[w.as_dict() for w in walls])
    overlay = packing_overlay(photo, found.centers, found.radii, contacts=contacts,
                              walls=walls, labels=args.labels)
    from .._atomic import staged_outputs

    try:  # the files land as a set: all of this run's or, on a failure, all the old ones
        with staged_outputs(args.out, "detect") as stage:
            out = stage.path
            write_text_atomically(os.path.join(out, "centers.csv"),
                                  _centers_csv(found.centers, found.radii,
                                               args.centers_index_base))
            write_overlay_png(os.path.join(out, "overlay.png"), overlay)
            if contacts is not None:
                write_text_atomically(os.path.join(out, "contacts.csv"),
                                      _contacts_csv(contacts))
            write_text_atomically(os.path.join(out, "detect.json"),
                                  json.dumps(record, indent=2) + "\n")
    except OSError as exc:
        raise out_write_error(args.out, exc) from None
    if found.warning:
        print(f"Warning: {found.warning}", file=sys.stderr)
    if not args.quiet:
        print(f"{found.n} disks (radius {found.radii.min():.1f}-{found.radii.max():.1f} px, "
              f"median {np.median(found.radii):.1f}; disks {'brighter' if found.polarity == 'bright' else 'darker'} than the background) "
              f"in {cpu:.1f} s; results in {args.out}", file=sys.stderr)
        if contacts is not None:
            print(f"{len(walls)} wall(s), {int((contacts.j >= 0).sum())} contacts and "
                  f"{int((contacts.j < 0).sum())} wall contacts in the {args.force_channel} "
                  "channel", file=sys.stderr)
    return 0
