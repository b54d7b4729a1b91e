"""The force solver (forcetopo.photo.solve.packing_fit): synthetic recovery, real photos against PeGS,
frame-to-frame consistency and speed.

Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``; see its README, never
committed here) and the committed simulated packing
``data/reproduction/machine/systems/mono-kinetic/snapshots.h5``. Sections (run by hand)::

    OMP_NUM_THREADS=1 python benchmarks/solve.py synthetic   # recovery on real geometries
    OMP_NUM_THREADS=1 python benchmarks/solve.py pegs        # Gsq_Method photos vs PeGS
    OMP_NUM_THREADS=1 python benchmarks/solve.py step09      # Step09-0001 vs Step09-0004
    OMP_NUM_THREADS=1 python benchmarks/solve.py hopper      # test.jpg, 188 disks, timed
    OMP_NUM_THREADS=1 python benchmarks/solve.py speed --peer OTHER_CHECKOUT  # vs a peer
    OMP_NUM_THREADS=1 python benchmarks/solve.py balance     # joint fit vs balance weight
    OMP_NUM_THREADS=1 python benchmarks/solve.py all

1. synthetic: each geometry (disk centres, radii and contacts of the Gsq_Method photos and of
   PeGS2's Step09-0001 and test.jpg, and a window of a simulated jammed packing) gets random
   balanced forces (gamma-distributed normal forces and normal tangential ones, projected on
   the balanced set with fn >= 0; contacts of disks left with one contact
   dropped), is rendered by ``forcetopo.photo.render.image`` (the forward model of the render
   command, independent of the solver's) with blur 1 px and noise sd 0.05, and solved back.
   Error per contact: ``|F_fit - F_true| / mean |F_true|`` (force vectors). ``--levels``
   (mean force in units of ``fsigma R``), ``--blurs`` [px], ``--random-packings SEED ...``
   (fresh disordered polydisperse packings with walls, :func:`geometry_random`),
   ``--geometries WORD ...`` (a subset by name; ``none`` for none), ``--fully-loaded
   SEED:LIGHTEST ...`` (fully loaded random packings, every disk at least LIGHTEST ``fsigma
   R``, :func:`fully_loaded`, at each of ``--blurs``); the table gives the mean fringe order
   at a disk centre of the true forces (:func:`centre_fringe_order`).
2. pegs: on each solved disk of ``Gsq_Method/*/*_solved.mat``, PeGS's own image of it
   (``forceImage``) is fitted by forcetopo with the same contacts, fsigma and scale; the
   residual ``sum (model - forceImage)^2`` over the pixels within 0.9 r of the centre is
   compared with that of PeGS's stored ``synthImg`` (its fitted model) on the same pixels,
   and with PeGS's stored forces put through forcetopo's (correct) forward model.
3. step09: both frames solved with PeGS2's centres and contacts (green channel, fsigma 140
   N/m, 4.375e-5 m/px, dark field); contacts matched by disk pairs whose centres moved less
   than 1 px compared.
4. hopper: test.jpg (red channel, dark field) solved whole with contacts from the geometry;
   per-disk and joint timings, wall and CPU (``time.process_time``: on a shared machine the
   wall time measures the other jobs too), fit quality of the per-disk fits, of their
   per-contact merge, of the joint fit and of the joint fit at a soft balance weight.
5. balance: the joint fit at each of ``--weights`` (default 1e3, 100, 30, 10) from the same
   per-disk fits: synthetic recovery on the Step09-0001, Gsq multi-points-compress and
   simulated geometries (as ``synthetic``, level 0.5) and test.jpg's median R², imbalance
   and share of contacts at fn = 0 (as ``hopper``); ``--balance-synthetic-only`` /
   ``--balance-real-only``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
# the forcetopo of this checkout, or of another (``speed --import-from DIR``: a peer)
_FROM = sys.argv[sys.argv.index("--import-from") + 1] if "--import-from" in sys.argv else None
sys.path.insert(0, str(Path(_FROM).resolve() if _FROM else HERE.parent))
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))
SIMULATED = HERE.parent / "data" / "reproduction" / "machine" / "systems" / "mono-kinetic" / \
    "snapshots.h5"

FSIGMA = 100.0
M_PER_PX = 1e-4
GSQ = {"fixed_condition": ("Gsq_Method/fixed_condition", "image"),
       "multi-points-compress": ("Gsq_Method/multi-points-compress", "Image")}


def _loadmat(path, key):
    from scipy.io import loadmat

    return loadmat(path, squeeze_me=True, struct_as_record=False)[key]


def _contacts_from_lists(parts, id_of):
    """ContactList from PeGS per-particle lists (``neighbours``: ids, negative = wall;
    ``betas``: angles), the union over both disks of a pair."""
    from forcetopo.photo.solve.packing_fit import contact_list

    pairs, boundary = set(), []
    for k, p in enumerate(parts):
        nb = np.atleast_1d(p.neighbours).astype(int)
        be = np.atleast_1d(p.betas).astype(float)
        for j, b in zip(nb, be):
            if j < 0:
                boundary.append((k, float(b)))
            elif j in id_of and id_of[j] != k:
                pairs.add(tuple(sorted((k, id_of[j]))))
    return sorted(pairs), boundary


def geometry_pegs(parts):
    from forcetopo.photo.solve.packing_fit import contact_list

    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in parts])
    radii = np.array([float(p.r) for p in parts])
    id_of = {int(p.id): k for k, p in enumerate(parts)}
    pairs, boundary = _contacts_from_lists(parts, id_of)
    contacts = contact_list(centers, radii, pairs=np.array(pairs, dtype=int).reshape(-1, 2),
                            boundary=np.array(boundary, dtype=float).reshape(-1, 2))
    return centers, radii, contacts


def geometry_gsq(name):
    folder, stem = GSQ[name]
    return geometry_pegs(_loadmat(DATA / folder / f"{stem}_solved.mat", "pres"))


def geometry_step09(frame="0001"):
    return geometry_pegs(_loadmat(DATA / "PeGS2" / "contacts" / f"Step09-{frame}_contacts.mat",
                                  "particle"))


def geometry_hopper(tolerance=0.1):
    from forcetopo.photo.solve.packing_fit import contact_list
    from forcetopo.photo import read_centers

    centers, radii = read_centers(DATA / "PeGS2" / "particles" / "test_centers.txt")
    return centers, radii, contact_list(centers, radii, tolerance=tolerance)


def geometry_simulated(window=10.0, px_per_d=50.0):
    """Disks of the last snapshot of the simulated packing within a ``window`` x ``window``
    (d_ave) square at its centre, in pixels (y flipped); contacts with disks outside the
    window and with walls become boundary contacts. Returns also the DEM normal forces."""
    from forcetopo.io import read_snapshot
    from forcetopo.photo.solve.packing_fit import contact_list

    snap = read_snapshot(SIMULATED, -1)
    mid = np.median(snap.positions, axis=0)
    inside = np.all(np.abs(snap.positions - mid) < window / 2, axis=1)
    keep = np.flatnonzero(inside)
    new = -np.ones(snap.n, dtype=int)
    new[keep] = np.arange(keep.size)
    pos = snap.positions[keep]
    top = pos[:, 1].max() + 1.0
    centers = np.column_stack([(top - pos[:, 1]) * px_per_d, (pos[:, 0] - pos[:, 0].min() + 1)
                               * px_per_d])
    radii = snap.radii[keep] * px_per_d
    pairs, boundary, dem = [], [], []
    for (a, b), f in zip(snap.contacts, snap.contact_normal_force):
        if a >= 0 and b >= 0 and inside[a] and inside[b]:
            pairs.append((new[a], new[b]))
            dem.append(f)
        elif a >= 0 and inside[a]:
            other = snap.positions[b] if b >= 0 else None
            if other is None:
                continue  # wall contacts are outside any central window
            d = other - snap.positions[a]
            boundary.append((new[a], math.atan2(-d[1], d[0])))
    contacts = contact_list(centers, radii, pairs=np.array(pairs).reshape(-1, 2),
                            boundary=np.array(boundary, dtype=float).reshape(-1, 2))
    return centers, radii, contacts


def geometry_random(seed, n=40, px_per_d=50.0, phi=0.86):
    """A fresh disordered, polydisperse packing: ``n`` disks of radii 0.4-0.6 d at area
    fraction ``phi`` in a square box, relaxed by repeated removal of overlaps while the box
    shrinks a little each round (no DEM). Touching pairs (gap below 2 % of the mean radius)
    are contacts; a disk touching a side of the box gets a boundary contact at the wall's
    normal (``j = -1``), so that balanced forces exist. Returns (centres [px], radii [px],
    contacts)."""
    from forcetopo.photo.solve.packing_fit import contact_list

    rng = np.random.default_rng(seed)
    radii = rng.uniform(0.4, 0.6, n)
    side = math.sqrt(np.sum(math.pi * radii ** 2) / phi) * 1.1
    pos = rng.uniform(0, side, (n, 2))
    eye = np.eye(n)
    for it in range(3000):
        d = pos[:, None, :] - pos[None, :, :]
        dist = np.hypot(d[..., 0], d[..., 1]) + eye
        over = np.clip(radii[:, None] + radii[None, :] - dist, 0, None) * (1 - eye)
        pos += 0.5 * ((over / dist)[..., None] * d).sum(axis=1)
        pos = np.clip(pos, radii[:, None], side - radii[:, None])
        if it < 2000 and np.sum(math.pi * radii ** 2) / side ** 2 < phi:
            side *= 0.9995
            pos *= 0.9995
    tol = 0.02 * float(radii.mean())
    d = pos[:, None, :] - pos[None, :, :]
    gap = np.hypot(d[..., 0], d[..., 1]) - radii[:, None] - radii[None, :]
    pairs = np.argwhere(np.triu(gap < tol, 1))
    boundary = []
    for k in range(n):  # walls: x = 0, x = side, y = 0, y = side (y up -> rows down)
        x, y, r = pos[k, 0], pos[k, 1], radii[k]
        for near, angle in ((x - r, math.pi), (side - x - r, 0.0), (y - r, math.pi / 2),
                            (side - y - r, -math.pi / 2)):
            if near < tol:
                boundary.append((k, angle))
    centers = np.column_stack([(side - pos[:, 1]), pos[:, 0]]) * px_per_d + px_per_d
    contacts = contact_list(centers, radii * px_per_d, pairs=pairs,
                            boundary=np.array(boundary, dtype=float).reshape(-1, 2))
    return centers, radii * px_per_d, contacts


def prune_single_contacts(contacts):
    """Drop the contacts of disks with one contact until none is left (they cannot be
    balanced); returns the smaller ContactList."""
    from forcetopo.photo.solve.packing_fit import ContactList

    keep = np.ones(contacts.m, dtype=bool)
    while True:
        disks = np.concatenate([contacts.i[keep], contacts.j[keep & (contacts.j >= 0)]])
        count = np.bincount(disks, minlength=int(contacts.i.max()) + 1)
        single = (count[contacts.i] == 1) | ((contacts.j >= 0) & (count[np.maximum(
            contacts.j, 0)] == 1))
        drop = keep & single
        if not drop.any():
            break
        keep &= ~drop
    return ContactList(contacts.i[keep], contacts.j[keep], contacts.angle[keep])


def balanced_forces(radii, contacts, rng, mean, weight=None, *, shape=3.0, tangential=0.2,
                    floor=0.0, smooth_walls=False):
    """Random forces that balance every disk (docstring of the module, section 1), or with
    ``weight`` (N,) [N] every disk and its weight acting along +row; ``fn >=`` ``floor``
    times ``mean`` [N]: gamma normal forces of shape ``shape`` and normal tangential ones of
    sd ``tangential`` times ``mean``, projected on the balanced set; with ``smooth_walls``
    every boundary contact's tangential force is zero. Returns (fn, ft, largest |imbalance|
    / mean)."""
    from scipy import sparse
    from scipy.optimize import lsq_linear

    m, n = contacts.m, radii.size
    rows, cols, vals = [], [], []
    for k in range(n):
        idx, ang = contacts.of_disk(k)
        c, s = np.cos(ang), np.sin(ang)
        for r, (cf, ct) in enumerate(((-c, -s), (-s, c), (0 * c, 1 + 0 * c))):
            rows += [np.full(idx.size, 3 * k + r)] * 2
            cols += [idx, m + idx]
            vals += [cf, ct]
    A = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(3 * n, 2 * m))
    rhs = np.zeros(3 * n)
    if weight is not None:
        rhs[1::3] = -np.asarray(weight, dtype=float)
    p0 = np.concatenate([rng.gamma(shape, mean / shape, m),
                         rng.normal(0, tangential * mean, m)])
    if smooth_walls:  # the free forces: every fn, the ft of disk pairs only
        keep = np.concatenate([np.ones(m, bool), contacts.j >= 0])
        free, p0 = A[:, keep], p0[keep]
    else:
        free = A
    M = sparse.vstack([1e4 * free, sparse.identity(p0.size)]).tocsr()
    b = np.concatenate([1e4 * rhs, p0])
    lo = np.concatenate([np.full(m, floor * mean), np.full(p0.size - m, -np.inf)])
    q = lsq_linear(M, b, bounds=(lo, np.inf), tol=1e-12, lsmr_tol="auto", max_iter=20000).x
    if smooth_walls:
        p = np.zeros(2 * m)
        p[keep] = q
    else:
        p = q
    return p[:m], p[m:], float(np.abs(A @ p - rhs).max() / mean)


def centre_fringe_order(centers, radii, contacts, fn, ft, fsigma=FSIGMA, m_per_px=M_PER_PX):
    """Mean over the disks of the fringe order ``(sigma_1 - sigma_2) / fsigma`` at each
    disk's centre for the forces ``fn``, ``ft`` [N]."""
    from forcetopo.photo.render.stress import stress_difference

    orders = []
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        if idx.size:
            ds = stress_difference(np.zeros(1), np.zeros(1), radii[k] * m_per_px, ang,
                                   fn[idx], ft[idx])
            orders.append(float(np.ravel(ds)[0]) / fsigma)
    return float(np.mean(orders))


