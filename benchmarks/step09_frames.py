"""Solved forces of two consecutive photos, PeGS2's Step09-0001 and Step09-0004: where do they
disagree, and why?

Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``; never committed here)::

    OMP_NUM_THREADS=1 python benchmarks/step09_frames.py --cache step09-frames \\
        --plot docs/photoelastic-step09-frames.png

(about 5 minutes on a loaded 2-core machine; the solves are cached as ``.npz`` files in
``--cache``, so a second run only re-does the comparison).

1. Disks are matched between the frames by nearest centre (one to one on these 29 disks).
   A disk is *unchanged* when it moved less than ``--moved`` pixels and kept its contacts (the
   same matched neighbours and the same number of wall contacts in PeGS2's contact lists of
   both frames). A contact is compared when both of its disks are unchanged.
2. Both frames are solved (green channel, ``fsigma`` 140 N/m, 4.375e-5 m/px, dark field,
   ``fit_gain``, the joint fit, as ``benchmarks/solve.py step09``) three ways:

   - ``own``: each frame with its own PeGS2 contact list and Hough radii (integers, which
     differ by 1 px between the frames on 10 of the 29 disks);
   - ``common_contacts``: both frames with one contact list (the contacts present in both,
     wall contacts matched by disk and direction), each with its own radii;
   - ``common``: the same contacts and one radius per disk (the mean of the two frames'):
     what is left of the disagreement is not contact detection.

3. Causes, per compared contact and disk:

   - fit quality: the R^2 of the two disks in the two frames;
   - fringe-order ambiguity: each unchanged disk of frame 4 is refitted starting from frame
     1's forces (and the other way round); if that fit leaves about the same residual as the
     frame's own fit while its forces differ, the photo does not decide between them;
   - a real change: the photo's own per-disk G^2 (``disk_g2``, the ``analyze`` proxy,
     solver-free) between the frames, against the solved force sums' change, and the RMS
     difference of each disk's two images aligned on its centre; and the contacts whose two
     disks' G^2 changed least.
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
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))

FRAMES = ("0001", "0004")
FSIGMA = 140.0
M_PER_PX = 4.375e-5
SOLVE = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True)


def load_frame(frame):
    """Image (green channel), centres (row, col), radii and PeGS2's contacts of one frame:
    ``pairs`` (disk rows) and ``walls`` ((disk, angle) rows)."""
    from scipy.io import loadmat

    from forcetopo.photo import read_image, select_channel

    parts = loadmat(DATA / "PeGS2" / "contacts" / f"Step09-{frame}_contacts.mat",
                    squeeze_me=True, struct_as_record=False)["particle"]
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in parts])
    radii = np.array([float(p.r) for p in parts])
    id_of = {int(p.id): k for k, p in enumerate(parts)}
    pairs, walls = set(), []
    for k, p in enumerate(parts):
        for j, b in zip(np.atleast_1d(p.neighbours).astype(int),
                        np.atleast_1d(p.betas).astype(float)):
            if j < 0:
                walls.append((k, float(b)))
            elif j in id_of and id_of[j] != k:
                pairs.add(tuple(sorted((k, id_of[j]))))
    image = select_channel(read_image(DATA / "PeGS2" / "images" / f"Step09-{frame}.jpg"),
                           "green")
    return {"image": image, "centers": centers, "radii": radii,
            "pairs": np.array(sorted(pairs), dtype=int).reshape(-1, 2),
            "walls": np.array(walls, dtype=float).reshape(-1, 2)}


def match_frames(a, b):
    """Row of ``b`` of each disk of ``a`` (nearest centre) and the distance [px]."""
    from scipy.spatial import cKDTree

    dist, match = cKDTree(b["centers"]).query(a["centers"])
    if np.unique(match).size != match.size:
        raise SystemExit("the disks of the two frames do not match one to one")
    return match, dist


def neighbour_sets(frame, n):
    """Per disk: the set of its disk neighbours and its number of wall contacts."""
    nb = [set() for _ in range(n)]
    for a, b in frame["pairs"]:
        nb[a].add(int(b))
        nb[b].add(int(a))
    walls = np.bincount(frame["walls"][:, 0].astype(int), minlength=n)
    return nb, walls


def unchanged_disks(f1, f4, match, dist, moved):
    """Disks of frame 1 that moved less than ``moved`` px and kept their contacts."""
    n = dist.size
    nb1, w1 = neighbour_sets(f1, n)
    nb4, w4 = neighbour_sets(f4, n)
    back = np.empty(n, dtype=int)
    back[match] = np.arange(n)
    same = np.array([nb1[k] == {int(back[q]) for q in nb4[match[k]]} and w1[k] == w4[match[k]]
                     for k in range(n)])
    return (dist < moved) & same, same


def common_contacts(f1, f4, match):
    """Contacts present in both frames, in frame 1's rows: disk pairs, and wall contacts of
    the same disk within 0.3 rad; returned as frame-1 and frame-4 (pairs, walls)."""
    back = np.empty(match.size, dtype=int)
    back[match] = np.arange(match.size)
    p4 = {tuple(sorted((int(back[a]), int(back[b])))) for a, b in f4["pairs"]}
    pairs1 = np.array([p for p in map(tuple, f1["pairs"]) if p in p4], dtype=int).reshape(-1, 2)
    walls1, walls4 = [], []
    for k, ang in f1["walls"]:
        k = int(k)
        cand = f4["walls"][f4["walls"][:, 0] == match[k]]
        if cand.size:
            d = np.abs(np.angle(np.exp(1j * (cand[:, 1] - ang))))
            q = int(np.argmin(d))
            if d[q] < 0.3:
                walls1.append((k, ang))
                walls4.append((int(match[k]), float(cand[q, 1])))
    walls1 = np.array(walls1, dtype=float).reshape(-1, 2)
    walls4 = np.array(walls4, dtype=float).reshape(-1, 2)
    return (pairs1, walls1), (match[pairs1].reshape(-1, 2), walls4)


def solve_frame(frame_data, pairs, walls, radii, cache: Path, name: str):
    """Solve one frame (cached in ``cache/name.npz``): per contact i, j, fn, ft; per disk the
    joint fit's r2 and the per-disk fits' forces."""
    from forcetopo.photo.solve.packing_fit import contact_list, solve_packing

    path = cache / f"{name}.npz"
    if path.exists():
        with np.load(path, allow_pickle=False) as z:
            return {k: z[k] for k in z.files}
    contacts = contact_list(frame_data["centers"], radii, pairs=pairs, boundary=walls)
    t0 = time.perf_counter()
    sol = solve_packing(frame_data["image"], frame_data["centers"], radii, contacts, **SOLVE)
    seconds = time.perf_counter() - t0
    out = {"i": contacts.i, "j": contacts.j, "angle": contacts.angle, "fn": sol.fn,
           "ft": sol.ft, "r2": sol.r2, "rms": sol.rms, "gain": sol.gain,
           "offset": sol.offset, "radii": np.asarray(radii, float),
           "seconds": np.array(seconds)}
    cache.mkdir(parents=True, exist_ok=True)
    np.savez(path, **out)
    print(f"solved {name} in {seconds:.0f} s", flush=True)
    return out


def contact_index(sol):
    """(disk, disk) -> contact row for disk pairs, (disk, -1, k) for walls in order."""
    index = {}
    for k, (a, b) in enumerate(zip(sol["i"], sol["j"])):
        if b >= 0:
            index[(int(min(a, b)), int(max(a, b)))] = k
    return index


def compare_contacts(s1, s4, match, keep):
    """Per-contact |F| of both frames on the disk-disk contacts whose disks are ``keep``."""
    idx4 = contact_index(s4)
    rows = []
    for k, (a, b) in enumerate(zip(s1["i"], s1["j"])):
        if b < 0 or not (keep[a] and keep[b]):
            continue
        a4, b4 = int(match[a]), int(match[b])
        k4 = idx4.get((min(a4, b4), max(a4, b4)))
        if k4 is None:
            continue
        rows.append((k, k4, int(a), int(b)))
    rows = np.array(rows, dtype=int).reshape(-1, 4)
    f1 = np.hypot(s1["fn"][rows[:, 0]], s1["ft"][rows[:, 0]])
    f4 = np.hypot(s4["fn"][rows[:, 1]], s4["ft"][rows[:, 1]])
    return rows, f1, f4


def agreement(f1, f4):
    from scipy.stats import pearsonr, spearmanr

    if f1.size < 3:
        return {"contacts": int(f1.size)}
    scale = 0.5 * (f1.mean() + f4.mean())
    diff = np.abs(f1 - f4) / scale
    return {"contacts": int(f1.size), "median_rel_diff": float(np.median(diff)),
            "p90_rel_diff": float(np.percentile(diff, 90)),
            "pearson": float(pearsonr(f1, f4)[0]),
            "spearman": float(spearmanr(f1, f4).statistic)}


def disk_force_sums(sol, n):
    """Sum of |F| over each disk's contacts (walls included) [N]."""
    mag = np.hypot(sol["fn"], sol["ft"])
    pair = sol["j"] >= 0
    return np.bincount(sol["i"], mag, n) + np.bincount(sol["j"][pair], mag[pair], n)


