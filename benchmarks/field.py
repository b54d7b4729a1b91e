"""``--field auto`` on every photo of the real-photo data and on light- and dark-field renders.

For each photo (``../shared/data/photoelastic`` or ``$FORCETOPO_PHOTO_DATA``; see its README,
never committed) the field is chosen the way ``forcetopo analyze`` and ``compare`` choose it
(``forcetopo.analyze.read_photo``, ``mode="g2-disks"``, ``field="auto"``), twice: on the
reference disks where the data has them, and on the disks ``find_disks`` finds (the default
detector, radius range estimated) in the detection channel. Printed as a Markdown table with
the field expected from the data's README (PeGS: dark; Gsq_Method photos: light; the
``*-Synth.jpg`` images, PeGS renders of the fitted forces: dark).

``--renders`` adds renders of the committed poly-static snapshot at ρ = 0.85 (``forcetopo
render``, N = 1000, 20 px per diameter) in both fields at mean fringe orders 0.5 and 2, blur 0 and
1.5 px, noise 0.05, with their true disks and with the disks ``find_disks`` finds in the
render itself. Run by hand::

    python benchmarks/field.py --no-large      # about 2 minutes of CPU
    python benchmarks/field.py --large-only    # test.jpg, IMG_0765, frame_210: minutes each
    python benchmarks/field.py --no-photos --renders --no-find-renders   # seconds
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))
SNAPSHOTS = HERE.parent / "data" / "reproduction" / "machine" / "systems" / "poly-static" \
    / "snapshots.h5"
LARGE = ("test.jpg", "IMG_0765.jpg", "frame_210.jpg")


def _pegs2_centres(name, shift=0.0):
    from forcetopo.photo import read_centers

    centers, radii = read_centers(DATA / "PeGS2" / "particles" / f"{name}_centers.txt")
    return centers - np.array([shift, 0.0]), radii


def _gsq_centres(folder, stem):
    from scipy.io import loadmat

    particles = loadmat(DATA / "Gsq_Method" / folder / f"{stem}_preprocessing.mat",
                        squeeze_me=True, struct_as_record=False)["particle"]
    return (np.array([[p.y - 1.0, p.x - 1.0] for p in particles]),
            np.array([float(p.r) for p in particles]))


def photos():
    """(label, path, channel, detect channel, reference disks or None, expected field)."""
    g = "Gsq_Method"
    return [
        ("PEGS Step09-0001", DATA / "PEGS" / "Step09-0001.jpg", "green", "red",
         lambda: _pegs2_centres("Step09-0001", shift=20.0), "dark"),
        ("PeGS2 Step09-0001", DATA / "PeGS2" / "images" / "Step09-0001.jpg", "green", "red",
         lambda: _pegs2_centres("Step09-0001"), "dark"),
        ("PeGS2 Step09-0004", DATA / "PeGS2" / "images" / "Step09-0004.jpg", "green", "red",
         lambda: _pegs2_centres("Step09-0004"), "dark"),
        ("PeGS2 test.jpg", DATA / "PeGS2" / "images" / "test.jpg", "red", "red",
         lambda: _pegs2_centres("test"), "dark"),
        ("Gsq fixed_condition", DATA / g / "fixed_condition" / "image.jpg", "luminance",
         "luminance", lambda: _gsq_centres("fixed_condition", "image"), "light"),
        ("Gsq fixed_condition Synth", DATA / g / "fixed_condition" / "image_solved.mat-Synth.jpg",
         "luminance", "luminance", lambda: _gsq_centres("fixed_condition", "image"), "dark"),
        ("Gsq multi-points-compress", DATA / g / "multi-points-compress" / "Image.jpg",
         "luminance", "luminance", lambda: _gsq_centres("multi-points-compress", "Image"),
         "light"),
        ("Gsq multi-points Synth", DATA / g / "multi-points-compress"
         / "Image_solved.mat-Synth.jpg", "luminance", "luminance",
         lambda: _gsq_centres("multi-points-compress", "Image"), "dark"),
        ("Gsq IMG_0765", DATA / g / "static_verification" / "IMG_0765.jpg", "luminance",
         "luminance", lambda: _gsq_centres("static_verification", "IMG_0765"), "light"),
        ("Gsq frame_210", DATA / g / "large_container_static" / "frame_210.jpg", "luminance",
         "luminance", None, "light"),
    ]


def choose(path, channel, detect_channel, disks=None, hough=None):
    """``(field, reason, disks used, warning, cpu seconds)`` as ``analyze --field auto``
    chooses it (``hough``: a radius range for ``--detector hough``)."""
    from forcetopo.analyze import read_photo
    from forcetopo.photo import PhotoOptions

    cpu = time.process_time()
    options = PhotoOptions(mode="g2-disks", channel=channel, field="auto", disks=disks,
                           detect_channel=None if disks is not None else detect_channel,
                           radius_range=hough, max_pixels=10 ** 8)
    read = read_photo(path, options, detector="find" if hough is None else "hough")
    return (read.field, read.field_reason, read.detection.n,
            read.detection.warning, time.process_time() - cpu)


def _row(label, how, expected, result):
    field, reason, n, warning, cpu = result
    ok = "yes" if field == expected else "**no**"
    reason = reason.split("(auto: ", 1)[-1].rstrip(")")
    missed = " (missed disks warned)" if warning else ""
    return (f"| {label} | {how} | {n}{missed} | {expected} | {field} | {ok} | {reason} | "
            f"{cpu:.1f} |")


#: Photos whose ``find_disks`` is slow, also read with ``--detector hough`` in this range.
HOUGH = {"frame_210.jpg": (20, 40), "IMG_0765.jpg": (40, 110), "test.jpg": (110, 155)}


def photo_rows(large: bool, only_large: bool = False, find_large: bool = True):
    for label, path, channel, detect, reference, expected in photos():
        if not path.exists():
            print(f"| {label} | missing: {path} |", flush=True)
            continue
        if (not large and path.name in LARGE) or (only_large and path.name not in LARGE):
            continue
        if reference is not None:
            print(_row(label, f"reference disks, {channel}", expected,
                       choose(path, channel, detect, disks=reference())), flush=True)
        if path.name in HOUGH:
            rr = HOUGH[path.name]
            print(_row(label, f"Hough {rr[0]}:{rr[1]} in {detect}", expected,
                       choose(path, channel, detect, hough=rr)), flush=True)
            if not find_large:
                continue
        try:
            result = choose(path, channel, detect)
        except Exception as exc:  # noqa: BLE001 - a detection failure is a result here
            print(f"| {label} | found in {detect} | – | {expected} | – | – | {exc} | |",
                  flush=True)
            continue
        print(_row(label, f"found in {detect}", expected, result), flush=True)


def render_rows(snapshots=(2,), orders=(0.5, 2.0), blurs=(0.0, 1.5), find=True):
    """Renders of the committed snapshots by ``forcetopo render``'s library function
    (``render_run_file``, the command's defaults but for the options named), in process."""
    from forcetopo import defaults
    from forcetopo.io import iter_snapshots
    from forcetopo.photo import Optics, read_centers
    from forcetopo.photo.render.files import render_run_file

    rhos = [s.rho for s in iter_snapshots(SNAPSHOTS)]
    with tempfile.TemporaryDirectory() as tmp:
        for k in snapshots:
            for field in ("dark", "light"):
                for order in orders:
                    for blur in blurs:
                        out = Path(tmp) / f"s{k}-{field}-{order}-{blur}"
                        cpu = time.process_time()
                        render_run_file(
                            f"{SNAPSHOTS}:{k}", out,
                            lambda m: Optics(fsigma=float(defaults.RENDER_FSIGMA), m_per_px=m,
                                             field=field, blur=blur, noise=0.05),
                            px_per_diameter=20.0, diameter_m=defaults.RENDER_DIAMETER_M,
                            mean_order=order, seed=defaults.SEED, progress=False)
                        cpu = time.process_time() - cpu
                        png = next(out.glob("*.png"))
                        centers, radii = read_centers(next(out.glob("*.disks.csv")))
                        label = (f"render ρ = {rhos[k]:.2f}, {field}, order {order:g}, "
                                 f"blur {blur:g} (render {cpu:.0f} s)")
                        print(_row(label, "true disks", field,
                                   choose(png, "luminance", None, disks=(centers, radii))),
                              flush=True)
                        if not find:
                            continue
                        try:
                            result = choose(png, "luminance", "luminance")
                        except Exception as exc:  # noqa: BLE001
                            print(f"| {label} | found | – | {field} | – | – | {exc} | |")
                            continue
                        print(_row(label, "found in the render", field, result), flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-large", action="store_true",
                        help="skip test.jpg, IMG_0765 and frame_210 (slow detection)")
    parser.add_argument("--large-only", action="store_true",
                        help="only test.jpg, IMG_0765 and frame_210")
    parser.add_argument("--no-photos", action="store_true", help="renders only")
    parser.add_argument("--hough-only", action="store_true",
                        help="the large photos with the Hough detector only")
    parser.add_argument("--no-find-renders", action="store_true",
                        help="renders with their true disks only")
    parser.add_argument("--renders", action="store_true", help="also the renders")
    args = parser.parse_args(argv)
    print("| image | disks | N | expected | chosen | right | evidence | CPU s |")
    print("|---|---|---|---|---|---|---|---|")
    if not args.no_photos:
        photo_rows(not args.no_large, args.large_only, not args.hough_only)
    if args.renders:
        render_rows(find=not args.no_find_renders)


if __name__ == "__main__":
    main()