def fully_loaded(seed, lightest, n=16):
    """A fully loaded random packing: :func:`geometry_random` ``(seed, n)`` with the single
    contacts pruned, balanced forces (:func:`balanced_forces`, gamma(4) normal forces of at
    least 0.3 of their mean, tangential sd 0.2 of it, forces seed 0) scaled so that the
    lightest disk's mean normal force is ``lightest`` times ``fsigma R`` (every disk
    loaded at least that much). Returns (name, centres [px], radii [px], contacts, fn [N],
    ft [N])."""
    centers, radii, contacts = geometry_random(seed, n)
    contacts = prune_single_contacts(contacts)
    fn, ft, _ = balanced_forces(radii, contacts, np.random.default_rng(0), 1.0, shape=4.0,
                                tangential=0.2, floor=0.3)
    load = [np.mean(fn[contacts.of_disk(k)[0]]) / (FSIGMA * radii[k] * M_PER_PX)
            for k in range(radii.size) if contacts.of_disk(k)[0].size]
    s = lightest / min(load)
    return (f"fully loaded random packing (seed {seed}, {n} disks, lightest disk "
            f"{lightest:g} fsigma R)", centers, radii, contacts, fn * s, ft * s)


def synthetic_case(name, centers, radii, contacts, *, level=0.5, seed=0, blur=1.0,
                   noise=0.05, packing_scans=None, propagation=True, forces=None):
    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene
    from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing

    rng = np.random.default_rng(seed)
    contacts = prune_single_contacts(contacts)
    mean = level * FSIGMA * float(np.mean(radii)) * M_PER_PX
    if forces is None:
        fn, ft, imbalance = balanced_forces(radii, contacts, rng, mean)
    else:  # given (fully_loaded): the level is their mean in units of fsigma R
        fn, ft = forces
        imbalance = math.nan
        level = float(np.mean(np.hypot(fn, ft))) / (FSIGMA * float(np.mean(radii)) * M_PER_PX)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(contacts.i, contacts.j, fn,
                                                                  ft, contacts.angle),
                        margin=5)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur,
                                       noise=noise), seed=seed).image
    t0, c0 = time.perf_counter(), time.process_time()
    times, cpus = [], []

    def tick(done, total):
        times.append(time.perf_counter())
        cpus.append(time.process_time())

    extra = {} if packing_scans is None else {"packing_scans": packing_scans}
    extra["propagation"] = propagation
    fits = fit_disks(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                     blur=blur, progress=tick, **extra)
    t1, c1 = time.perf_counter(), time.process_time()
    merged = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                           blur=blur, disk_fits=fits, joint=False)
    joint = solve_packing(image, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                          blur=blur, disk_fits=fits)
    t2, c2 = time.perf_counter(), time.process_time()
    scale = float(np.mean(np.hypot(fn, ft)))
    per_disk_s = np.diff(np.concatenate([[t0], times]))
    out = {"geometry": name, "disks": int(radii.size), "contacts": int(contacts.m),
           "level": level, "blur": blur, "seed": seed, "packing_scans": packing_scans,
           "propagation": propagation,
           "centre_fringe_order": centre_fringe_order(centers, radii, contacts, fn, ft),
           "truth_imbalance": imbalance,
           "radius_px": float(np.median(radii))}
    # disks whose own fit has every contact within 5 % of the mean force
    right = [bool(np.all(np.hypot(fits[k].fn - fn[idx], fits[k].ft - ft[idx]) <= 0.05 * scale))
             for k in range(radii.size) for idx in [contacts.of_disk(k)[0]] if idx.size]
    out["disks_right"] = int(np.sum(right))
    for key, sol in (("per_disk", merged), ("joint", joint)):
        err = np.hypot(sol.fn - fn, sol.ft - ft) / scale
        out[key] = {"median": float(np.median(err)), "p90": float(np.percentile(err, 90)),
                    "max": float(err.max()),
                    "imbalance_median": float(np.nanmedian(sol.imbalance))}
    out["seconds_per_disk_median"] = float(np.median(per_disk_s))
    out["cpu_seconds_per_disk_median"] = float(np.median(np.diff(np.concatenate([[c0],
                                                                                  cpus]))))
    out["cpu_seconds_all_disks"] = float(c1 - c0)  # first pass and consensus
    out["seconds_joint"] = float(t2 - t1)
    out["cpu_seconds_joint"] = float(c2 - c1)  # merged and joint
    return out


