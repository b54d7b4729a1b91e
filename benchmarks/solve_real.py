"""Real photos solved whole (``forcetopo.solve_photo``: contacts and walls from the photo) for
each variant of the stress model: median R² per photo, CPU seconds.

Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``; never committed here)::

    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --widths 0 0.05 0.1 0.15
    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --photos step09-0001 --widths 0 0.1

Photos and optics (``docs/solve.md``): PeGS2 Step09-0001 and -0004 (PeGS2's centres, green,
fσ 140 N/m, 4.375e-5 m/px, dark field), test.jpg (PeGS2's centres, red, the same optics),
Gsq_Method fixed_condition and multi-points-compress (centres of their ``*_preprocessing.mat``,
green, light field, fσ 390.08 N/m, 0.01/66.5 and 0.01/76 m/px); all with ``fit_gain``.
``--widths``: contact half-widths (fraction of the radius, ``SolveOptions.contact_width``);
``--decays``: white-light fading of the fringe contrast (``SolveOptions.fringe_decay``); every
pair is run; ``--background``: also with ``SolveOptions.fit_background`` (a linear background
gradient per disk).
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
sys.path.insert(0, str(HERE.parent))
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))


def _gsq_centers(mat, out):
    from scipy.io import loadmat

    parts = loadmat(mat, squeeze_me=True, struct_as_record=False)["particle"]
    with open(out, "w") as fh:
        fh.write("x,y,r\n")
        for p in parts:
            fh.write(f"{p.x},{p.y},{p.r}\n")
    return out


def photos(tmp):
    pe = DATA / "PeGS2"
    step = dict(channel="green", fsigma=140.0, m_per_px=4.375e-5, field="dark")
    gsq = DATA / "Gsq_Method"
    return {
        "step09-0001": (pe / "images" / "Step09-0001.jpg",
                        dict(step, centers=str(pe / "particles" / "Step09-0001_centers.txt"))),
        "step09-0004": (pe / "images" / "Step09-0004.jpg",
                        dict(step, centers=str(pe / "particles" / "Step09-0004_centers.txt"))),
        "test.jpg": (pe / "images" / "test.jpg",
                     dict(step, channel="red",
                          centers=str(pe / "particles" / "test_centers.txt"))),
        "gsq-fixed": (gsq / "fixed_condition" / "image.jpg",
                      dict(channel="green", fsigma=390.08, m_per_px=0.01 / 66.5, field="light",
                           centers=_gsq_centers(gsq / "fixed_condition" /
                                                "image_preprocessing.mat",
                                                os.path.join(tmp, "fixed.csv")))),
        "gsq-multi": (gsq / "multi-points-compress" / "Image.jpg",
                      dict(channel="green", fsigma=390.08, m_per_px=0.01 / 76, field="light",
                           centers=_gsq_centers(gsq / "multi-points-compress" /
                                                "Image_preprocessing.mat",
                                                os.path.join(tmp, "multi.csv")))),
    }


def wall_totals(sol):
    """Vertical force [N] the top and the bottom walls put on the disks: the boundary contacts
    whose direction is within 0.6 rad of straight up (top, y down) or down (bottom)."""
    c = sol.contacts
    wall = c.j < 0
    a = c.angle[wall]
    fy = -sol.fn[wall] * np.sin(a) + sol.ft[wall] * np.cos(a)
    top = float(np.sum(fy[np.abs(a + np.pi / 2) < 0.6]))
    bottom = float(-np.sum(fy[np.abs(a - np.pi / 2) < 0.6]))
    return top, bottom


def main(argv=None):
    from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photos", nargs="*", default=[])
    parser.add_argument("--widths", type=float, nargs="+", default=[0.0])
    parser.add_argument("--decays", type=float, nargs="+", default=[0.0])
    parser.add_argument("--background", action="store_true")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        table = photos(tmp)
        names = args.photos or list(table)
        print("| photo | contact width | fringe decay | background | median R² | quartiles | "
              "CPU s | top / bottom wall [N] |")
        print("|---|---|---|---|---|---|---|---|")
        for name in names:
            path, kw = table[name]
            if not path.exists():
                print(f"| {name} | skipped: {path} absent | | | | | | |")
                continue
            bgs = (False, True) if args.background else (False,)
            for w, dec, bg in [(w, d, b) for w in args.widths for d in args.decays
                               for b in bgs]:
                c0 = time.process_time()
                sol = solve_photo(str(path), SolveOptions(
                    fit_gain=True, contact_width=w, fringe_decay=dec, fit_background=bg,
                    **kw)).solution
                cpu = time.process_time() - c0
                r2 = sol.r2[np.isfinite(sol.r2)]
                q1, q3 = np.percentile(r2, [25, 75])
                print(f"| {name} | {w:g} | {dec:g} | {'fitted' if bg else '–'} | "
                      f"{np.median(r2):.3f} | {q1:.2f}–{q3:.2f} | "
                      f"{cpu:.1f} | {'%.3g / %.3g' % wall_totals(sol)} |", flush=True)


if __name__ == "__main__":
    main()
