"""Real photos solved whole (``forcetopo.solve_photo``: contacts and walls from the photo) for
each variant of the stress model: median R² per photo, the blur used, CPU seconds, the top and
bottom wall totals, and where the data holds PeGS's solved forces, on how many disks our fit
leaves a smaller residual on the photo than PeGS's forces.

Reads ``../shared/data/photoelastic`` (or ``$FORCETOPO_PHOTO_DATA``; never committed here)::

    OMP_NUM_THREADS=1 python benchmarks/solve_real.py                 # the defaults, every photo
    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --raw --photos step09-0001 test.jpg
    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --widths 0 0.1 --decays 0 1
    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --photos step09-0001 --background on
    OMP_NUM_THREADS=1 python benchmarks/solve_real.py --photos gsq-fixed --refine-centers
    python benchmarks/solve_real.py --pegs-diagnosis     # PeGS's forces on its photos

Photos and optics (``docs/solve.md``): PeGS2 Step09-0001 and -0004 (PeGS2's centres, green,
fσ 140 N/m, 4.375e-5 m/px), test.jpg (PeGS2's centres, red, the same optics), Gsq_Method
fixed_condition and multi-points-compress (centres of their ``*_preprocessing.mat``, green,
fσ 390.08 N/m, 0.01/66.5 and 0.01/76 m/px); dark field on the PeGS2 photos, light on the
Gsq ones; the blur, the gain and the background as the defaults choose them (``auto``:
camera photos), unless ``--blur`` or ``--no-auto`` (blur 0, gain and offset fitted, no
background: the previous defaults of this benchmark) say otherwise; ``--background on|off``
fits each disk's background (gradient and radial term) or not, whatever the field.
``--balance-weight``, ``--packing-balance``, ``--areal-weight``: the joint fit's balance
(each disk's, the whole packing's, the disks' weight per face area [N/m²]).
``--refine-centers``: each loaded disk's centre refined on its fringes and the packing
solved again, up to two rounds (``SolveOptions.refine_centers=True``; the default ``auto``
does one round on the worst-fitting disks of light-field camera photos,
``--no-refine-centers`` none). ``--edge-centers auto|on|off``: the given
centres refined on the disks' own edges before the fit (``SolveOptions.edge_centers``).
``--raw``: no centres, the disks found in the photo (``detect_channel`` red on the Step09
frames). ``--widths``: contact half-widths (fraction of the radius,
``SolveOptions.contact_width``; ``auto``, the default, measures it on the fringes and with
``--blur auto`` refines the blur there); ``--decays``: white-light fading of the fringe contrast
(``SolveOptions.fringe_decay``); every pair is run.

PeGS's forces (``*_solved.mat``, ``pres``: ``forces``, ``alphas``, ``betas``) are drawn with
forcetopo's forward model, blurred like ours, with a gain, an offset and a linear background
regressed per disk on the same pixels (within 0.9 r), under both angle conventions (the
better kept); a disk counts for us when our residual sum of squares there is the smaller.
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


PEGS_SOLVED = {"gsq-fixed": ("fixed_condition", "image"),
               "gsq-multi": ("multi-points-compress", "Image")}


def photos(tmp, raw=False):
    pe = DATA / "PeGS2"
    step = dict(channel="green", fsigma=140.0, m_per_px=4.375e-5, field="dark")
    gsq = DATA / "Gsq_Method"
    table = {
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
    if raw:
        for name, (path, kw) in table.items():
            kw.pop("centers")
            if name.startswith("step09"):
                kw["detect_channel"] = "red"
    return table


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


def net_wall_force(sol):
    """Sum ``(Fx, Fy)`` [N] of every boundary contact's force on the disks (rows down): the
    packing's balance asks for ``(0, -W)``, ``W`` the disks' weight if the photo is of a
    vertical packing."""
    c = sol.contacts
    wall = c.j < 0
    a = c.angle[wall]
    fx = -sol.fn[wall] * np.cos(a) - sol.ft[wall] * np.sin(a)
    fy = -sol.fn[wall] * np.sin(a) + sol.ft[wall] * np.cos(a)
    return float(fx.sum()), float(fy.sum())


def pegs_wins(ps, folder, stem, shown_only=False):
    """Disks (of those PeGS solved, matched to ours within half a radius) where our fit's
    residual on the photo is below that of PeGS's stored forces: ``(wins, count)``; with
    ``shown_only``, on the pixels the photo shows (those behind the box's frame or beyond a
    wall, which our fit leaves out, left out of both residuals)."""
    from scipy import ndimage as ndi
    from scipy.io import loadmat

    from forcetopo.photo.render.stress import fringe_intensity, stress_difference
    from forcetopo.photo.solve.packing_fit import model_image

    mat = DATA / "Gsq_Method" / folder / f"{stem}_solved.mat"
    if not mat.exists():
        return 0, 0
    parts = loadmat(mat, squeeze_me=True, struct_as_record=False)["pres"]
    o, s = ps.options, ps.solution
    ours = model_image(ps.intensity.shape, ps.centers, ps.radii, ps.contacts, s.fn, s.ft,
                       fsigma=o.fsigma, m_per_px=o.m_per_px, field=ps.field, blur=ps.blur,
                       gain=s.gain, offset=s.offset, contact_width=ps.contact_width,
                       fringe_decay=o.fringe_decay, background=s.background)
    image = ps.intensity
    if shown_only:  # both fits judged on the pixels the photo shows (not behind the frame)
        from forcetopo.photo.solve.hidden import frame_edges, mark_hidden

        image, _ = mark_hidden(image, ps.centers, ps.radii, list(ps.walls) + frame_edges(
            image, ps.centers, ps.radii, ps.walls))
    wins = count = 0
    for p in np.atleast_1d(parts):
        forces = np.atleast_1d(p.forces).astype(float)
        betas = np.atleast_1d(p.betas).astype(float)
        alphas = np.atleast_1d(p.alphas).astype(float)
        if int(p.z) < 1 or forces.size != betas.size or not np.all(np.isfinite(forces)):
            continue
        cy, cx = float(p.y) - 1.0, float(p.x) - 1.0
        k = int(np.argmin(np.hypot(ps.centers[:, 0] - cy, ps.centers[:, 1] - cx)))
        if np.hypot(*(ps.centers[k] - (cy, cx))) > 0.5 * ps.radii[k]:
            continue
        r = float(ps.radii[k])
        m = int(np.ceil(1.2 * r))
        r0, c0 = int(round(cy)) - m, int(round(cx)) - m
        if r0 < 0 or c0 < 0 or r0 + 2 * m + 1 > image.shape[0] or \
                c0 + 2 * m + 1 > image.shape[1]:
            continue
        yy, xx = np.mgrid[r0:r0 + 2 * m + 1, c0:c0 + 2 * m + 1].astype(float)
        dy, dx = yy - ps.centers[k, 0], xx - ps.centers[k, 1]
        mask = dx ** 2 + dy ** 2 <= (0.9 * r) ** 2
        obs = image[r0:r0 + 2 * m + 1, c0:c0 + 2 * m + 1]
        mask = mask & np.isfinite(obs)
        obs = obs[mask]
        mine = ours[r0:r0 + 2 * m + 1, c0:c0 + 2 * m + 1][mask]
        ssr_ours = float(np.sum((mine - obs) ** 2))
        mpp = float(p.rm) / float(p.r)
        x, y = (xx - cx) * mpp, (yy - cy) * mpp
        best = np.inf
        for sign in (1.0, -1.0):
            theirs = fringe_intensity(stress_difference(
                x, y, float(p.rm), sign * betas, forces * np.cos(alphas),
                sign * forces * np.sin(alphas)), float(p.fsigma), ps.field)
            if ps.blur > 0:
                theirs = ndi.gaussian_filter(theirs, ps.blur)
            design = np.column_stack([np.ones(obs.size), theirs[mask], dx[mask] / r,
                                      dy[mask] / r])
            coef, *_ = np.linalg.lstsq(design, obs, rcond=None)
            best = min(best, float(np.sum((design @ coef - obs) ** 2)))
        count += 1
        wins += ssr_ours < best
    return wins, count


def pegs_diagnosis(folder, stem, image_name, channel=1):
    """Why PeGS's stored forces fit its photo badly in our model: per disk PeGS solved, the
    correlation of our render of its forces with its own ``synthImg`` (the same model?), of
    its ``forceImage`` with the photo (what it fitted), and the R² on the photo's channel of a
    plane (offset and gradient) alone and with PeGS's render added (free gain), split at a
    PeGS load of 0.3 fσ R. Prints one line per photo; returns the per-disk rows."""
    from PIL import Image
    from scipy.io import loadmat

    from forcetopo.photo.render.stress import fringe_intensity, stress_difference

    parts = loadmat(DATA / "Gsq_Method" / folder / f"{stem}_solved.mat", squeeze_me=True,
                    struct_as_record=False)["pres"]
    photo = np.asarray(Image.open(DATA / "Gsq_Method" / folder / image_name), float) / 255
    rows = []
    for p in np.atleast_1d(parts):
        f = np.atleast_1d(p.forces).astype(float)
        betas, alphas = np.atleast_1d(p.betas).astype(float), np.atleast_1d(p.alphas)
        if int(p.z) < 1 or f.size != betas.size or np.size(p.synthImg) == 0:
            continue
        r, cy, cx = float(p.r), float(p.y) - 1.0, float(p.x) - 1.0
        n = p.forceImage.shape[0]
        h = (n - 1) // 2
        r0, c0 = int(round(cy)) - h, int(round(cx)) - h
        yy, xx = np.mgrid[r0:r0 + n, c0:c0 + n].astype(float)
        dy, dx = yy - cy, xx - cx
        mask = dx ** 2 + dy ** 2 <= (0.9 * r) ** 2
        mpp = float(p.rm) / r
        ours = fringe_intensity(stress_difference(dx * mpp, dy * mpp, float(p.rm), betas,
                                                  f * np.cos(alphas), f * np.sin(alphas)),
                                float(p.fsigma), "dark")[mask]
        obs = photo[r0:r0 + n, c0:c0 + n, channel][mask]
        plane = np.column_stack([np.ones(obs.size), dx[mask] / r, dy[mask] / r])
        sst = float(np.sum((obs - obs.mean()) ** 2))
        r2 = []
        for design in (plane, np.column_stack([plane, ours])):
            coef, *_ = np.linalg.lstsq(design, obs, rcond=None)
            r2.append(1.0 - float(np.sum((design @ coef - obs) ** 2)) / sst)
        synth = np.asarray(p.synthImg, float)[1:, 1:][mask]
        rows.append((float(np.mean(np.abs(f))) / (float(p.fsigma) * float(p.rm)),
                     np.corrcoef(ours, synth)[0, 1],
                     np.corrcoef(np.asarray(p.forceImage, float)[mask], obs)[0, 1], *r2))
    a = np.array(rows)
    heavy = a[:, 0] > 0.3
    print(f"{folder}: {len(a)} disks; corr(our render of PeGS's forces, its synthImg) median "
          f"{np.nanmedian(a[:, 1]):.3f}; corr(its forceImage, the photo) median "
          f"{np.nanmedian(a[:, 2]):.2f}; R² of plane / plane + PeGS's render: "
          f"all {np.median(a[:, 3]):.3f} / {np.median(a[:, 4]):.3f}, PeGS load > 0.3 fσR "
          f"({heavy.sum()}) {np.median(a[heavy, 3]):.3f} / {np.median(a[heavy, 4]):.3f}, "
          f"<= 0.3 ({(~heavy).sum()}) {np.median(a[~heavy, 3]):.3f} / "
          f"{np.median(a[~heavy, 4]):.3f}", flush=True)
    return rows


def main(argv=None):
    from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photos", nargs="*", default=[])
    parser.add_argument("--raw", action="store_true",
                        help="no centres: the disks found in the photo")
    parser.add_argument("--widths", nargs="+", default=["auto"],
                        help="contact half-widths: auto (the default: from the fringes) or "
                             "fractions of the radius")
    parser.add_argument("--decays", type=float, nargs="+", default=[0.0])
    parser.add_argument("--blur", default="auto", help="auto or pixels")
    parser.add_argument("--no-auto", action="store_true",
                        help="blur 0, gain fitted, no background (the former defaults)")
    parser.add_argument("--background", choices=("auto", "on", "off"), default="auto",
                        help="fit_background: auto (the default: light field), on or off")
    parser.add_argument("--mu", type=float, default=None,
                        help="Coulomb cap |ft| <= mu fn on every contact (SolveOptions.mu)")
    parser.add_argument("--balance-weight", type=float, default=None,
                        help="each disk's balance weight in the joint fit "
                             "(SolveOptions.balance_weight)")
    parser.add_argument("--packing-balance", type=float, default=None,
                        help="weight of the whole packing's balance in the joint fit "
                             "(SolveOptions.packing_balance; 0: none)")
    parser.add_argument("--areal-weight", type=float, default=None,
                        help="the disks' weight per face area [N/m^2], down the photo "
                             "(SolveOptions.areal_weight)")
    parser.add_argument("--hidden-friction", type=float, default=None,
                        help="least-friction prior on the wall contacts the photo hides "
                             "(SolveOptions.hidden_friction)")
    parser.add_argument("--refine-centers", action="store_true",
                        help="refine_centers=True: centres refined on the fringes, solved again")
    parser.add_argument("--no-refine-centers", action="store_true",
                        help="refine_centers=False (the default is 'auto': one round on the "
                             "worst-fitting disks of light-field camera photos)")
    parser.add_argument("--edge-centers", choices=("auto", "on", "off"), default=None,
                        help="SolveOptions.edge_centers: the given centres refined on the "
                             "disks' edges before the fit (default: the solve's default)")
    parser.add_argument("--edge-faces", choices=("one", "mid", "front", "back"), default=None,
                        help="with --edge-centers: the outline as one circle, or as two "
                             "faces shifted by the photo's parallax (the centre at the "
                             "mid-plane or a face; SolveOptions.edge_faces)")
    parser.add_argument("--no-fringe-signal", action="store_true",
                        help="fringe_signal=False: no disk fitted as unloaded")
    parser.add_argument("--pegs-diagnosis", action="store_true",
                        help="only the diagnosis of PeGS's stored forces on the Gsq photos")
    args = parser.parse_args(argv)
    if args.pegs_diagnosis:
        for folder, stem in PEGS_SOLVED.values():
            pegs_diagnosis(folder, stem, "image.jpg" if stem == "image" else "Image.jpg")
        return
    optics = (dict(blur=0.0, fit_gain=True, fit_background=False) if args.no_auto else
              dict(blur=args.blur if args.blur == "auto" else float(args.blur)))
    if args.background != "auto":
        optics["fit_background"] = args.background == "on"
    if args.no_fringe_signal:
        optics["fringe_signal"] = False
    if args.mu is not None:
        optics["mu"] = args.mu
    for name in ("balance_weight", "packing_balance", "areal_weight", "hidden_friction"):
        if getattr(args, name) is not None:
            optics[name] = getattr(args, name)
    if args.refine_centers:
        optics["refine_centers"] = True
    if args.no_refine_centers:
        optics["refine_centers"] = False
    if args.edge_centers is not None:
        optics["edge_centers"] = {"on": True, "off": False}.get(args.edge_centers, "auto")
    if args.edge_faces is not None:
        optics["edge_faces"] = args.edge_faces
    with tempfile.TemporaryDirectory() as tmp:
        table = photos(tmp, raw=args.raw)
        names = args.photos or list(table)
        print("| photo | disks | contacts (walls) | contact width | fringe decay | blur [px] | "
              "median R² (all disks) | quartiles | median R² with fringe signal (disks "
              "without) | CPU s | top / bottom wall [N] | net wall force (x, y) [N] | "
              "below PeGS |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for name in names:
            path, kw = table[name]
            if not path.exists():
                print(f"| {name} | skipped: {path} absent | | | | | | | | | |")
                continue
            widths = [w if w == "auto" else float(w) for w in args.widths]
            for w, dec in [(w, d) for w in widths for d in args.decays]:
                c0 = time.process_time()
                ps = solve_photo(str(path), SolveOptions(
                    contact_width=w, fringe_decay=dec, **optics, **kw))
                cpu = time.process_time() - c0
                sol = ps.solution
                r2 = sol.r2[np.isfinite(sol.r2)]
                q1, q3 = np.percentile(r2, [25, 75])
                wins, count = (pegs_wins(ps, *PEGS_SOLVED[name]) if name in PEGS_SOLVED
                               else (0, 0))
                shown = (pegs_wins(ps, *PEGS_SOLVED[name], shown_only=True)
                         if name in PEGS_SOLVED else (0, 0))
                rep = ps.report
                print(f"| {name} | {ps.radii.size} | {ps.contacts.m} "
                      f"({int((ps.contacts.j < 0).sum())}) | {ps.contact_width:g}"
                      f"{' (auto)' if w == 'auto' else ''} | {dec:g} | {ps.blur:g} | "
                      f"{np.median(r2):.3f} | {q1:.2f}–{q3:.2f} | "
                      f"{rep.r2_signal['median']:.3f} ({rep.n_no_signal}) | "
                      f"{cpu:.1f} | {'%.3g / %.3g' % wall_totals(sol)} | "
                      f"{'%.2g, %.2g' % net_wall_force(sol)} | "
                      f"{f'{wins}/{count}' if count else '–'}"
                      f"{f' ({shown[0]}/{shown[1]} on the pixels shown)' if count else ''} |",
                      flush=True)
                edges = sol.params.get("edge_centres")
                if edges is not None and "parallax" in edges:
                    print(f"|   edge centres: {edges} |", flush=True)


if __name__ == "__main__":
    main()