def section_synthetic(args):
    cases = []
    geoms = []
    if DATA.is_dir():
        for name in GSQ:
            geoms.append((f"Gsq {name}", *geometry_gsq(name)))
        geoms.append(("PeGS2 Step09-0001", *geometry_step09()))
        if args.hopper:
            geoms.append(("PeGS2 test.jpg (scaled to r=40 px)", *scaled(geometry_hopper(),
                                                                        40.0)))
    geoms.append(("simulated mono-kinetic (10x10 d window)", *geometry_simulated()))
    for packing_seed in args.random_packings:
        geoms.append((f"random packing (seed {packing_seed})",
                      *geometry_random(packing_seed)))
    if args.geometries:
        geoms = [g for g in geoms if any(word.lower() in g[0].lower()
                                         for word in args.geometries)]
    for spec in args.fully_loaded:
        seed_text, lightest = spec.split(":")
        name, centers, radii, contacts, fn, ft = fully_loaded(int(seed_text), float(lightest),
                                                              args.fully_loaded_disks)
        for blur in args.blurs:
            res = synthetic_case(name, centers, radii, contacts, seed=args.seed, blur=blur,
                                 packing_scans=args.packing_scans,
                                 propagation=not args.no_propagation, forces=(fn, ft))
            cases.append(res)
            print(json.dumps(res), flush=True)
    for name, centers, radii, contacts in geoms:
        for blur in args.blurs:
            for level in args.levels:
                res = synthetic_case(name, centers, radii, contacts, level=level,
                                     seed=args.seed, blur=blur,
                                     packing_scans=args.packing_scans,
                                     propagation=not args.no_propagation)
                cases.append(res)
                print(json.dumps(res), flush=True)
    print("\n| geometry | disks | contacts | fringe order at a disk centre (mean) | blur [px] "
          "| per-disk median / p90 | joint median / p90 | s per disk (CPU) |")
    print("|---|---|---|---|---|---|---|---|")
    for c in cases:
        print(f"| {c['geometry']} | {c['disks']} | {c['contacts']} | "
              f"{c['centre_fringe_order']:.2f} | {c['blur']:g} | "
              f"{100 * c['per_disk']['median']:.2f} % / {100 * c['per_disk']['p90']:.2f} % | "
              f"{100 * c['joint']['median']:.2f} % / {100 * c['joint']['p90']:.2f} % | "
              f"{c['seconds_per_disk_median']:.3f} ({c['cpu_seconds_per_disk_median']:.3f}) |")
    return cases