def cross_fits(f_from, s_from, f_to, s_to, match_to, disks, name):
    """Refit the disks of ``f_to`` (rows ``match_to[disks]``) starting only from the forces of
    ``s_from``; returns per disk (rms of its own joint fit, rms of the cross-started fit, the
    relative change of the summed |F| the cross fit keeps)."""
    from forcetopo.photo.solve.packing_fit import ContactList, fit_disk

    out = []
    c_from = ContactList(s_from["i"], s_from["j"], s_from["angle"])
    c_to = ContactList(s_to["i"], s_to["j"], s_to["angle"])
    for d in disks:
        q = int(match_to[d])
        idx_f, ang_f = c_from.of_disk(int(d))
        idx_t, ang_t = c_to.of_disk(q)
        if idx_t.size < 2 or idx_f.size != idx_t.size:
            continue
        # pair the contacts by direction
        order = [int(np.argmin(np.abs(np.angle(np.exp(1j * (ang_f - a)))))) for a in ang_t]
        if len(set(order)) != len(order):
            continue
        start = np.vstack([s_from["fn"][idx_f][order], s_from["ft"][idx_f][order]])
        common = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="dark", fit_gain=True,
                      gain=float(s_to["gain"][q]), offset=float(s_to["offset"][q]))
        own = fit_disk(f_to["image"], f_to["centers"][q], s_to["radii"][q], ang_t,
                       start=np.vstack([s_to["fn"][idx_t], s_to["ft"][idx_t]]), starts=0,
                       **common)
        cross = fit_disk(f_to["image"], f_to["centers"][q], s_to["radii"][q], ang_t,
                         start=start, starts=0, **common)
        f_own = float(np.sum(np.hypot(own.fn, own.ft)))
        f_cross = float(np.sum(np.hypot(cross.fn, cross.ft)))
        out.append({"direction": name, "disk": int(d), "rms_own": own.rms,
                    "rms_cross": cross.rms, "r2_own": own.r2, "r2_cross": cross.r2,
                    "force_own": f_own, "force_cross": f_cross,
                    "start_force": float(np.sum(np.hypot(*start)))})
    return out


