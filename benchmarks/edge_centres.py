"""Centres from the disks' edges (``forcetopo.photo.solve.edge_centres``) on renders with a
known truth: fresh disordered polydisperse packings in a box (``benchmarks/solve.py``'s
``geometry_random``), balanced random forces at ``--level`` (mean force in ``fσ R``), rendered
in light field (disks darker than the bright background, as on a phone photo) with blur and
noise, 8-bit; the solver is given the centres moved 1–3 px in random directions (as a circle
detector leaves them; the radii as given, rounded to the pixel). For each packing: the
centres' error given and after the edge fit, and the joint fit's force error (median and
90th percentile of ``|F − F_true| / <|F|>``) on the true, the given and the edge-fitted
centres::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/edge_centres.py --seeds 1 2 3
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/edge_centres.py --seeds 1 2 --refine

``--refine`` adds a row per packing: the fringe refinement from the given centres (one round
on the disks below ``R²`` 0.6, as ``refine_centers="auto"``).

``--parallax P [P ...]`` renders each packing as a camera looking off-axis would see it: each
disk's front and back faces shifted against each other by a parallax ``p`` (``P`` pixels at
the farthest disk), the side wall between them a dark crescent (level ``--wall-level``, blurred
and noisy like the rest), the fringes those of the mid-plane; ``--direction`` the shift's
direction [deg from +col toward +row], ``--perspective`` a field growing linearly from the
photo's centre (``P`` at the farthest disk, pointing away from the centre) instead of a
constant one. Each row then also gives the two-face fit (``edge_centres(..., parallax=True)``)
and the fitted shift::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/edge_centres.py --seeds 1 2 \
        --parallax 0 2 4 --direction 30
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/edge_centres.py --seeds 3 \
        --parallax 3 --perspective
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

FSIGMA, M_PER_PX = 140.0, 1e-4


def parallax_field(centers, size, direction_deg=0.0, perspective=False):
    """The parallax ``p`` [pixels] at each disk ``(row, col)``: ``size`` along the direction,
    or (``perspective``) pointing away from the disks' centroid, ``size`` at the farthest."""
    if perspective:
        away = centers - centers.mean(axis=0)
        return size * away / max(float(np.max(np.hypot(*away.T))), 1e-9)
    a = math.radians(direction_deg)
    return np.tile([size * math.sin(a), size * math.cos(a)], (len(centers), 1))


def side_walls(shape, centers, radii, shift, supersample=4):
    """Fraction [0, 1] of each pixel covered by a disk's side wall: inside the union of the
    faces' circles about ``centre ± shift/2`` but outside their intersection."""
    h, w = shape
    cover = np.zeros(shape)
    f = (np.arange(supersample) + 0.5) / supersample - 0.5
    for (cr, cc), r, (sr, sc) in zip(centers, radii, shift):
        m = int(math.ceil(r + math.hypot(sr, sc))) + 2
        r0, r1 = max(int(cr) - m, 0), min(int(cr) + m + 1, h)
        c0, c1 = max(int(cc) - m, 0), min(int(cc) + m + 1, w)
        yy = (np.arange(r0, r1)[:, None, None, None] + f[None, None, :, None])
        xx = (np.arange(c0, c1)[None, :, None, None] + f[None, None, None, :])
        a = (yy - cr - sr / 2) ** 2 + (xx - cc - sc / 2) ** 2 <= r * r
        b = (yy - cr + sr / 2) ** 2 + (xx - cc + sc / 2) ** 2 <= r * r
        cover[r0:r1, c0:c1] = np.maximum(cover[r0:r1, c0:c1], np.mean(a ^ b, axis=(2, 3)))
    return cover


def case(seed, *, n, level, blur, noise, jitter, px_per_d, parallax=0.0, direction=0.0,
         perspective=False, wall_level=0.35):
    from solve import balanced_forces, geometry_random, prune_single_contacts

    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene

    centers, radii, contacts = geometry_random(seed, n=n, px_per_d=px_per_d)
    contacts = prune_single_contacts(contacts)
    rng = np.random.default_rng(seed)
    mean = level * FSIGMA * float(np.mean(radii)) * M_PER_PX
    fn, ft, _ = balanced_forces(radii, contacts, rng, mean)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(contacts.i, contacts.j, fn,
                                                                  ft, contacts.angle),
                        margin=8)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light",
                                       gain=0.6, offset=0.15, background=0.9, blur=blur,
                                       noise=0.0 if parallax else noise), seed=seed).image
    if parallax:
        from scipy import ndimage as ndi

        # scene coordinates: the disks shifted by the render's margin
        at = np.asarray(scene.centers, float)
        wall = side_walls(image.shape, at, scene.radii,
                          parallax_field(at, parallax, direction, perspective))
        if blur > 0:
            wall = ndi.gaussian_filter(wall, blur)
        image = image * (1 - wall) + wall_level * wall
        image = image + np.random.default_rng(seed + 1000).normal(0, noise, image.shape)
    image = np.rint(np.clip(image, 0, 1) * 255) / 255          # 8 bits
    angle = rng.uniform(0, 2 * math.pi, radii.size)
    off = rng.uniform(jitter[0], jitter[1], radii.size)
    given = centers + np.column_stack([off * np.sin(angle), off * np.cos(angle)])
    return image, centers, radii, contacts, fn, ft, given, np.rint(radii)