def scaled(geometry, radius):
    """The same packing with its median radius scaled to ``radius`` pixels."""
    from forcetopo.photo.solve.packing_fit import ContactList

    centers, radii, contacts = geometry
    f = radius / float(np.median(radii))
    centers = (centers - centers.min(axis=0) + radii.max()) * f + 2
    return centers, radii * f, ContactList(contacts.i, contacts.j, contacts.angle)


def section_pegs(args):
    from forcetopo.photo.render.stress import fringe_intensity, stress_difference
    from forcetopo.photo.solve.packing_fit import fit_disk

    rows = []
    for name, (folder, stem) in GSQ.items():
        parts = _loadmat(DATA / folder / f"{stem}_solved.mat", "pres")
        wins = wins_model = count = 0
        ratios = []
        for p in parts:
            z = int(p.z)
            forces = np.atleast_1d(p.forces).astype(float)
            if z < 1 or forces.size != z or np.size(p.synthImg) == 0:
                continue
            fi = np.asarray(p.forceImage, dtype=float)
            r = float(p.r)
            n = fi.shape[0]
            c = (n - 1) / 2.0
            yy, xx = np.mgrid[0:n, 0:n]
            mask = (xx - c) ** 2 + (yy - c) ** 2 <= (0.9 * r) ** 2
            betas = np.atleast_1d(p.betas).astype(float)
            alphas = np.atleast_1d(p.alphas).astype(float)
            m_per_px = float(p.rm) / r
            fit = fit_disk(fi, (c, c), r, betas, fsigma=float(p.fsigma), m_per_px=m_per_px,
                           field="dark", starts=args.starts, candidates=args.candidates)
            x, y = (xx - c) * m_per_px, (yy - c) * m_per_px
            ours = fringe_intensity(stress_difference(x, y, float(p.rm), betas, fit.fn,
                                                      fit.ft), float(p.fsigma))
            theirs = np.asarray(p.synthImg, dtype=float)[1:, 1:]
            theirs_model = fringe_intensity(stress_difference(
                x, y, float(p.rm), betas, forces * np.cos(alphas), forces * np.sin(alphas)),
                float(p.fsigma))
            ssr = float(np.sum((ours - fi)[mask] ** 2))
            ssr_theirs = float(np.sum((theirs - fi)[mask] ** 2))
            ssr_model = float(np.sum((theirs_model - fi)[mask] ** 2))
            count += 1
            wins += ssr < ssr_theirs
            wins_model += ssr < ssr_model
            ratios.append(ssr / ssr_theirs)
        row = {"photo": name, "disks": count, "better_than_synthImg": wins,
               "better_than_pegs_forces": wins_model,
               "median_ssr_ratio": float(np.median(ratios))}
        rows.append(row)
        print(json.dumps(row), flush=True)
    return rows


