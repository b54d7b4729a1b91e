"""Walls and contacts from the photo (``forcetopo.photo.find_walls`` / ``photo_contacts``):
precision and recall against a known truth.

Run by hand (not a test)::

    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/contacts.py simulated
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/contacts.py photos
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/contacts.py solve --hopper
    OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 python benchmarks/contacts.py solve-render

1. simulated: snapshots of the run files in ``data/reproduction/machine/systems/*/`` rendered
   in memory (``snapshot_scene`` + ``render_photo``: dark field, fsigma 140 N/m, mean fringe
   order 1, ``--px-per-diameter`` pixels per mean diameter) with the scene's true disks; the
   scene's contacts are the truth (wall contacts ``j = -1``). Optional camera effects
   (``--blur``, ``--noise``, ``--supersample``) and centre/radius errors (``--jitter`` px,
   Gaussian); ``--systems-dir`` takes the run files from another folder (such as
   ``data/reproduction/paper-point/systems``, other runs to check on). A true contact is *visible* when its normal force puts at least ``--visible``
   fringe orders at 0.2 R from its point (the Flamant field ``N = 2 fn / (pi r fsigma)``, r
   in metres, R the smaller radius); recall counts visible contacts only, and a found
   contact at an invisible true one is not spurious (``docs/contacts.md``). The geometric
   baseline (``contact_list`` at ``solve``'s tolerance, no walls) is printed alongside.
2. photos: Step09-0001 and Step09-0004 (PeGS2's centres; green channel) against PeGS2's
   contact lists (52 particle and 12 wall contacts on Step09-0001); test.jpg (PeGS2's centres; red channel) and the Gsq photos (PeGS's centres,
   green channel): the walls found and the contacts' counts against PeGS's lists.
   Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``).

3. solve: the solver (``solve_packing``, joint fit) run on Step09-0001 (fsigma 140 N/m,
   4.375e-5 m/px, dark field, gain fitted) and on test.jpg (fsigma 100 N/m, 1e-4 m/px, as
   ``benchmarks/solve.py``) with each contact list: PeGS2's (Step09), the geometry alone
   (``contact_list``, solve's default) and ``photo_contacts`` with the walls found; median R^2.

4. solve-render: one snapshot rendered with ``balance=True`` (forces in exact balance: the
   truth a solver imposing balance can recover), solved with the true contacts, with the
   geometry alone and with ``photo_contacts`` + ``find_walls``; the error of each visible true
   contact's normal force (0 where the list misses it) over the mean true normal force,
   median and 90th percentile.

CPU times are ``time.process_time`` of the walls plus contacts stage (of the solve in 3, 4).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))
SYSTEMS = HERE.parent / "data" / "reproduction" / "machine" / "systems"
FSIGMA = 140.0
DIAMETER_M = 0.01


def _score_line(name, pair, wall, cpu):
    return (f"{name:34s} pairs P {pair.precision:.3f} R {pair.recall:.3f} "
            f"({pair.found}/{pair.visible}/{pair.true})  walls P {wall.precision:.3f} "
            f"R {wall.recall:.3f} ({wall.found}/{wall.visible}/{wall.true})  cpu {cpu:.2f} s")


def _wall_angle_error(found, c, angle):
    """Median and 90th percentile of |found - nearest true wall contact angle of the same
    disk| [degrees] over the found wall contacts that have one within 70 degrees."""
    err = []
    for f in np.flatnonzero(found.j < 0):
        t = np.flatnonzero((c.i == found.i[f]) & (c.j < 0))
        if t.size:
            d = np.abs(np.remainder(angle[t] - found.angle[f] + math.pi, 2 * math.pi) - math.pi)
            if d.min() <= math.radians(70):
                err.append(math.degrees(d.min()))
    if not err:
        return ""
    return f"  wall angle err med {np.median(err):.1f} p90 {np.percentile(err, 90):.1f} deg"


def _spurious_gaps(found, c, scene):
    """The found disk-disk contacts that are no true contact, counted by the true gap
    between their disks' edges [px] (the scene's disks; a simulation's contacts are its
    overlapping pairs, so every one of these has a gap >= 0)."""
    true = {(min(a, b), max(a, b)) for a, b in zip(c.i, c.j) if b >= 0}
    gaps = []
    for a, b in zip(found.i, found.j):
        if b >= 0 and (min(a, b), max(a, b)) not in true:
            d = scene.centers[b] - scene.centers[a]
            gaps.append(math.hypot(d[0], d[1]) - scene.radii[a] - scene.radii[b])
    gaps = np.asarray(gaps)
    bins = [(-np.inf, 0.0, "overlap"), (0.0, 0.5, "0-0.5"), (0.5, 1.0, "0.5-1"),
            (1.0, 2.0, "1-2"), (2.0, np.inf, ">2")]
    return "  ".join(f"{label} px {int(((gaps >= lo) & (gaps < hi)).sum())}"
                     for lo, hi, label in bins)


def simulated(args):
    from forcetopo.io import read_run_attrs, read_snapshot, snapshot_count
    from forcetopo.photo import (Optics, auto_force_unit, find_walls, match_contacts,
                                 photo_contacts, render_photo, snapshot_scene)
    from forcetopo.photo.solve.packing_fit import contact_list

    rng = np.random.default_rng(args.seed)
    print("case (system snapshot rho)         found/visible/true; walls: per disk and wall")
    worst = {"pp": 1.0, "pr": 1.0, "wp": 1.0, "wr": 1.0}
    for system in args.systems:
        path = Path(args.systems_dir) / system / "snapshots.h5"
        config, attrs = read_run_attrs(path)
        count = snapshot_count(path)
        for k in args.snapshots:
            k = k % count
            snap = read_snapshot(path, k)
            unit = auto_force_unit([snap], diameter_m=DIAMETER_M, fsigma=FSIGMA)
            mapped = snapshot_scene(snap, force_unit=unit, px_per_diameter=args.px_per_diameter,
                                    diameter_m=DIAMETER_M,
                                    initial_walls=attrs.get("initial_wall_positions"),
                                    wall_rows=str(config.get("wall_rows") or "rigid"))
            scene = mapped.scene
            optics = Optics(fsigma=FSIGMA, m_per_px=mapped.m_per_px, blur=args.blur,
                            noise=args.noise, supersample=args.supersample)
            image = render_photo(scene, optics, seed=args.seed).image
            c = scene.contacts
            centers = scene.centers + args.jitter * rng.standard_normal(scene.centers.shape)
            radii = scene.radii + args.jitter * rng.standard_normal(scene.radii.shape)
            r_small = np.where(c.j >= 0, np.minimum(scene.radii[c.i],
                                                    scene.radii[np.maximum(c.j, 0)]),
                               scene.radii[c.i])
            order = 2 * c.fn / (math.pi * 0.2 * r_small * mapped.m_per_px * FSIGMA)
            visible = order >= args.visible
            angle = c.angle.copy()
            pp = c.j >= 0
            d = scene.centers[c.j[pp]] - scene.centers[c.i[pp]]
            angle[pp] = np.arctan2(d[:, 0], d[:, 1])
            t0 = time.process_time()
            walls = find_walls(image, centers, radii, evidence=args.evidence)
            found = photo_contacts(image, centers, radii, walls=walls, evidence=args.evidence,
                                   tolerance=args.tolerance, patch=args.patch,
                                   wall_angle=args.wall_angle,
                                   geometry_spreads=args.geometry_spreads)
            cpu = time.process_time() - t0
            pair, wall = match_contacts(found, c.i, c.j, angle, visible=visible, walls=walls)
            name = f"{system} s{k} rho {snap.rho:.2f} ({len(walls)} walls)"
            print(_score_line(name, pair, wall, cpu) + _wall_angle_error(found, c, angle))
            print(f"{'  spurious pairs by true gap':34s} " + _spurious_gaps(found, c, scene))
            base, bw = match_contacts(contact_list(centers, radii), c.i, c.j, angle,
                                      visible=visible, walls=walls)
            print(f"{'  geometry only (solve default)':34s} pairs P {base.precision:.3f} "
                  f"R {base.recall:.3f}  walls R {bw.recall:.3f}")
            worst = {"pp": min(worst["pp"], pair.precision), "pr": min(worst["pr"], pair.recall),
                     "wp": min(worst["wp"], wall.precision), "wr": min(worst["wr"], wall.recall)}
    print("worst: pairs P {pp:.3f} R {pr:.3f}  walls P {wp:.3f} R {wr:.3f}".format(**worst))


def _pegs_geometry(mat, key):
    from scipy.io import loadmat

    parts = loadmat(mat, squeeze_me=True, struct_as_record=False)[key]
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in parts])
    radii = np.array([float(p.r) for p in parts])
    id_of = {int(p.id): k for k, p in enumerate(parts)}
    ti, tj, ta = [], [], []
    pairs = set()
    for k, p in enumerate(parts):
        for nb, beta in zip(np.atleast_1d(p.neighbours).astype(int),
                            np.atleast_1d(p.betas).astype(float)):
            if nb < 0:
                ti.append(k), tj.append(-1), ta.append(float(beta))
            elif nb in id_of and id_of[nb] != k:
                pairs.add(tuple(sorted((k, id_of[nb]))))
    for a, b in sorted(pairs):
        d = centers[b] - centers[a]
        ti.append(a), tj.append(b), ta.append(math.atan2(d[0], d[1]))
    return centers, radii, np.array(ti), np.array(tj), np.array(ta)


def photos(args):
    from forcetopo.photo import (find_walls, match_contacts, photo_contacts, read_centers,
                                 read_image, select_channel)

    if not DATA.is_dir():
        print(f"no photo data at {DATA}")
        return
    cases = [
        ("Step09-0001", DATA / "PeGS2" / "images" / "Step09-0001.jpg", "green",
         DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat", "particle"),
        ("Step09-0004", DATA / "PeGS2" / "images" / "Step09-0004.jpg", "green",
         DATA / "PeGS2" / "contacts" / "Step09-0004_contacts.mat", "particle"),
        ("Gsq fixed_condition", DATA / "Gsq_Method" / "fixed_condition" / "image.jpg", "green",
         DATA / "Gsq_Method" / "fixed_condition" / "image_solved.mat", "pres"),
        ("Gsq multi-points-compress", DATA / "Gsq_Method" / "multi-points-compress" /
         "Image.jpg", "green", DATA / "Gsq_Method" / "multi-points-compress" /
         "Image_solved.mat", "pres"),
    ]
    for name, photo, channel, mat, key in cases:
        image = select_channel(read_image(photo), channel)
        centers, radii, ti, tj, ta = _pegs_geometry(mat, key)
        t0 = time.process_time()
        walls = find_walls(image, centers, radii)
        found = photo_contacts(image, centers, radii, walls=walls,
                               geometry_spreads=args.geometry_spreads)
        cpu = time.process_time() - t0
        pair, wall = match_contacts(found, ti, tj, ta, walls=walls)
        print(_score_line(f"{name} ({len(walls)} walls)", pair, wall, cpu))
        for w in walls:
            print(f"    wall {w.source:4s} normal ({w.normal[0]:+.3f}, {w.normal[1]:+.3f}) "
                  f"from ({w.p0[0]:.0f}, {w.p0[1]:.0f}) to ({w.p1[0]:.0f}, {w.p1[1]:.0f})")
    # test.jpg: PeGS2's centres; no contacts file (PeGS's contacts of it are not stored)
    centers, radii = read_centers(DATA / "PeGS2" / "particles" / "test_centers.txt")
    image = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
    t0 = time.process_time()
    walls = find_walls(image, centers, radii)
    found = photo_contacts(image, centers, radii, walls=walls,
                           geometry_spreads=args.geometry_spreads)
    cpu = time.process_time() - t0
    label = f"test.jpg ({len(walls)} walls)"
    print(f"{label:34s} pairs found {int((found.j >= 0).sum())}"
          f"  wall contacts {int((found.j < 0).sum())}  cpu {cpu:.2f} s")
    for w in walls:
        print(f"    wall {w.source:4s} normal ({w.normal[0]:+.3f}, {w.normal[1]:+.3f}) "
              f"from ({w.p0[0]:.0f}, {w.p0[1]:.0f}) to ({w.p1[0]:.0f}, {w.p1[1]:.0f})")


def solve(args):
    from forcetopo.photo import (find_walls, photo_contacts, read_centers, read_image,
                                 select_channel)
    from forcetopo.photo.solve.packing_fit import contact_list, solve_packing

    if not DATA.is_dir():
        print(f"no photo data at {DATA}")
        return
    cases = []
    centers, radii, ti, tj, ta = _pegs_geometry(
        DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat", "particle")
    image = select_channel(read_image(DATA / "PeGS2" / "images" / "Step09-0001.jpg"), "green")
    pegs = contact_list(centers, radii, pairs=np.column_stack([ti, tj])[tj >= 0],
                        boundary=np.column_stack([ti, ta])[tj < 0])
    cases.append(("Step09-0001", image, centers, radii, 140.0, 4.375e-5, {"PeGS2": pegs}))
    if args.hopper:
        centers, radii = read_centers(DATA / "PeGS2" / "particles" / "test_centers.txt")
        image = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
        cases.append(("test.jpg", image, centers, radii, 100.0, 1e-4, {}))
    for name, image, centers, radii, fsigma, m_per_px, given in cases:
        walls = find_walls(image, centers, radii)
        lists = dict(given)
        lists["geometry"] = contact_list(centers, radii)
        lists["photo_contacts"] = photo_contacts(image, centers, radii, walls=walls)
        for label, contacts in lists.items():
            t0 = time.process_time()
            sol = solve_packing(image, centers, radii, contacts, fsigma=fsigma,
                                m_per_px=m_per_px, field="dark", fit_gain=True)
            print(f"{name:12s} {label:15s} contacts {contacts.m:4d} (walls "
                  f"{int((contacts.j < 0).sum()):3d})  median R2 {np.nanmedian(sol.r2):.3f}  "
                  f"cpu {time.process_time() - t0:.1f} s", flush=True)


def solve_render(args):
    from forcetopo.io import read_run_attrs, read_snapshot
    from forcetopo.photo import (Optics, auto_force_unit, find_walls, photo_contacts,
                                 render_photo, snapshot_scene)
    from forcetopo.photo.solve.packing_fit import ContactList, contact_list, solve_packing

    path = SYSTEMS / args.system / "snapshots.h5"
    config, attrs = read_run_attrs(path)
    snap = read_snapshot(path, args.snapshot)
    unit = auto_force_unit([snap], diameter_m=DIAMETER_M, fsigma=FSIGMA)
    mapped = snapshot_scene(snap, force_unit=unit, px_per_diameter=args.px_per_diameter,
                            diameter_m=DIAMETER_M, balance=True,
                            initial_walls=attrs.get("initial_wall_positions"),
                            wall_rows=str(config.get("wall_rows") or "rigid"))
    scene = mapped.scene
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=mapped.m_per_px)).image
    c = scene.contacts
    angle = c.angle.copy()
    pp = c.j >= 0
    d = scene.centers[c.j[pp]] - scene.centers[c.i[pp]]
    angle[pp] = np.arctan2(d[:, 0], d[:, 1])
    r_small = np.where(pp, np.minimum(scene.radii[c.i], scene.radii[np.maximum(c.j, 0)]),
                       scene.radii[c.i])
    visible = 2 * c.fn / (math.pi * 0.2 * r_small * mapped.m_per_px * FSIGMA) >= args.visible
    walls = find_walls(image, scene.centers, scene.radii)
    lists = {"true": ContactList(c.i, c.j, angle),
             "geometry": contact_list(scene.centers, scene.radii),
             "photo_contacts": photo_contacts(image, scene.centers, scene.radii, walls=walls)}
    mean = float(c.fn[visible].mean())
    print(f"{args.system} s{args.snapshot} rho {snap.rho:.2f}: {int(visible.sum())} visible "
          f"contacts of {c.fn.size}, mean fn {mean:.4g} N")
    for label, contacts in lists.items():
        t0 = time.process_time()
        sol = solve_packing(image, scene.centers, scene.radii, contacts, fsigma=FSIGMA,
                            m_per_px=mapped.m_per_px, field="dark")
        cpu = time.process_time() - t0
        solved = np.zeros(c.fn.size)
        for k in np.flatnonzero(visible):
            if c.j[k] >= 0:
                hit = np.flatnonzero(((sol.contacts.i == c.i[k]) & (sol.contacts.j == c.j[k]))
                                     | ((sol.contacts.i == c.j[k]) & (sol.contacts.j == c.i[k])))
            else:
                off = np.abs(np.remainder(sol.contacts.angle - angle[k] + np.pi, 2 * np.pi)
                             - np.pi)
                hit = np.flatnonzero((sol.contacts.i == c.i[k]) & (sol.contacts.j < 0)
                                     & (off <= math.radians(35.0)))
            if hit.size:
                solved[k] = sol.fn[hit[0]]
        err = np.abs(solved - c.fn)[visible] / mean
        print(f"  {label:15s} contacts {contacts.m:5d}  |dfn|/mean median "
              f"{np.median(err):.3f} p90 {np.percentile(err, 90):.3f}  median R2 "
              f"{np.nanmedian(sol.r2):.3f}  cpu {cpu:.0f} s", flush=True)


def main(argv=None):
    from forcetopo import defaults

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="case", required=True)
    s = sub.add_parser("simulated")
    s.add_argument("--systems", nargs="+",
                   default=["mono-kinetic", "mono-static", "poly-kinetic", "poly-static"])
    s.add_argument("--snapshots", nargs="+", type=int, default=[1, 2, 3])
    s.add_argument("--systems-dir", default=str(SYSTEMS),
                   help="folder of <system>/snapshots.h5 run files (default: the machine "
                        "systems; data/reproduction/paper-point/systems holds other runs of "
                        "poly-kinetic and poly-static)")
    s.add_argument("--px-per-diameter", type=float, default=defaults.RENDER_PX_PER_DIAMETER)
    s.add_argument("--blur", type=float, default=0.0)
    s.add_argument("--noise", type=float, default=0.0)
    s.add_argument("--jitter", type=float, default=0.0)
    s.add_argument("--supersample", type=int, default=1)
    s.add_argument("--visible", type=float, default=0.1)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--wall-angle", choices=("normal", "evidence"), default="normal")
    s.add_argument("--evidence", type=float, default=defaults.CONTACT_EVIDENCE)
    s.add_argument("--tolerance", type=float, default=defaults.PHOTO_CONTACT_TOLERANCE)
    s.add_argument("--patch", type=float, nargs="+", default=defaults.CONTACT_PATCHES)
    geometry_help = ("also keep pairs (and wall candidates) within this many spreads of the "
                     "sure contacts' gap without evidence (photo_contacts' geometry_spreads)")
    s.add_argument("--geometry-spreads", type=float, default=None, help=geometry_help)
    ph = sub.add_parser("photos")
    ph.add_argument("--geometry-spreads", type=float, default=None, help=geometry_help)
    v = sub.add_parser("solve")
    v.add_argument("--hopper", action="store_true", help="also test.jpg (a minute or more)")
    r = sub.add_parser("solve-render")
    r.add_argument("--system", default="poly-static")
    r.add_argument("--snapshot", type=int, default=2)
    r.add_argument("--px-per-diameter", type=float, default=defaults.RENDER_PX_PER_DIAMETER)
    r.add_argument("--visible", type=float, default=0.1)
    args = parser.parse_args(argv)
    {"simulated": simulated, "photos": photos, "solve": solve,
     "solve-render": solve_render}[args.case](args)


if __name__ == "__main__":
    main()
