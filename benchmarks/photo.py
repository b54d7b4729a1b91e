"""Validation of the per-disk G^2 force proxy and of Hough disk detection on real photos.

Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``; see its README, never
committed here) and prints:

1. Hough detection against the reference centres (PeGS2 test.jpg and Step09-0001, the two
   Gsq_Method photos): found, matched within 0.2 r, recall, spurious fraction.
2. Spearman rank correlation of the per-disk G^2 with the solved contact forces of the two
   Gsq_Method light-field photos, forcetopo (defaults, reference and Hough disks) against the
   g2 stored by Gsq_Method, and of forcetopo against PeGS2's stored g2 on Step09-0001.
3. A sensitivity table (channel, blur, clip, interior, statistic).

With ``--plots DIR`` it also writes the scatter plots (small PNGs) used in
``docs/photoelastic.md``. Run by hand::

    python benchmarks/photo.py --plots docs/            # about a minute
    python benchmarks/photo.py --no-hopper              # skip the 21-megapixel test.jpg

Targets (solved forces): the per-disk sum of the contact-force magnitudes, i.e. the row sums
of ``*_joAdjacencyAbs.dlm`` (particle-particle contacts only, each the mean of the two disks'
fits; failed fits dropped) and, as a second view, the sum of |forces| over all contacts of
each disk in ``*_solved.mat`` (``pres.forces``, walls included, each disk's own fit).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout
DATA = Path(os.environ.get("FORCETOPO_PHOTO_DATA",
                           HERE.parents[1] / "shared" / "data" / "photoelastic"))

GSQ = {
    "fixed_condition": ("Gsq_Method/fixed_condition", "image", (28, 42)),
    "multi-points-compress": ("Gsq_Method/multi-points-compress", "Image", (33, 44)),
}


def _loadmat(path, key):
    from scipy.io import loadmat

    return loadmat(path, squeeze_me=True, struct_as_record=False)[key]


def load_gsq(name):
    """Photo, reference disks (0-based (row, col), r), stored g2 and the two force targets."""
    from forcetopo.photo import read_image

    folder, stem, radius_range = GSQ[name]
    base = DATA / folder
    particles = _loadmat(base / f"{stem}_preprocessing.mat", "particle")
    solved = _loadmat(base / f"{stem}_solved.mat", "pres")
    adjacency = np.loadtxt(base / f"{stem}_solved.mat-joAdjacencyAbs.dlm", delimiter=",")
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in particles])  # 1-based MATLAB x, y
    radii = np.array([float(p.r) for p in particles])
    return {
        "image": read_image(base / f"{stem}.jpg"),
        "centers": centers,
        "radii": radii,
        "stored_g2": np.array([float(p.g2) for p in particles]),
        "force_dlm": adjacency.sum(axis=1),
        "force_all": np.array([np.abs(np.atleast_1d(p.forces)).sum() for p in solved]),
        "radius_range": radius_range,
    }


def load_step09():
    from forcetopo.photo import read_centers, read_image

    image = read_image(DATA / "PeGS2" / "images" / "Step09-0001.jpg")
    centers, radii = read_centers(DATA / "PeGS2" / "particles" / "Step09-0001_centers.txt",
                                  shape=image.shape[:2])
    particles = _loadmat(DATA / "PeGS2" / "contacts" / "Step09-0001_contacts.mat", "particle")
    return {"image": image, "centers": centers, "radii": radii,
            "stored_g2": np.array([float(p.g2) for p in particles]),
            "stored_r": np.array([float(p.r) for p in particles])}


def spearman(a, b):
    from scipy.stats import spearmanr

    return float(spearmanr(a, b)[0])


def paired_bootstrap(a, b, target, *, n=2000, seed=0):
    """95 % interval of ``spearman(a, target) - spearman(b, target)`` over disks resampled
    with replacement (the same resample for both)."""
    from scipy.stats import rankdata

    rng = np.random.default_rng(seed)
    diffs = []
    for _ in range(n):
        k = rng.integers(0, len(target), len(target))
        t = rankdata(target[k])
        if np.ptp(t) == 0:
            continue
        ra, rb = rankdata(a[k]), rankdata(b[k])
        diffs.append(np.corrcoef(ra, t)[0, 1] - np.corrcoef(rb, t)[0, 1])
    return tuple(np.quantile(diffs, [0.025, 0.975]))


def hough_table(include_hopper):
    from forcetopo.photo import detect_disks, match_disks, read_centers, read_image, \
        select_channel

    cases = [("PeGS2 Step09-0001", "PeGS2/images/Step09-0001.jpg",
              "PeGS2/particles/Step09-0001_centers.txt", "red", (45, 80))]
    if include_hopper:
        cases.append(("PeGS2 test.jpg", "PeGS2/images/test.jpg",
                      "PeGS2/particles/test_centers.txt", "red", (110, 155)))
    print("\n1. Hough detection (detect_disks defaults, sensitivity 0.8), match within 0.2 r")
    print(f"{'photo':28s} {'channel':9s} {'radii':>9s} {'ref':>4s} {'found':>5s} "
          f"{'matched':>7s} {'recall':>7s} {'spurious':>8s} {'time s':>6s}")
    rows = []
    for label, photo, ref, channel, rr in cases:
        image = read_image(DATA / photo)
        centers, radii = read_centers(DATA / ref, shape=image.shape[:2])
        t0 = time.perf_counter()
        found, _ = detect_disks(select_channel(image, channel), radius_range=rr)
        dt = time.perf_counter() - t0
        rows.append((label, channel, rr, centers, radii, found, dt))
    for name in GSQ:
        g = load_gsq(name)
        t0 = time.perf_counter()
        found, _ = detect_disks(select_channel(g["image"], "luminance"),
                                radius_range=g["radius_range"])
        dt = time.perf_counter() - t0
        rows.append((f"Gsq {name}", "luminance", g["radius_range"], g["centers"], g["radii"],
                     found, dt))
    for label, channel, rr, centers, radii, found, dt in rows:
        m = match_disks(found, centers, radii, tolerance=0.2)
        print(f"{label:28s} {channel:9s} {rr[0]:>4g}:{rr[1]:<4g} {m.n_reference:4d} "
              f"{m.n_found:5d} {m.n_matched:7d} {m.recall:7.3f} {1 - m.precision:8.3f} "
              f"{dt:6.2f}")


def proxy(image, centers, radii, *, channel="luminance", **kw):
    from forcetopo.photo import disk_g2, select_channel

    return disk_g2(select_channel(image, channel), centers, radii, **kw)


def hough_disks(g):
    """Hough disks of a Gsq photo, matched to the reference (returns found disks and, for each
    reference disk, the index of its match or -1)."""
    from forcetopo.photo import detect_disks, match_disks, select_channel

    found, fr = detect_disks(select_channel(g["image"], "luminance"),
                             radius_range=g["radius_range"])
    m = match_disks(found, g["centers"], g["radii"], tolerance=0.2)
    of_ref = np.full(g["radii"].shape[0], -1)
    of_ref[m.pairs[:, 1]] = m.pairs[:, 0]
    return found, fr, of_ref


def validation(plots):
    print("\n2. Spearman rank correlation of per-disk G^2 with the solved forces")
    print("   (F_dlm: row sums of *_joAdjacencyAbs.dlm; F_all: sum |pres.forces| incl. walls)")
    print(f"{'photo':24s} {'proxy':44s} {'n':>3s} {'F_dlm':>6s} {'F_all':>6s}")
    results = {}
    for name in GSQ:
        g = load_gsq(name)
        ours = proxy(g["image"], g["centers"], g["radii"])
        found, fr, of_ref = hough_disks(g)
        hough = proxy(g["image"], found, fr)
        ok = of_ref >= 0
        lines = [
            ("stored g2 (Gsq_Method, *_preprocessing.mat)", g["stored_g2"], slice(None)),
            ("forcetopo, reference disks", ours, slice(None)),
            ("forcetopo, sum instead of mean", proxy(g["image"], g["centers"], g["radii"],
                                                      statistic="sum"), slice(None)),
            ("forcetopo, no clip (clip=1)", proxy(g["image"], g["centers"], g["radii"],
                                                  clip=1.0), slice(None)),
            ("forcetopo, no blur, no clip", proxy(g["image"], g["centers"], g["radii"],
                                                  clip=1.0, blur=0.0), slice(None)),
            (f"forcetopo, Hough disks ({ok.sum()} matched)", hough[of_ref[ok]], ok),
            ("stored g2 on the same matched disks", g["stored_g2"][ok], ok),
        ]
        for label, values, sel in lines:
            fd, fa = g["force_dlm"][sel], g["force_all"][sel]
            print(f"{name:24s} {label:44s} {len(values):3d} {spearman(values, fd):6.3f} "
                  f"{spearman(values, fa):6.3f}")
        lo, hi = paired_bootstrap(ours, g["stored_g2"], g["force_dlm"])
        print(f"{name:24s} rho(ours) - rho(stored) vs F_dlm, 95 % paired bootstrap: "
              f"[{lo:+.3f}, {hi:+.3f}]")
        results[name] = (g, ours)
    s = load_step09()
    ours_sum = proxy(s["image"], s["centers"], s["radii"], channel="green", statistic="sum")
    ours_mean = proxy(s["image"], s["centers"], s["radii"], channel="green")
    area = np.pi * (s["stored_r"] - 1.0) ** 2  # PeGS sums over the pixels within r - 1
    plain = proxy(s["image"], s["centers"], s["radii"], channel="green", statistic="sum",
                  clip=1.0, blur=0.0)
    print("\n   PeGS2 Step09-0001 (dark field, green channel) against PeGS2's stored g2:")
    print(f"   forcetopo sum vs stored g2:                     "
          f"{spearman(ours_sum, s['stored_g2']):.3f}")
    print(f"   forcetopo mean vs stored g2 / (pi (r-1)^2):     "
          f"{spearman(ours_mean, s['stored_g2'] / area):.3f}")
    print(f"   forcetopo sum, no blur, no clip vs stored g2:   "
          f"{spearman(plain, s['stored_g2']):.3f}")
    holdout()
    if plots:
        scatter(results, s, ours_sum, plots)


def holdout():
    """Gsq_Method static_verification/IMG_0765: not used to choose anything. Its stored g2 is
    all 0 (not computed) and only about half the disks were detected, so the per-disk force
    sums miss the contacts with undetected neighbours."""
    from forcetopo.photo import read_image

    base = DATA / "Gsq_Method" / "static_verification"
    if not base.is_dir():
        return
    particles = _loadmat(base / "IMG_0765_preprocessing.mat", "particle")
    force = np.loadtxt(base / "IMG_0765_solved.mat-joAdjacencyAbs.dlm", delimiter=",").sum(1)
    centers = np.array([[p.y - 1.0, p.x - 1.0] for p in particles])
    radii = np.array([float(p.r) for p in particles])
    image = read_image(base / "IMG_0765.jpg")
    print(f"\n   Hold-out: Gsq static_verification/IMG_0765 ({len(radii)} disks, r "
          f"{radii.min():g}-{radii.max():g} px; stored g2 all zero), Spearman with F_dlm:")
    for label, kw in (("forcetopo defaults (mean)", {}), ("sum", {"statistic": "sum"}),
                      ("no clip", {"clip": 1.0}), ("no blur, no clip",
                                                   {"clip": 1.0, "blur": 0.0})):
        print(f"   {label:28s} {spearman(proxy(image, centers, radii, **kw), force):.3f}")


def sensitivity():
    print("\n3. Sensitivity (reference disks; Spearman with F_dlm / F_all); defaults marked *")
    data = {name: load_gsq(name) for name in GSQ}
    s = load_step09()
    header = (f"{'channel':9s} {'blur':>4s} {'clip':>4s} {'int.':>4s} {'stat':4s}   "
              f"{'fixed F_dlm':>11s} {'F_all':>6s}   {'multi F_dlm':>11s} {'F_all':>6s}   "
              f"{'Step09 vs PeGS2':>15s}")
    print(header)
    grid = itertools.chain(
        ((c, 2.0, 0.5, 0.9, "mean") for c in ("luminance", "red", "green", "blue")),
        (("luminance", b, 0.5, 0.9, "mean") for b in (0.0, 1.0, 3.0)),
        (("luminance", 2.0, q, 0.9, "mean") for q in (0.3, 0.7, 0.9, 1.0)),
        (("luminance", 2.0, 0.5, i, "mean") for i in (1.0, 0.8, 0.7)),
        (("luminance", 2.0, 0.5, 0.9, "sum"),),
    )
    for channel, blur, clip, interior, stat in grid:
        cells = []
        for g in data.values():
            v = proxy(g["image"], g["centers"], g["radii"], channel=channel, blur=blur,
                      clip=clip, interior=interior, statistic=stat)
            cells += [spearman(v, g["force_dlm"]), spearman(v, g["force_all"])]
        v = proxy(s["image"], s["centers"], s["radii"], channel="green", blur=blur,
                  clip=clip, interior=interior, statistic="sum")
        star = "*" if (channel, blur, clip, interior, stat) == ("luminance", 2.0, 0.5, 0.9,
                                                                 "mean") else " "
        print(f"{channel:9s} {blur:4g} {clip:4g} {interior:4g} {stat:4s} {star} "
              f"{cells[0]:11.3f} {cells[1]:6.3f}   {cells[2]:11.3f} {cells[3]:6.3f}   "
              f"{spearman(v, s['stored_g2']):15.3f}")


def scatter(results, step09, ours_sum, directory):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from forcetopo.raster import atomic_write

    os.makedirs(directory, exist_ok=True)
    fig = Figure(figsize=(8.4, 5.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    for col, (name, (g, ours)) in enumerate(results.items()):
        for row, (values, label) in enumerate(((ours, "forcetopo $G^2$ (mean, luminance)"),
                                               (g["stored_g2"], "Gsq_Method stored g2"))):
            ax = axes[row, col]
            ax.scatter(g["force_dlm"], values, s=12, color="C0", label=r"$F_{dlm}$")
            ax.set_title(f"{name}: Spearman {spearman(values, g['force_dlm']):.2f}",
                         fontsize="small")
            ax.set_xlabel("sum of solved contact forces (dlm rows)", fontsize="small")
            ax.set_ylabel(label, fontsize="small")
            ax.tick_params(labelsize="x-small")
    path = Path(directory) / "photoelastic-gsq-scatter.png"
    with atomic_write(path) as f:
        fig.savefig(f, format="png", dpi=80)
    print(f"   wrote {path} ({path.stat().st_size // 1024} kB)")
    fig = Figure(figsize=(4.2, 3.4), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.scatter(step09["stored_g2"], ours_sum, s=14, c=step09["stored_r"], cmap="viridis")
    ax.set_xlabel("PeGS2 stored g2 (sum)", fontsize="small")
    ax.set_ylabel(r"forcetopo $\sum G^2$ (green)", fontsize="small")
    ax.set_title(f"Step09-0001: Spearman {spearman(ours_sum, step09['stored_g2']):.2f} "
                 "(colour: r)", fontsize="small")
    ax.tick_params(labelsize="x-small")
    path = Path(directory) / "photoelastic-step09-scatter.png"
    with atomic_write(path) as f:
        fig.savefig(f, format="png", dpi=80)
    print(f"   wrote {path} ({path.stat().st_size // 1024} kB)")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--plots", metavar="DIR", help="write the scatter plots into DIR")
    p.add_argument("--no-hopper", action="store_true",
                   help="skip Hough detection on the 21-megapixel PeGS2 test.jpg")
    args = p.parse_args(argv)
    if not DATA.is_dir():
        print(f"photo data not found at {DATA}; set FORCETOPO_PHOTO_DATA", file=sys.stderr)
        return 1
    hough_table(not args.no_hopper)
    validation(args.plots)
    sensitivity()
    return 0


if __name__ == "__main__":
    sys.exit(main())