def solve_step09(frame, **kw):
    from forcetopo.photo.solve.packing_fit import solve_packing
    from forcetopo.photo import read_image, select_channel

    centers, radii, contacts = geometry_step09(frame)
    image = select_channel(read_image(DATA / "PeGS2" / "images" / f"Step09-{frame}.jpg"),
                           "green")
    t0 = time.perf_counter()
    sol = solve_packing(image, centers, radii, contacts, fsigma=140.0, m_per_px=4.375e-5,
                        field="dark", fit_gain=True, **kw)
    return centers, sol, time.perf_counter() - t0


def section_step09(args):
    c1, s1, t1 = solve_step09("0001")
    c4, s4, t4 = solve_step09("0004")
    # match disks by position, then contacts by matched pairs
    from scipy.spatial import cKDTree

    d, match = cKDTree(c4).query(c1)
    key4 = {}
    for k in range(s4.contacts.m):
        a, b = int(s4.contacts.i[k]), int(s4.contacts.j[k])
        key4[(a, b)] = k
        key4[(b, a)] = k
    from scipy.stats import pearsonr, spearmanr

    rows = []
    for moved in args.moved:
        still = d < moved
        pairs = []
        for k in range(s1.contacts.m):
            a, b = int(s1.contacts.i[k]), int(s1.contacts.j[k])
            if b < 0 or not (still[a] and still[b]):
                continue
            k4 = key4.get((int(match[a]), int(match[b])))
            if k4 is not None:
                pairs.append((k, k4))
        if len(pairs) < 3:
            continue
        f1 = np.array([np.hypot(s1.fn[a], s1.ft[a]) for a, _ in pairs])
        f4 = np.array([np.hypot(s4.fn[b], s4.ft[b]) for _, b in pairs])
        scale = 0.5 * (f1.mean() + f4.mean())
        row = {"moved_below_px": moved, "matched_contacts": len(pairs),
               "disks_still": int(still.sum()),
               "median_rel_diff": float(np.median(np.abs(f1 - f4)) / scale),
               "p90_rel_diff": float(np.percentile(np.abs(f1 - f4), 90) / scale),
               "pearson": float(pearsonr(f1, f4)[0]), "spearman": float(spearmanr(f1, f4)[0]),
               "median_r2_0001": float(np.nanmedian(s1.r2)),
               "median_r2_0004": float(np.nanmedian(s4.r2)), "seconds": [t1, t4],
               "median_displacement_px": float(np.median(d))}
        print(json.dumps(row), flush=True)
        rows.append(row)
    return rows


