"""Disk detection (``forcetopo.photo.find_disks``): recall, precision and radius errors on
every case with a known or reference answer, and CPU time.

Cases:

- ``synthetic``: dense polydisperse packings (r 13-17 px, area fraction about 0.7) drawn
  4x supersampled, blurred (1 px) and noisy (sd 0.02): evenly lit disks, light field with a
  dark rim, a bright rim, and a dark refraction rim against touching neighbours;
- ``step09``, ``pegs``: the red channel of PeGS2's Step09-0001 and of the PEGS copy (cropped by
  20 rows) against PeGS2's 29 centres;
- ``hopper``: the red channel of PeGS2's test.jpg against its 188 centres;
- ``render``: a ``forcetopo render`` of the last snapshot of a simulated dense packing
  (``data/reproduction/machine/systems/poly-static``), 40 px per mean diameter, with a camera
  offset 0.3 and a black background (unloaded material brighter than the background: the
  detection image of a two-channel setup), blur 1, noise 0.03; a 600 x 600 window, disks
  wholly inside it, against the render's own ``disks.csv``;
- ``family``: the same for :data:`FAMILY` (other systems, densities, blur 0-1.5, noise 0.03
  and 0.05, dark and light field, 30 and 40 px per diameter);
- ``unseen``: the same for :data:`UNSEEN` (renders not looked at while the rules were made);
- ``new``: the same for :data:`NEW` (render families made after the rules: other densities,
  25-60 px per diameter, blur 0-2, noise 0.02-0.08, two fringes at a disk's centre);
- ``more``: the same for :data:`MORE` (made after the rim-step placement: 26-35 px per
  diameter, blur 1.5-2);
- ``dim``, ``large``: the same for :data:`DIM` (dim unloaded disks among loaded ones) and
  :data:`LARGE` (disks of 100-110 px radius, each shaded towards one side), made after
  the rim-step second pass.

A found disk matches a reference one within 0.2 r (one to one). Radius error = found - reference
[px]. Run with ``OMP_NUM_THREADS=1``; CPU seconds by ``time.process_time``.

    python benchmarks/detect.py [CASE ...]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "photoelastic"
sys.path.insert(0, str(ROOT / "tests"))


def _report(name, found, centers, radii, seconds, precision=None, n_found=None):
    from forcetopo.photo import match_disks

    m = match_disks(found.centers, centers, radii, tolerance=0.2)
    err = found.radii[m.pairs[:, 0]] - radii[m.pairs[:, 1]]
    precision = m.precision if precision is None else precision
    n_found = found.n if n_found is None else n_found
    med = np.median(err) if err.size else float("nan")
    p90 = np.percentile(np.abs(err), 90) if err.size else float("nan")
    warn = "warning" if found.warning else "-"
    print(f"{name:<32} {len(radii):>5} {n_found:>6} {m.recall:>7.3f} {precision:>9.3f} "
          f"{med:>+9.2f} {np.median(np.abs(err)) if err.size else float('nan'):>8.2f} "
          f"{p90:>8.2f} {found.radius_range[0]:>6.1f}-{found.radius_range[1]:<6.1f} "
          f"{seconds:>7.1f} {warn}", flush=True)


def _run(name, image, centers, radii, **kw):
    from forcetopo.photo import find_disks

    t = time.process_time()
    found = find_disks(image, **kw)
    _report(name, found, centers, radii, time.process_time() - t)
    return found


def case_synthetic():
    from test_photo_detect import _draw, _packing

    looks = {
        "even": dict(background=0.1, rim=0.7, interior=0.7),
        "light-field dark rim": dict(background=0.9, rim=0.15, interior=0.5),
        "bright rim": dict(background=0.1, rim=0.75, interior=0.55),
        "dark rim, touching": dict(background=0.35, rim=0.08, interior=0.8),
    }
    for name, look in looks.items():
        for seed in (10, 11):
            rng = np.random.default_rng(seed)
            centers, radii = _packing(rng, (360, 420), 34.0)
            image = _draw((360, 420), centers, radii, rng, **look)
            _run(f"syn {name[:12]} s{seed}", image, centers, radii)


def _pegs(path, row_shift):
    from forcetopo.photo import read_centers, read_image, select_channel

    red = select_channel(read_image(path), "red")
    centers, radii = read_centers(DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt")
    centers[:, 0] += row_shift
    return red, centers, radii


def case_step09():
    _run("step09 red", *_pegs(DATA / "PeGS2" / "images" / "Step09-0001.jpg", 0.0))


def case_pegs():
    _run("PEGS step09 red", *_pegs(DATA / "PEGS" / "Step09-0001.jpg", -20.0))


def case_hopper():
    from forcetopo.photo import read_centers, read_image, select_channel

    red = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
    centers, radii = read_centers(DATA / "PeGS2" / "particles" / "test_centers.txt")
    _run("hopper test.jpg red", red, centers, radii)
    _run("hopper, range 110:155", red, centers, radii, radius_range=(110, 155))


def _render_case(name, system="poly-static", snapshot=-1, *, blur=1.0, noise=0.03,
                 field="dark", px=40, seed=0, order=1.0, offset=0.3, window=600, upscale=1,
                 shade=0.0):
    """A window of a detection render of a simulated packing, found and scored.

    ``offset``: the unloaded material's level in a dark field (``--offset``, gain ``1 -
    offset``). ``upscale``: the window enlarged so many times (``cv2.INTER_CUBIC``; the
    render's blur grows with it), then, with ``shade`` > 0, each true disk darkened
    towards one side (a direction drawn per disk; by the factor ``1 - shade`` at its far
    rim, linearly from its centre) as uneven lighting shades a photo's disks, and noise
    ``noise`` added again on the enlarged image."""
    from forcetopo.photo import find_disks, match_disks, read_centers, read_image, select_channel

    run = ROOT / "data" / "reproduction" / "machine" / "systems" / system / "snapshots.h5"
    # dark field: unloaded material 0.3 on a black background, fringes brighter; light
    # field: a bright background, unloaded material 0.7, fringes darker (to 0)
    look = (["--offset", str(offset), "--gain", str(1.0 - offset), "--background", "0"]
            if field == "dark" else
            ["--field", "light", "--offset", "0", "--gain", "0.7", "--background", "1"])
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "forcetopo", "render", f"{run}:{snapshot}",
                        "--px-per-diameter", str(px), *look, "--blur", str(blur),
                        "--noise", str(noise), "--seed", str(seed),
                        "--mean-order", str(order), "--quiet",
                        "--out", tmp], check=True, capture_output=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)})
        png = next(Path(tmp).glob("*.png"))
        image = select_channel(read_image(png), "luminance")
        centers, radii = read_centers(next(Path(tmp).glob("*.disks.csv")))
    r0, c0, size = 300, 300, window
    window = image[r0:r0 + size, c0:c0 + size]
    centers = centers - [r0, c0]
    if upscale > 1:
        import cv2

        window = cv2.resize(window.astype(np.float32), None, fx=upscale, fy=upscale,
                            interpolation=cv2.INTER_CUBIC).astype(np.float64)
        centers, radii, size = (centers + 0.5) * upscale - 0.5, radii * upscale, size * upscale
        rng = np.random.default_rng(seed)
        if shade > 0:
            rows, cols = np.mgrid[0:size, 0:size]
            for (y, x), r in zip(centers, radii):
                a = rng.uniform(0.0, 2.0 * np.pi)
                lo_r, hi_r = max(int(y - r), 0), min(int(y + r) + 1, size)
                lo_c, hi_c = max(int(x - r), 0), min(int(x + r) + 1, size)
                if lo_r >= hi_r or lo_c >= hi_c:
                    continue
                dy, dx = rows[lo_r:hi_r, lo_c:hi_c] - y, cols[lo_r:hi_r, lo_c:hi_c] - x
                inside = dy * dy + dx * dx <= r * r
                along = np.clip((dy * np.sin(a) + dx * np.cos(a)) / r, 0.0, 1.0)
                part = window[lo_r:hi_r, lo_c:hi_c]
                part[inside] *= 1.0 - shade * along[inside]
        window = np.clip(window + rng.normal(0.0, noise, window.shape), 0.0, 1.0)

    def inside(c, r):
        return np.all((c - r[:, None] >= 0) & (c + r[:, None] <= size - 1), axis=1)

    keep = inside(centers, radii)
    t = time.process_time()
    found = find_disks(window)
    seconds = time.process_time() - t
    # recall: the true disks wholly inside the window; precision: the found disks wholly
    # inside it, against every true disk (a disk the window cuts is not spurious)
    k = inside(found.centers, found.radii)
    precision = match_disks(found.centers[k], centers, radii, tolerance=0.2).precision
    _report(name, found, centers[keep], radii[keep], seconds, precision, int(k.sum()))
    return found


def case_render():
    _render_case("render poly-static")


#: The render families: four simulated systems, two densities (snapshots 2 and 3 of the
#: machine runs: rho 0.85, 0.90) and the last snapshot, blur 0-1.5 px, noise, dark and
#: light field, 30 and 40 px per mean diameter.
FAMILY = [
    ("poly-static", -1, 1.5, 0.03, "dark", 40),
    ("poly-static", -1, 0.0, 0.03, "dark", 40),
    ("poly-static", 2, 1.0, 0.05, "light", 40),
    ("mono-kinetic", 3, 1.5, 0.03, "dark", 40),
    ("mono-kinetic", 2, 0.7, 0.05, "light", 40),
    ("poly-kinetic", 3, 1.5, 0.05, "light", 40),
    ("poly-kinetic", 2, 1.0, 0.03, "dark", 30),
    ("mono-static", 3, 0.5, 0.03, "dark", 40),
    ("mono-static", -1, 1.5, 0.05, "dark", 30),
]


def _short(system):
    """``poly-st`` for ``poly-static``, ``mono-kin`` for ``mono-kinetic``."""
    return system.replace("-static", "-st").replace("-kinetic", "-kin")


def case_family():
    for system, snap, blur, noise, fld, px in FAMILY:
        _render_case(f"{_short(system)} s{snap} b{blur} {fld[0]}{px}",
                     system, snap, blur=blur, noise=noise, field=fld, px=px)


#: Renders not looked at while the rules were made (other seeds, snapshots and blurs):
#: (system, snapshot, blur, noise, field, px per diameter, render seed).
UNSEEN = [
    ("mono-static", 2, 1.5, 0.05, "dark", 30, 1),
    ("poly-kinetic", -1, 1.2, 0.05, "light", 30, 2),
]


def case_unseen():
    for system, snap, blur, noise, fld, px, seed in UNSEEN:
        _render_case(f"{_short(system)} s{snap} b{blur} {fld[0]}{px} r{seed}",
                     system, snap, blur=blur, noise=noise, field=fld, px=px, seed=seed)


#: Render families made after the rules were (none looked at while any rule was made):
#: other densities (snapshot 0: rho 0.62, 1: the next one), 25-60 px per diameter, blur
#: 0-2, noise 0.02-0.08, both fields, two fringes at a mean disk's centre (``order``):
#: (system, snapshot, blur, noise, field, px per diameter, render seed, mean fringe order).
NEW = [
    ("mono-static", 0, 1.0, 0.03, "dark", 40, 5, 1.0),
    ("poly-static", 1, 2.0, 0.05, "light", 30, 6, 1.0),
    ("mono-kinetic", -1, 1.5, 0.05, "dark", 25, 7, 1.0),
    ("poly-kinetic", 3, 0.0, 0.08, "dark", 60, 8, 1.0),
    ("mono-static", 3, 2.0, 0.03, "light", 50, 9, 2.0),
    ("poly-static", -1, 1.0, 0.05, "dark", 30, 10, 2.0),
    ("mono-kinetic", 1, 0.5, 0.02, "light", 60, 11, 1.0),
    ("poly-kinetic", 2, 1.8, 0.05, "dark", 25, 12, 1.5),
]


def _render_table(table):
    """Each render of ``table`` (rows as :data:`NEW`)."""
    for system, snap, blur, noise, fld, px, seed, order in table:
        _render_case(f"{_short(system)} s{snap} b{blur} {fld[0]}{px} n{noise} o{order}",
                     system, snap, blur=blur, noise=noise, field=fld, px=px, seed=seed,
                     order=order)


def case_new():
    _render_table(NEW)


#: Render families made after the rim-step placement (:func:`_polished`) was, none looked at
#: while it was: small blurred disks (26-35 px per diameter, blur 1.5-2), other seeds,
#: snapshots and fringe orders; the fields of :data:`NEW`.
MORE = [
    ("poly-static", 2, 1.7, 0.04, "dark", 28, 13, 1.2),
    ("mono-kinetic", 3, 2.0, 0.05, "light", 26, 14, 1.0),
    ("poly-kinetic", 1, 1.5, 0.06, "light", 35, 15, 2.0),
]


def case_more():
    _render_table(MORE)


#: Render families made after the rim-step second pass (:mod:`forcetopo.photo._rim_pass`),
#: none looked at while it was made: ``dim``, dark-field renders whose unloaded material
#: lies only 0.08-0.12 above the black background (dim unloaded disks among loaded ones, as
#: a dark-field photo without a camera offset shows them), 30-50 px per diameter;
#: (system, snapshot, blur, noise, px per diameter, render seed, mean fringe order, offset).
DIM = [
    ("poly-static", -1, 1.0, 0.02, 40, 16, 1.5, 0.1),
    ("mono-kinetic", 2, 1.5, 0.03, 30, 17, 1.0, 0.08),
    ("poly-kinetic", 3, 0.7, 0.02, 50, 18, 2.0, 0.12),
]


def case_dim():
    for system, snap, blur, noise, px, seed, order, offset in DIM:
        _render_case(f"dim {_short(system)} s{snap} b{blur} d{px} o{order} f{offset}",
                     system, snap, blur=blur, noise=noise, field="dark", px=px, seed=seed,
                     order=order, offset=offset)


#: ... and ``large``: windows of 40-44 px-per-diameter renders enlarged 5 times (radii
#: about 100-110 px, edges blurred over 5-8 px), each disk shaded towards one side by
#: 35-60 % (dark and light field); (system, snapshot, blur, noise, field, px per diameter,
#: render seed, mean fringe order, shade).
LARGE = [
    ("poly-static", 2, 1.0, 0.02, "dark", 40, 19, 1.0, 0.5),
    ("mono-static", -1, 1.5, 0.02, "dark", 44, 20, 1.5, 0.6),
    ("poly-kinetic", 1, 1.0, 0.03, "light", 40, 21, 1.0, 0.35),
]


def case_large():
    for system, snap, blur, noise, fld, px, seed, order, shade in LARGE:
        _render_case(f"large {_short(system)} s{snap} b{blur} {fld[0]}{px}x5 sh{shade}",
                     system, snap, blur=blur, noise=noise, field=fld, px=px, seed=seed,
                     order=order, window=300, upscale=5, shade=shade)


CASES = {"synthetic": case_synthetic, "step09": case_step09, "pegs": case_pegs,
         "hopper": case_hopper, "render": case_render, "family": case_family,
         "unseen": case_unseen, "new": case_new, "more": case_more, "dim": case_dim,
         "large": case_large}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", metavar="CASE",
                        help=f"any of {', '.join(CASES)} (default: all)")
    args = parser.parse_args()
    unknown = [c for c in args.cases if c not in CASES]
    if unknown:
        parser.error(f"unknown case(s) {', '.join(unknown)}; choose from {', '.join(CASES)}")
    print(f"{'case':<22} {'ref':>5} {'found':>6} {'recall':>7} {'precision':>9} "
          f"{'med dr':>9} {'med|dr|':>8} {'p90|dr|':>8} {'range searched':<13} {'cpu s':>7}")
    for name in args.cases or CASES:
        if name in ("step09", "pegs", "hopper") and not DATA.exists():
            print(f"{name}: skipped (no {DATA})")
            continue
        CASES[name]()


if __name__ == "__main__":
    main()