def force_error(image, centers, radii, contacts, fn, ft, blur, refine_below=None):
    """Median and p90 force error, median ``R²`` of the joint fit on ``centers``; with
    ``refine_below``, after one round of the fringe refinement on the disks below it
    (``refine_centers="auto"``), also the refined centres."""
    from forcetopo.photo.solve.centre_fit import refine_centres
    from forcetopo.photo.solve.packing_fit import contact_list, solve_packing

    pairs = [(int(i), int(j)) for i, j in zip(contacts.i, contacts.j) if j >= 0]
    walls = [(int(i), float(a)) for i, j, a in zip(contacts.i, contacts.j, contacts.angle)
             if j < 0]

    def solved(at):
        c = contact_list(at, radii, pairs=pairs, boundary=walls)
        return solve_packing(image, at, radii, c, fsigma=FSIGMA, m_per_px=M_PER_PX,
                             field="light", blur=blur, fit_gain=True)

    sol = solved(centers)
    if refine_below is not None:
        centers, _ = refine_centres(image, centers, radii, sol, below=refine_below)
        sol = solved(centers)
    err = np.hypot(sol.fn - fn, sol.ft - ft) / float(np.mean(np.hypot(fn, ft)))
    return (float(np.median(err)), float(np.percentile(err, 90)), float(np.median(sol.r2)),
            centers)


def main(argv=None):
    from forcetopo.photo.solve.edge_centres import edge_centres

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--disks", type=int, default=30)
    p.add_argument("--level", type=float, default=1.0, help="mean force [fσ R]")
    p.add_argument("--blur", type=float, default=0.7)
    p.add_argument("--noise", type=float, default=0.02)
    p.add_argument("--jitter", type=float, nargs=2, default=[1.0, 3.0])
    p.add_argument("--px-per-d", type=float, default=70.0,
                   help="pixels per mean diameter (70: r about 35 px, as the Gsq photos)")
    p.add_argument("--no-forces", action="store_true", help="the centres only")
    p.add_argument("--refine", action="store_true",
                   help="also the fringe refinement from the given centres, one round on "
                        "the disks below R² 0.6 (refine_centers='auto')")
    p.add_argument("--parallax", type=float, nargs="+", default=None,
                   help="render with the faces shifted by this parallax [px] (several: one "
                        "case each) and add the two-face fit")
    p.add_argument("--direction", type=float, default=0.0,
                   help="the parallax's direction [deg from +col toward +row]")
    p.add_argument("--perspective", action="store_true",
                   help="the parallax grows linearly from the photo's centre")
    p.add_argument("--wall-level", type=float, default=0.35,
                   help="intensity of the side wall's crescent")
    args = p.parse_args(argv)
    two = args.parallax is not None
    print("| seed | parallax [px] | disks | contacts | fit | centre error given → fit, median "
          "/ max [px] | moved | fit CPU s | fitted shift median [px] (direction) | force "
          "error median / p90 [%]: true centres | given | fit | median R² given → fit |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for seed in args.seeds:
        for size in (args.parallax if two else [0.0]):
            image, true, radii, contacts, fn, ft, given, given_r = case(
                seed, n=args.disks, level=args.level, blur=args.blur, noise=args.noise,
                jitter=args.jitter, px_per_d=args.px_per_d, parallax=size,
                direction=args.direction, perspective=args.perspective,
                wall_level=args.wall_level)
            e0 = np.hypot(*(given - true).T)
            t = g = None
            if not args.no_forces:
                t = force_error(image, true, given_r, contacts, fn, ft, args.blur)
                g = force_error(image, given, given_r, contacts, fn, ft, args.blur)
            for kind in (("edge", "two faces") if two else ("edge",)):
                c0 = time.process_time()
                found = edge_centres(image, given, given_r, field="light",
                                     parallax=kind == "two faces")
                cpu = time.process_time() - c0
                e1 = np.hypot(*(found.centers - true).T)
                shift = ""
                if found.parallax is not None:
                    d = found.parallax.as_dict()
                    shift = f"{d['shift_px_median']:.2f} ({d['direction_deg']:.0f}°)"
                row = (f"| {seed} | {size:g}{' persp.' if args.perspective else ''} | "
                       f"{radii.size} | {contacts.m} | {kind} | {np.median(e0):.2f} / "
                       f"{e0.max():.2f} → {np.median(e1):.2f} / {e1.max():.2f} | "
                       f"{int(found.moved.sum())} | {cpu:.2f} | {shift} |")
                if args.no_forces:
                    print(row + " | | | |", flush=True)
                    continue
                f = force_error(image, found.centers, given_r, contacts, fn, ft, args.blur)
                print(row + f" {100 * t[0]:.1f} / {100 * t[1]:.1f} | {100 * g[0]:.1f} / "
                      f"{100 * g[1]:.1f} | {100 * f[0]:.1f} / {100 * f[1]:.1f} | "
                      f"{g[2]:.3f} → {f[2]:.3f} |", flush=True)
            if args.refine and not args.no_forces:
                from forcetopo import defaults

                q = force_error(image, given, given_r, contacts, fn, ft, args.blur,
                                refine_below=defaults.SOLVE_REFINE_CENTERS_BELOW)
                e2 = np.hypot(*(q[3] - true).T)
                print(f"| {seed} | {size:g} | | | fringe refinement from the given centres | "
                      f"{np.median(e0):.2f} / {e0.max():.2f} → {np.median(e2):.2f} / "
                      f"{e2.max():.2f} | {int(np.sum(np.any(q[3] != given, axis=1)))} | | | "
                      f"| | {100 * q[0]:.1f} / {100 * q[1]:.1f} | {g[2]:.3f} → {q[2]:.3f} |",
                      flush=True)


if __name__ == "__main__":
    main()