def section_hopper(args):
    """test.jpg solved whole: wall and CPU (``time.process_time``) seconds of each stage,
    and the joint fit at the default balance weight and at ``--soft-balance``."""
    from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing
    from forcetopo.photo import read_image, select_channel

    kw = dict(fsigma=140.0, m_per_px=4.375e-5, field="dark", fit_gain=True)
    centers, radii, contacts = geometry_hopper()
    t0, c0 = time.perf_counter(), time.process_time()
    image = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
    t_read, c_read = time.perf_counter() - t0, time.process_time() - c0
    stamps = []
    t1, c1 = time.perf_counter(), time.process_time()
    fits = fit_disks(image, centers, radii, contacts, **kw,
                     progress=lambda d, t: stamps.append((time.perf_counter(),
                                                          time.process_time())))
    t2, c2 = time.perf_counter(), time.process_time()
    sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
    t3, c3 = time.perf_counter(), time.process_time()
    merged = solve_packing(image, centers, radii, contacts, disk_fits=fits, joint=False, **kw)
    t4, c4 = time.perf_counter(), time.process_time()
    soft = solve_packing(image, centers, radii, contacts, disk_fits=fits,
                         balance_weight=args.soft_balance, **kw)
    t5, c5 = time.perf_counter(), time.process_time()
    wall = np.diff(np.concatenate([[t1], [s[0] for s in stamps]]))
    cpu = np.diff(np.concatenate([[c1], [s[1] for s in stamps]]))
    row = {"disks": int(radii.size), "contacts": int(contacts.m), "read_s": t_read,
           "read_cpu_s": c_read,
           "per_disk_s_median": float(np.median(wall)),
           "per_disk_cpu_s_median": float(np.median(cpu)),
           "first_pass_cpu_s": float(np.sum(cpu)),
           "per_disk_total_s": t2 - t1, "per_disk_total_cpu_s": c2 - c1,
           "joint_s": t3 - t2, "joint_cpu_s": c3 - c2,
           "total_s": t3 - t0, "total_cpu_s": c3 - c0, "converged": sol.converged,
           "load_average": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}
    for key, s_ in (("per_disk_fits", None), ("merged", merged), ("joint", sol),
                    (f"joint_balance_{args.soft_balance:g}", soft)):
        r2 = np.array([f.r2 for f in fits]) if s_ is None else s_.r2
        entry = {"median_r2": float(np.nanmedian(r2))}
        if s_ is not None:
            entry.update(median_imbalance=float(np.nanmedian(s_.imbalance)),
                         fraction_fn_zero=float(np.mean(s_.fn <= 0)),
                         median_fn=float(np.median(s_.fn)), converged=bool(s_.converged))
        row[key] = entry
    row["soft_joint_cpu_s"] = c5 - c4
    print(json.dumps(row), flush=True)
    return row


