"""The balance of the whole packing in the joint fit (``solve_packing(..., packing_balance=,
areal_weight=)``): synthetic packings in a box with walls and a known truth.

Each case is a fresh disordered polydisperse packing of 40 disks in a square box with four
walls (``benchmarks/solve.py``'s :func:`geometry_random`), given random forces that balance
every disk (and, with ``--weights``, each disk's own weight, down the photo: the truth's
bottom wall then carries the top's load plus the packing's weight), rendered by
``forcetopo.photo.render`` (blur 1 px, noise sd 0.05, dark field) and solved back from the
same per-disk fits with each variant of the joint fit. Printed per variant, the medians over
the cases of: the error per contact ``|F_fit - F_true| / mean |F_true|`` (median and 90th
percentile), the error of the top and of the bottom wall's vertical total (over the truth's
total), and the packing's net boundary force ``|sum F_wall + W| / sum |F_wall|``::

    OMP_NUM_THREADS=1 python benchmarks/packing_balance.py                 # seeds 1-4, level 1
    OMP_NUM_THREADS=1 python benchmarks/packing_balance.py --weights 0 0.05 --levels 0.5 1
    OMP_NUM_THREADS=1 python benchmarks/packing_balance.py --weights 0 --hide 0.45
    OMP_NUM_THREADS=1 python benchmarks/packing_balance.py --weights 0 --blur 2 --solve-blur 0
    OMP_NUM_THREADS=1 python benchmarks/packing_balance.py --weights 0 --hide 0.45 \
        --hide-walls all --hidden-friction 10

``--blur``, ``--noise``: the render's; ``--solve-blur B``: the solver models a blur ``B``
other than the render's (a model error, as on a real photo, where the per-disk fits then
disagree and the disks' soft balance rows leave the packing out of balance).
``--hide F``: the outer ``F`` of the radius of each disk against a side wall is left out
(NaN, as the pixels behind a box's frame): those disks' fits see less of their wall
contacts' fringes; ``--hide-walls all``: against every wall (a frame on four sides, or a
blanked band at the top and bottom as well). ``--hidden-friction W...``: one more variant
per weight, the least-friction prior on the hidden wall contacts' tangential forces
(``solve_packing(..., hidden_friction=W)``, with the packing balance); each variant's
error is also printed over the hidden wall contacts alone (hidden fraction above 0.25).
``--smooth-walls``: the truth's wall contacts carry no friction (the prior's assumption).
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

FSIGMA, M_PER_PX = 100.0, 1e-4


def wall_totals(contacts, fn, ft):
    """Vertical force [N] the top and the bottom walls put on the disks (boundary contacts
    within 0.6 rad of straight up, resp. down; rows grow downwards)."""
    wall = contacts.j < 0
    a = contacts.angle[wall]
    fy = -fn[wall] * np.sin(a) + ft[wall] * np.cos(a)
    top = float(np.sum(fy[np.abs(a + np.pi / 2) < 0.6]))
    bottom = float(-np.sum(fy[np.abs(a - np.pi / 2) < 0.6]))
    return top, bottom


def net_boundary(contacts, fn, ft, total_weight):
    """``|sum F_wall + W| / sum |F_wall|`` of the whole packing (0: in balance)."""
    wall = contacts.j < 0
    a = contacts.angle[wall]
    fx = -fn[wall] * np.cos(a) - ft[wall] * np.sin(a)
    fy = -fn[wall] * np.sin(a) + ft[wall] * np.cos(a) + 0.0
    net = math.hypot(float(fx.sum()), float(fy.sum()) + total_weight)
    return net / max(float(np.sum(np.hypot(fn[wall], ft[wall]))), 1e-300)


def hide_side_rims(image, centers, radii, contacts, frac, every_wall=False):
    """NaN (pixels the photo does not show, as behind a box's frame) over the outer ``frac``
    of the radius of every disk against a side wall (boundary contacts within 0.6 rad of
    horizontal; with ``every_wall``, against any wall), beyond the chord normal to the
    contact."""
    out = image.copy()
    rows, cols = np.mgrid[:image.shape[0], :image.shape[1]]
    for c in np.flatnonzero(contacts.j < 0):
        a = contacts.angle[c]
        if not every_wall and min(abs(a), abs(abs(a) - np.pi)) > 0.6:
            continue
        k = contacts.i[c]
        dy, dx = rows - centers[k, 0], cols - centers[k, 1]
        inside = dx ** 2 + dy ** 2 <= radii[k] ** 2
        out[inside & (dx * np.cos(a) + dy * np.sin(a) > (1 - frac) * radii[k])] = np.nan
    return out


def case(seed, level, weight_frac, variants, blur=1.0, noise=0.05, hide=0.0, solve_blur=None,
         every_wall=False, smooth_walls=False):
    from solve import balanced_forces, geometry_random, prune_single_contacts

    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene
    from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing

    centers, radii, contacts = geometry_random(seed)
    contacts = prune_single_contacts(contacts)
    rng = np.random.default_rng(seed)
    mean = level * FSIGMA * float(np.mean(radii)) * M_PER_PX
    # each disk's weight: a fraction of the mean force for the mean disk, by its area
    weight = weight_frac * mean * (radii / np.mean(radii)) ** 2
    areal = weight_frac * mean / (math.pi * (float(np.mean(radii)) * M_PER_PX) ** 2)
    fn, ft, imb = balanced_forces(radii, contacts, rng, mean, weight,
                                  smooth_walls=smooth_walls)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, fn, ft, contacts.angle), margin=5)
    image = render_photo(scene, Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur,
                                       noise=noise), seed=seed).image
    if hide > 0:
        image = hide_side_rims(image, centers, radii, contacts, hide, every_wall)
    from forcetopo.photo.solve.packing_fit import DEFAULT_MASK
    from forcetopo.photo.solve.wall_friction import hidden_fraction

    hidden = hidden_fraction(image, centers, radii, contacts, mask=DEFAULT_MASK) > 0.25
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=blur if solve_blur is None else solve_blur)
    fits = fit_disks(image, centers, radii, contacts, **kw)
    scale = float(np.mean(np.hypot(fn, ft)))
    top, bottom = wall_totals(contacts, fn, ft)
    rows = {}
    for name, (pb, with_weight, hf) in variants.items():
        c0 = time.process_time()
        sol = solve_packing(image, centers, radii, contacts, disk_fits=fits,
                            packing_balance=pb, areal_weight=areal if with_weight else 0.0,
                            hidden_friction=hf, **kw)
        err = np.hypot(sol.fn - fn, sol.ft - ft) / scale
        hid_err = float(np.median(err[hidden])) if hidden.any() else float("nan")
        t, b = wall_totals(contacts, sol.fn, sol.ft)
        rows[name] = (float(np.median(err)), float(np.percentile(err, 90)),
                      abs(t - top) / top, abs(b - bottom) / bottom,
                      net_boundary(contacts, sol.fn, sol.ft, float(weight.sum())),
                      time.process_time() - c0, hid_err, int(hidden.sum()))
    return rows, (top, bottom, float(weight.sum()), imb)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4])
    p.add_argument("--levels", type=float, nargs="+", default=[1.0],
                   help="mean force in units of fsigma R")
    p.add_argument("--weights", type=float, nargs="+", default=[0.0, 0.05],
                   help="each disk's weight as a fraction of the mean contact force")
    p.add_argument("--packing-balance", type=float, default=10.0)
    p.add_argument("--hide", type=float, default=0.0,
                   help="leave out this fraction of the radius on the rims of the disks "
                        "against the side walls (a frame over them)")
    p.add_argument("--hide-walls", choices=("side", "all"), default="side",
                   help="the rims hidden (--hide) against the side walls or every wall")
    p.add_argument("--hidden-friction", type=float, nargs="+", default=[],
                   help="one more variant per weight > 0: the least-friction prior on the "
                        "hidden wall contacts' tangential forces (with the packing balance)")
    p.add_argument("--smooth-walls", action="store_true",
                   help="the truth's walls without friction (every wall contact's ft = 0)")
    p.add_argument("--blur", type=float, default=1.0, help="of the render [px]")
    p.add_argument("--solve-blur", type=float, default=None,
                   help="the blur the solver models [px] (default: the render's); another "
                        "value is a model error, as on a real photo")
    p.add_argument("--noise", type=float, default=0.05, help="sd of the render's noise")
    args = p.parse_args(argv)
    pb = args.packing_balance
    print("| disk weight / mean force | level | variant | cases | error median | p90 | "
          "top wall total error | bottom wall total error | net boundary force | "
          "joint CPU s | error median, hidden wall contacts (count) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for wf in args.weights:
        variants = {"disks' balance only (before)": (0.0, False, 0.0),
                    f"packing balance {pb:g}": (pb, False, 0.0)}
        for hf in args.hidden_friction:
            variants[f"packing balance {pb:g}, hidden friction {hf:g}"] = (pb, False, hf)
        if wf > 0:
            variants["disks' balance with the weight"] = (0.0, True, 0.0)
            variants[f"packing balance {pb:g} with the weight"] = (pb, True, 0.0)
        for level in args.levels:
            table = {name: [] for name in variants}
            for seed in args.seeds:
                rows, truth = case(seed, level, wf, variants, hide=args.hide, blur=args.blur,
                                   noise=args.noise, solve_blur=args.solve_blur,
                                   every_wall=args.hide_walls == "all",
                                   smooth_walls=args.smooth_walls)
                print(f"  seed {seed}: truth top {truth[0]:.4g} N, bottom {truth[1]:.4g} N, "
                      f"weight {truth[2]:.3g} N; " + "; ".join(
                          f"{n}: {r[0]:.3f}/{r[1]:.3f}, walls {r[2]:.3f}/{r[3]:.3f}, "
                          f"net {r[4]:.2g}, hidden {r[6]:.3f} ({r[7]})"
                          for n, r in rows.items()), flush=True)
                for name, r in rows.items():
                    table[name].append(r)
            for name, vals in table.items():
                a = np.array(vals)
                med = np.median(a, axis=0)
                print(f"| {wf:g} | {level:g} | {name} | {len(vals)} | {100 * med[0]:.2f} % | "
                      f"{100 * med[1]:.2f} % | {100 * med[2]:.1f} % | {100 * med[3]:.1f} % | "
                      f"{med[4]:.2g} | {med[5]:.1f} | {100 * med[6]:.2f} % ({med[7]:g}) |",
                      flush=True)


if __name__ == "__main__":
    main()