def image_change(f1, f4, match, radius=0.8):
    """Per disk of frame 1: RMS of (frame 4 shifted by the disk's displacement - frame 1) over
    the pixels within ``radius`` of its radius, relative to the standard deviation of frame
    1 there (about 0.2 for a disk that only moved: JPEG noise; 1.4 for unrelated fringes)."""
    from scipy.ndimage import map_coordinates

    out = np.empty(match.size)
    for d in range(match.size):
        c1, c4 = f1["centers"][d], f4["centers"][match[d]]
        r = radius * f1["radii"][d]
        lo = np.floor(c1 - r).astype(int)
        rows, cols = np.mgrid[lo[0]:int(np.ceil(c1[0] + r)) + 1,
                              lo[1]:int(np.ceil(c1[1] + r)) + 1]
        inside = (rows - c1[0]) ** 2 + (cols - c1[1]) ** 2 <= r * r
        rows, cols = rows[inside], cols[inside]
        a = f1["image"][rows, cols]
        b = map_coordinates(f4["image"], [rows + (c4[0] - c1[0]), cols + (c4[1] - c1[1])],
                            order=1)
        out[d] = float(np.sqrt(np.mean((b - a) ** 2)) / np.std(a))
    return out


def photo_g2(frame):
    from forcetopo.photo import disk_g2

    return disk_g2(frame["image"], frame["centers"], frame["radii"], field="dark")


