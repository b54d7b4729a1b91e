"""Benchmark: force images and homology of periodic boxes against the walled ones.

A random periodic packing of N disks (radii uniform in [0.4, 0.6] d_ave, centres uniform
in a square cell at packing fraction ~0.8, overlaps allowed, F = the sum of the overlaps
with the nearest images) is painted at 10 pixels per d_ave twice: as a periodic cell
(``force_image(..., period=)``) and as a walled image of the same disks
(``force_image(...)``). Then, on the periodic image, ``betti_curve`` (201 thresholds) and
``persistence_pairs`` on the torus and on the walled square (the same pixels read without
the seams), and GUDHI's ``PeriodicCubicalComplex`` persistence of the periodic image, checked
to give the same diagram. Single thread; prints the median and minimum seconds of
``--repeats`` runs, interleaved.

Usage::

    python benchmarks/homology_torus.py                  # N = 2000 and 40000
    python benchmarks/homology_torus.py --n 2000 --repeats 5
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def packing(n: int, seed: int = 0):
    from forcetopo.raster import periodic_contact_pairs

    rng = np.random.default_rng(seed)
    rad = rng.uniform(0.4, 0.6, n)
    side = float(np.sqrt(np.sum(np.pi * rad**2) / 0.8))
    cell = (0.0, side, 0.0, side)
    pos = rng.uniform(0, side, (n, 2))
    pairs = periodic_contact_pairs(pos, rad, cell)
    d = pos[pairs[:, 0]] - pos[pairs[:, 1]]
    d -= side * np.round(d / side)
    fn = rad[pairs[:, 0]] + rad[pairs[:, 1]] - np.hypot(*d.T)
    force = np.bincount(pairs.ravel(), weights=np.repeat(fn, 2), minlength=n)
    return pos, rad, force, cell


def timed(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2000, 40000])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--gudhi-max-pixels", type=int, default=600 * 600,
                    help="run GUDHI only on images up to this many pixels")
    args = ap.parse_args()
    from forcetopo.homology import betti_curve, persistence_pairs
    from forcetopo.raster import force_image

    thr = np.linspace(0, 4, 201)
    for n in args.n:
        pos, rad, force, cell = packing(n)
        img = force_image(pos, rad, force, period=cell).image
        force_image(pos, rad, force)
        betti_curve(img[:20, :20], thr, periodic=True)  # compile
        persistence_pairs(img[:20, :20], periodic=True)
        jobs = {
            "paint periodic": lambda: force_image(pos, rad, force, period=cell),
            "paint walled": lambda: force_image(pos, rad, force),
            "betti_curve torus": lambda: betti_curve(img, thr, periodic=True),
            "betti_curve walled": lambda: betti_curve(img, thr),
            "persistence torus": lambda: persistence_pairs(img, periodic=True),
            "persistence walled": lambda: persistence_pairs(img),
        }
        if img.size <= args.gudhi_max_pixels:
            import gudhi

            def run_gudhi():
                cc = gudhi.PeriodicCubicalComplex(top_dimensional_cells=-img,
                                                  periodic_dimensions=[True, True])
                return cc.persistence(homology_coeff_field=2)

            jobs["GUDHI periodic"] = run_gudhi
        times = {name: [] for name in jobs}
        outs = {}
        for _ in range(args.repeats):
            for name, fn in jobs.items():
                t, outs[name] = timed(fn)
                times[name].append(t)
        if "GUDHI periodic" in outs:
            ours = outs["persistence torus"]
            mine = sorted(map(tuple, np.concatenate([ours.holes, ours.wraps])))
            theirs = sorted((-b, -d) for dim, (b, d) in outs["GUDHI periodic"]
                            if dim == 1 and b != d)
            assert mine == theirs, "H1 differs from GUDHI"
        print(f"N = {n}: image {img.shape[0]} x {img.shape[1]} pixels, cell side "
              f"{cell[1]:.1f} d_ave")
        for name, ts in times.items():
            print(f"  {name:20s} median {np.median(ts):7.3f} s   min {np.min(ts):7.3f} s (CPU)")


if __name__ == "__main__":
    main()
