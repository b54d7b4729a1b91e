"""How many pixels do interstitial pores cover in force images? (basis of DEFAULT_MIN_HOLE_AREA)

Paints, with :func:`forcetopo.raster.force_image`, clusters of mutually touching disks at
random sub-pixel offsets and orientations, radii uniform in [0.45, 0.55] d_ave (rp = 0.2, as
in the paper) and all disks with the same force, and reports the areas [pixels] of the holes
of ``image > 0``:

* ``triangle``: three mutually touching disks (the pore between them, inscribed radius
  ~0.08 d_ave, area ~0.04 d_ave**2 for equal disks);
* ``triangle-overlap``: the same with the disks pushed 2 % of a diameter closer;
* ``square``: four disks on a square, each touching two (area ~0.21 d_ave**2);
* ``rhombus60``: four disks on a rhombus with a 60-degree angle whose short-diagonal disks
  just fail to touch (gap 0.05 d_ave): two triangle pores merged into one.

Usage::

    python benchmarks/homology_pores.py [--resolutions 6 8 10 12 15 20] [--trials 400]
"""

from __future__ import annotations

import argparse

import numpy as np
from scipy import ndimage

from forcetopo.raster import force_image


def _hole_areas(binary):
    padded = np.pad(binary, 1, constant_values=False)
    labels, n = ndimage.label(~padded)  # 4-connected background
    outside = labels[0, 0]
    areas = np.bincount(labels.ravel(), minlength=n + 1)
    return [int(areas[k]) for k in range(1, n + 1) if k != outside]


def _touching_third(p1, r1, p2, r2, r3, side):
    """Centre of a disk of radius r3 touching the disks (p1, r1) and (p2, r2)."""
    a = r1 + r3
    b = r2 + r3
    d = np.linalg.norm(p2 - p1)
    x = (a * a - b * b + d * d) / (2 * d)
    y = np.sqrt(max(a * a - x * x, 0.0))
    e = (p2 - p1) / d
    n = np.array([-e[1], e[0]])
    return p1 + x * e + side * y * n


def cluster(kind, rng):
    """Centres [d_ave] and radii [d_ave] of one cluster."""
    r = rng.uniform(0.45, 0.55, size=4)
    # "touching" disks are put 1e-6 d_ave closer so that rounding never loses a contact
    squeeze = 0.98 if kind == "triangle-overlap" else 1.0 - 1e-6
    p1 = np.zeros(2)
    if kind in ("triangle", "triangle-overlap"):
        p2 = np.array([(r[0] + r[1]) * squeeze, 0.0])
        p3 = _touching_third(p1, r[0] * squeeze, p2, r[1] * squeeze, r[2] * squeeze, 1)
        pos, rad = np.array([p1, p2, p3]), r[:3]
    elif kind == "square":
        rad = np.full(4, r[0])
        s = 2 * r[0] * squeeze
        pos = np.array([[0, 0], [s, 0], [s, s], [0, s]], dtype=float)
    elif kind == "rhombus60":
        rad = np.full(4, r[0])
        s = 2 * r[0] * squeeze
        # short diagonal 2 r + gap, long diagonal from the side length s
        short = s + 0.05
        long = 2 * np.sqrt(s * s - (short / 2) ** 2)
        pos = np.array([[0, 0], [long / 2, short / 2], [long, 0], [long / 2, -short / 2]])
    else:
        raise ValueError(kind)
    angle = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    pos = pos @ rot.T + rng.uniform(0, 1, size=2)
    return pos, rad


def pore_areas(kind, resolution, trials, rng):
    """Largest hole area [pixels] per trial (0 if the pore vanished)."""
    out = []
    for _ in range(trials):
        pos, rad = cluster(kind, rng)
        fi = force_image(pos, rad, np.ones(len(rad)), resolution=resolution)
        areas = _hole_areas(fi.image > 0)
        out.append(max(areas) if areas else 0)
    return np.array(out)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=float, nargs="+",
                        default=[6, 8, 10, 12, 15, 20])
    parser.add_argument("--trials", type=int, default=400)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print("pore areas [pixels] of image > 0 (min / median / max over trials; "
          "'open' = share of trials where the pore is a hole at all)")
    for res in args.resolutions:
        print(f"\nresolution {res:g} pixels per d_ave")
        for kind in ("triangle", "triangle-overlap", "rhombus60", "square"):
            a = pore_areas(kind, res, args.trials, rng)
            holes = a[a > 0]
            rng_txt = (f"{holes.min():3d} / {np.median(holes):5.1f} / {holes.max():3d}"
                       if holes.size else "  - /     - /   -")
            print(f"  {kind:17s} open {holes.size / a.size:5.1%}   {rng_txt}")


if __name__ == "__main__":
    main()