def plot(path, f1, f4, photo_change, r2min, diff, g2_change, force_change):
    from _common import png_figure

    with png_figure(path, 1, 3, figsize=(12, 3.6)) as (fig, ax):
        sc = ax[0].scatter(f1, f4, c=photo_change, cmap="magma_r", vmin=0, vmax=0.6, s=22)
        top = 1.05 * max(f1.max(), f4.max())
        ax[0].plot([0, top], [0, top], "k:", lw=1)
        ax[0].set(xlabel="|F| frame 0001 [N]", ylabel="|F| frame 0004 [N]",
                  title="contacts of unchanged disks")
        fig.colorbar(sc, ax=ax[0], label="larger |Δ log G²| of its disks")
        ax[1].scatter(g2_change, force_change, s=18)
        ax[1].axhline(0, color="k", ls=":", lw=1)
        ax[1].axvline(0, color="k", ls=":", lw=1)
        ax[1].set(xlabel="log(G² 0004 / G² 0001): the photo",
                  ylabel="log(ΣF 0004 / ΣF 0001): solved", title="per unchanged disk")
        ax[2].scatter(r2min, diff, s=18)
        ax[2].set(xlabel="min R² of the contact's disks (both frames)",
                  ylabel="|ΔF| / mean F", title="disagreement against fit quality")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cache", type=Path, default=Path("step09-frames"),
                   help="directory of the cached solves (default ./step09-frames)")
    p.add_argument("--moved", type=float, nargs="+", default=[1.0, 2.0, 3.0, 5.0],
                   help="displacement thresholds [px] for 'unchanged'")
    p.add_argument("--cross-moved", type=float, default=3.0,
                   help="threshold of the disks refitted from the other frame [px]")
    p.add_argument("--g2-change", type=float, nargs="+", default=[0.1, 0.2],
                   help="|log G^2 change| below which a disk's photo counts as unchanged")
    p.add_argument("--plot", type=Path, help="PNG of the comparison")
    args = p.parse_args(argv)
    if not DATA.is_dir():
        raise SystemExit(f"no photo data at {DATA}")
    f1, f4 = (load_frame(f) for f in FRAMES)
    match, dist = match_frames(f1, f4)
    n = dist.size
    results = {"median_displacement_px": float(np.median(dist)),
               "radius_changes_px": int(np.count_nonzero(f4["radii"][match] != f1["radii"]))}
    _, kept = unchanged_disks(f1, f4, match, dist, math.inf)
    results["disks_kept_contacts"] = int(kept.sum())

    own1 = solve_frame(f1, f1["pairs"], f1["walls"], f1["radii"], args.cache, "own-0001")
    own4 = solve_frame(f4, f4["pairs"], f4["walls"], f4["radii"], args.cache, "own-0004")
    (pairs1, walls1), (pairs4, walls4) = common_contacts(f1, f4, match)
    radii = 0.5 * (f1["radii"] + f4["radii"][match])
    radii4 = np.empty(n)
    radii4[match] = radii
    com1 = solve_frame(f1, pairs1, walls1, radii, args.cache, "common-0001")
    com4 = solve_frame(f4, pairs4, walls4, radii4, args.cache, "common-0004")
    # common contacts with each frame's own radii: which of the two differences matters
    cr1 = solve_frame(f1, pairs1, walls1, f1["radii"], args.cache, "contacts-0001")
    cr4 = solve_frame(f4, pairs4, walls4, f4["radii"], args.cache, "contacts-0004")
    results["contacts"] = {"own_0001": int(own1["i"].size), "own_0004": int(own4["i"].size),
                           "common": int(com1["i"].size)}
    results["median_r2"] = {k: float(np.nanmedian(s["r2"])) for k, s in
                            (("own_0001", own1), ("own_0004", own4), ("common_0001", com1),
                             ("common_0004", com4))}

    table = []
    for moved in args.moved:
        keep, _ = unchanged_disks(f1, f4, match, dist, moved)
        row = {"moved_below_px": moved, "disks": int(keep.sum())}
        for name, (s1, s4) in (("own", (own1, own4)), ("common_contacts", (cr1, cr4)),
                               ("common", (com1, com4))):
            _, a, b = compare_contacts(s1, s4, match, keep)
            row[name] = agreement(a, b)
        # without the "kept contacts" condition, as benchmarks/solve.py step09
        still = dist < moved
        _, a, b = compare_contacts(own1, own4, match, still)
        row["own_moved_only"] = agreement(a, b)
        table.append(row)
    results["agreement"] = table

    keep, _ = unchanged_disks(f1, f4, match, dist, args.cross_moved)
    rows, a, b = compare_contacts(com1, com4, match, keep)
    r2min = np.minimum.reduce([com1["r2"][rows[:, 2]], com1["r2"][rows[:, 3]],
                               com4["r2"][match[rows[:, 2]]], com4["r2"][match[rows[:, 3]]]])
    diff = np.abs(a - b) / (0.5 * (a.mean() + b.mean()))
    from scipy.stats import spearmanr

    good = r2min >= np.median(r2min)
    results["by_fit_quality"] = {
        "spearman_diff_vs_min_r2": float(spearmanr(diff, r2min).statistic),
        "median_rel_diff_better_half": float(np.median(diff[good])),
        "median_rel_diff_worse_half": float(np.median(diff[~good])),
        "median_min_r2": float(np.median(r2min))}

    disks = np.flatnonzero(keep)
    back = np.empty(n, dtype=int)
    back[match] = np.arange(n)
    cross = cross_fits(f1, com1, f4, com4, match, disks, "0001->0004")
    cross += cross_fits(f4, com4, f1, com1, back, match[disks], "0004->0001")
    if cross:
        rel_f = np.array([abs(c["force_cross"] - c["force_own"]) / c["force_own"]
                          for c in cross])
        rel_r = np.array([c["rms_cross"] / c["rms_own"] for c in cross])
        results["cross_fits"] = {
            "disks": len(cross),
            "median_force_change": float(np.median(rel_f)),
            "share_force_change_above_10pct": float(np.mean(rel_f > 0.1)),
            "share_of_those_within_5pct_rms": float(np.mean(rel_r[rel_f > 0.1] < 1.05))
            if np.any(rel_f > 0.1) else None,
            "median_rms_ratio": float(np.median(rel_r))}

    g1 = photo_g2(f1)
    g4 = photo_g2(f4)[match]
    s1 = disk_force_sums(com1, n)
    s4 = disk_force_sums(com4, n)[match]
    ok = keep & (g1 > 0) & (g4 > 0) & (s1 > 0) & (s4 > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_g2 = np.log(g4 / g1)
    g2_change = log_g2[ok]
    force_change = np.log(s4[ok] / s1[ok])
    change = image_change(f1, f4, match)
    results["real_change"] = {
        "disks": int(ok.sum()),
        "median_image_change": float(np.median(change[keep])),
        "median_abs_log_g2_change": float(np.median(np.abs(g2_change))),
        "median_abs_log_force_change": float(np.median(np.abs(force_change))),
        "spearman_g2_change_vs_force_change": float(spearmanr(g2_change,
                                                              force_change).statistic),
        "slope_log_force_on_log_g2": float(np.polyfit(g2_change, force_change, 1)[0]),
        "spearman_image_change_vs_abs_force_change": float(spearmanr(
            change[ok], np.abs(force_change)).statistic)}
    # contacts whose two disks' photos changed least (|d log G^2| below the threshold)
    pair_change = np.maximum(np.abs(log_g2[rows[:, 2]]), np.abs(log_g2[rows[:, 3]]))
    pair_change = np.where(np.isfinite(pair_change), pair_change, np.inf)
    for limit in args.g2_change:
        sel = pair_change < limit
        results.setdefault("photo_unchanged", []).append(
            {"max_abs_log_g2_change": limit, **agreement(a[sel], b[sel])})
    print(json.dumps(results, indent=1))
    if args.plot:
        plot(args.plot, a, b, np.where(np.isfinite(pair_change), pair_change, 1.0), r2min, diff,
             g2_change, force_change)
        print(f"wrote {args.plot}")
    return results


if __name__ == "__main__":
    main()