def section_speed(args):
    """CPU seconds of :func:`fit_disk` on every ``--every``-th disk of test.jpg (real photo,
    no blur: the compiled kernels) and of the Step09-0001 synthetic render (blur 1 px), one
    core; with ``--peer DIR`` the same measured on the checkout ``DIR`` (e.g. the previous
    version) in a subprocess right after, for a same-run ratio."""
    import subprocess

    import forcetopo
    from forcetopo.photo import read_image, select_channel
    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene
    from forcetopo.photo.solve.packing_fit import fit_disk

    def timed(image, centers, radii, contacts, disks, **kw):
        cpu, r2 = [], []
        for k in disks:
            _, ang = contacts.of_disk(k)
            c0 = time.process_time()
            fit = fit_disk(image, centers[k], radii[k], ang, seed=int(k), **kw)
            cpu.append(time.process_time() - c0)
            r2.append(fit.r2)
        return {"disks": len(cpu), "cpu_s_median": float(np.median(cpu)),
                "cpu_s_mean": float(np.mean(cpu)), "median_r2": float(np.nanmedian(r2))}

    out = {"forcetopo": str(Path(forcetopo.__file__).parent)}
    centers, radii, contacts = geometry_hopper()
    image = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
    hop = dict(fsigma=140.0, m_per_px=4.375e-5, field="dark", fit_gain=True)
    first = contacts.of_disk(0)[1]  # compile (or load the compiled kernels) first
    fit_disk(image, centers[0], radii[0], first, **hop)
    out["test.jpg"] = timed(image, centers, radii, contacts, range(0, radii.size, args.every),
                            **hop)
    centers, radii, contacts = geometry_step09()
    contacts = prune_single_contacts(contacts)
    rng = np.random.default_rng(args.seed)
    fn, ft, _ = balanced_forces(radii, contacts, rng, 0.5 * FSIGMA * float(np.mean(radii))
                                * M_PER_PX)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=5)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0,
                                       noise=0.05), seed=args.seed).image
    out["synthetic Step09-0001"] = timed(image, centers, radii, contacts, range(radii.size),
                                         fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0)
    print(json.dumps(out), flush=True)
    if args.peer:
        cmd = [sys.executable, str(Path(__file__).resolve()), "speed", "--every",
               str(args.every), "--seed", str(args.seed), "--import-from", args.peer]
        peer = json.loads(subprocess.run(cmd, check=True, capture_output=True,
                                         text=True).stdout.strip().splitlines()[-1])
        out = {"this": out, "peer": peer}
        for key in ("test.jpg", "synthetic Step09-0001"):
            ratio = peer[key]["cpu_s_median"] / out["this"][key]["cpu_s_median"]
            print(f"{key}: median CPU per disk {out['this'][key]['cpu_s_median']:.4f} s, "
                  f"peer {peer[key]['cpu_s_median']:.4f} s (peer / this {ratio:.2f})")
    return out


def section_balance(args):
    """The joint fit's balance weight: synthetic recovery (Step09-0001, Gsq
    multi-points-compress and simulated geometries, as ``synthetic``) and test.jpg's fit (as
    ``hopper``)
    at each of ``--weights``, from the same per-disk fits."""
    from forcetopo.photo import read_image, select_channel
    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene
    from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing

    rows = []
    cases = [] if args.balance_real_only else [
        ("PeGS2 Step09-0001", *geometry_step09()),
        ("Gsq multi-points-compress", *geometry_gsq("multi-points-compress")),
        ("simulated mono-kinetic (10x10 d window)", *geometry_simulated())]
    for name, centers, radii, contacts in cases:
        rng = np.random.default_rng(args.seed)
        contacts = prune_single_contacts(contacts)
        mean = 0.5 * FSIGMA * float(np.mean(radii)) * M_PER_PX
        fn, ft, _ = balanced_forces(radii, contacts, rng, mean)
        scene = Scene.build(centers, radii, ContactForces.from_arrays(
            contacts.i, contacts.j, fn, ft, contacts.angle), margin=5)
        image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0,
                                           noise=0.05), seed=args.seed).image
        kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.0)
        fits = fit_disks(image, centers, radii, contacts, **kw)
        scale = float(np.mean(np.hypot(fn, ft)))
        for w in args.weights:
            sol = solve_packing(image, centers, radii, contacts, disk_fits=fits,
                                balance_weight=w, **kw)
            err = np.hypot(sol.fn - fn, sol.ft - ft) / scale
            rows.append({"case": f"synthetic {name}", "weight": w,
                         "median_error": float(np.median(err)),
                         "p90_error": float(np.percentile(err, 90)),
                         "median_r2": float(np.nanmedian(sol.r2)),
                         "median_imbalance": float(np.nanmedian(sol.imbalance))})
            print(json.dumps(rows[-1]), flush=True)
    if not args.balance_synthetic_only and DATA.is_dir():
        kw = dict(fsigma=140.0, m_per_px=4.375e-5, field="dark", fit_gain=True)
        centers, radii, contacts = geometry_hopper()
        image = select_channel(read_image(DATA / "PeGS2" / "images" / "test.jpg"), "red")
        fits = fit_disks(image, centers, radii, contacts, **kw)
        for w in args.weights:
            sol = solve_packing(image, centers, radii, contacts, disk_fits=fits,
                                balance_weight=w, **kw)
            rows.append({"case": "PeGS2 test.jpg", "weight": w,
                         "median_r2": float(np.nanmedian(sol.r2)),
                         "median_imbalance": float(np.nanmedian(sol.imbalance)),
                         "fraction_fn_zero": float(np.mean(sol.fn <= 0)),
                         "converged": bool(sol.converged)})
            print(json.dumps(rows[-1]), flush=True)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("section", choices=("synthetic", "pegs", "step09", "hopper", "speed",
                                            "balance", "all"))
    parser.add_argument("--levels", type=float, nargs="+", default=[0.5],
                        help="mean force in units of fsigma * R (about the fringe order)")
    parser.add_argument("--blurs", type=float, nargs="+", default=[1.0],
                        help="synthetic: Gaussian blur of the renders and the model [px]")
    parser.add_argument("--random-packings", type=int, nargs="*", default=[],
                        metavar="SEED", help="synthetic: also fresh random packings")
    parser.add_argument("--geometries", nargs="*", default=[],
                        help="synthetic: only the geometries whose names contain a word")
    parser.add_argument("--fully-loaded", nargs="*", default=[], metavar="SEED:LIGHTEST",
                        help="synthetic: also fully loaded random packings (fully_loaded: "
                             "packing seed, the lightest disk's load in fsigma R), at each "
                             "of --blurs; only these with --geometries none")
    parser.add_argument("--fully-loaded-disks", type=int, default=16,
                        help="synthetic: disks of the fully loaded packings")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--packing-scans", type=int, default=None,
                        help="synthetic: rounds of the packing scan (fit_disks "
                             "packing_scans; default its default, 0: none)")
    from forcetopo import defaults

    parser.add_argument("--no-propagation", action="store_true",
                        help="synthetic: fit_disks without the propagation of known forces")
    parser.add_argument("--starts", type=int, default=defaults.FIT_STARTS,
                        help="pegs: fit_disk starts")
    parser.add_argument("--candidates", type=int, default=defaults.FIT_CANDIDATES,
                        help="pegs: fit_disk candidates")
    parser.add_argument("--hopper", action="store_true",
                        help="synthetic: also the 188-disk test.jpg geometry")
    parser.add_argument("--moved", type=float, nargs="+", default=[1.0, 2.0, 5.0],
                        help="step09: disks moved less than this many pixels count as still")
    parser.add_argument("--soft-balance", type=float, default=10.0,
                        help="hopper: also the joint fit at this balance weight")
    parser.add_argument("--weights", type=float, nargs="+", default=[1e3, 100, 30, 10],
                        help="balance: the joint fit's balance weights")
    parser.add_argument("--balance-synthetic-only", action="store_true",
                        help="balance: skip test.jpg")
    parser.add_argument("--balance-real-only", action="store_true",
                        help="balance: only test.jpg")
    parser.add_argument("--every", type=int, default=4,
                        help="speed: time every N-th disk of test.jpg")
    parser.add_argument("--peer", metavar="DIR",
                        help="speed: also time the forcetopo checkout DIR (a subprocess)")
    parser.add_argument("--import-from", metavar="DIR",
                        help="import forcetopo from the checkout DIR instead of this one")
    parser.add_argument("--json", metavar="FILE", help="write the results as JSON")
    args = parser.parse_args(argv)
    results = {}
    sections = {"synthetic": section_synthetic, "pegs": section_pegs,
                "step09": section_step09, "hopper": section_hopper, "speed": section_speed,
                "balance": section_balance}
    for name, fn in sections.items():
        if args.section in (name, "all"):
            if name != "synthetic" and not DATA.is_dir():
                print(f"{name}: skipped (no {DATA})")
                continue
            results[name] = fn(args)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
