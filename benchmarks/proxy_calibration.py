"""Calibration of the per-disk G^2 proxy against true forces, on rendered simulated packings.

Regenerates the figure and numbers of ``docs/photoelastic.md`` (*Calibration against rendered
packings*)::

    python benchmarks/proxy_calibration.py --work calibration-work \\
        --plot docs/photoelastic-proxy-calibration.png --json calibration.json

(about 6 minutes on a loaded 2-core machine: 2 of them the simulation, cached in ``--work``
with the photos, so a second run only re-reads them).

1. A small compression: ``forcetopo simulate --preset poly-static --n 200 --vc 1e-4``,
   snapshots at rho = 0.76, 0.77, ..., 0.90 (jamming near 0.80 at this size).
2. Each snapshot rendered as ``forcetopo render`` does
   (:func:`forcetopo.photo.render.proxy_calibration.render_calibration_photos`), one force unit for all,
   such that the densest shows ``--top-order`` fringe orders at the centre of a mean disk
   under its mean contact force; optics like the real photos':

   - ``step09``: PeGS2 Step09 (dark field, fsigma 140 N/m, 4.375e-5 m/px, 124 px per mean
     diameter, gain 0.4 on an offset 0.14, background 0.06, optics blur 1 px, noise sd 0.01,
     2x2 supersampling, 8-bit PNG);
   - ``gsq``: the Gsq_Method photos (light field, 72 px per mean diameter, gain 0.55 under
     an offset 0.25, noise sd 0.02, otherwise the same).

3. Each photo through ``analyze``'s pipeline (:func:`forcetopo.photo.render.proxy_calibration.
   proxy_calibration`: defaults, disks from the truth CSV), per-disk G^2 against the sum of
   the contacts' normal forces; Spearman per photo and pooled, isotonic fits. Variants of the
   pipeline on ``step09``: no blur (``g2_blur=0``), no clip (``g2_clip=1``), ``sum``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # the forcetopo of this checkout

from _common import png_figure  # noqa: E402

#: Real photos (docs/photoelastic.md, "Validation against solved forces"): forcetopo's
#: default G^2 against PeGS's solved F_dlm, and the mean fringe order of PeGS's fitted
#: forces (8 <F> / (pi 2 rm fsigma) from the solved .mat files).
REAL = {"fixed_condition": {"spearman": 0.702, "mean_order": 0.86},
        "multi-points-compress": {"spearman": 0.841, "mean_order": 0.25}}


def optics_sets():
    from forcetopo.photo import Optics

    common = dict(fsigma=140.0, m_per_px=4.375e-5, blur=1.0, supersample=2)
    return {
        "step09": (Optics(field="dark", gain=0.4, offset=0.14, background=0.06, noise=0.01,
                          **common), 124.0),
        "gsq": (Optics(field="light", gain=0.55, offset=0.25, background=0.9, noise=0.02,
                       **common), 72.0),
    }


def simulate_run(path: Path, n: int, seed: int) -> Path:
    from forcetopo.simulate import build_config, simulate

    if path.exists():
        return path
    cfg = build_config(preset="poly-static", overrides={
        "n": n, "vc": 1e-4, "rho_min": 0.76, "rho_max": 0.90, "rho_step": 0.01, "seed": seed})
    t0 = time.perf_counter()
    tmp = path.with_suffix(".partial.h5")
    simulate(cfg, tmp, overwrite=True, progress=None)
    os.replace(tmp, path)
    print(f"simulated {path} in {time.perf_counter() - t0:.0f} s", flush=True)
    return path


def rise_exponent(cal, max_order=0.3):
    """Exponent ``b`` of ``G^2 ~ F^b`` (least squares in logs) over the loaded disks of the
    photos with mean fringe order in (0, ``max_order``] whose ``G^2`` is above 10 times the
    median of the unloaded disks' (the noise floor)."""
    floor = float(np.median(cal.g2[cal.force == 0])) if np.any(cal.force == 0) else 0.0
    light = np.flatnonzero((cal.mean_order > 0.05) & (cal.mean_order <= max_order))
    sel = np.isin(cal.photo, light) & (cal.force > 0) & (cal.g2 > 10 * floor)
    if sel.sum() < 3:
        return float("nan"), int(sel.sum())
    return float(np.polyfit(np.log(cal.force[sel]), np.log(cal.g2[sel]), 1)[0]), int(sel.sum())


def plot(path: Path, cal, curves, real):
    with png_figure(path, 1, 2, figsize=(11, 4.2)) as (fig, ax):
        ok = (cal.force > 1e-3) & (cal.g2 > 0)
        order = cal.mean_order[cal.photo[ok]]
        sc = ax[0].scatter(cal.force[ok], cal.g2[ok], c=order, cmap="viridis", s=4, alpha=0.6)
        keep = cal.curve_force > 1e-3
        ax[0].plot(cal.curve_force[keep], cal.curve_g2[keep], "r-", lw=1.5,
                   label="isotonic fit G²(F)")
        ax[0].set(xscale="log", yscale="log", xlabel="true force Σ fn on the disk [N]",
                  ylabel="per-disk G² (analyze) [intensity²/px²]",
                  title="step09 optics: G² against true force (F > 1 mN)")
        ax[0].legend(loc="lower right")
        fig.colorbar(sc, ax=ax[0], label="mean fringe order of its photo")
        for name, c in curves.items():
            ax[1].plot(c.mean_order, c.spearman_by_photo, "o-", ms=3, label=name)
        for name, r in real.items():
            ax[1].plot(r["mean_order"], r["spearman"], "k*", ms=10)
            ax[1].annotate(name, (r["mean_order"], r["spearman"]), textcoords="offset points",
                           xytext=(6, -10), fontsize=8)
        ax[1].axhline(0, color="k", lw=0.5)
        ax[1].set(xlabel="mean fringe order of the photo (load)", ylabel="Spearman(G², F)",
                  title="per photo; ★ real Gsq photos against PeGS's forces", ylim=(-0.6, 1.0))
        ax[1].legend(fontsize=8, loc="lower left")


def main(argv=None):
    from forcetopo.photo import PhotoOptions
    from forcetopo.photo.render.proxy_calibration import proxy_calibration, render_calibration_photos

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--work", type=Path, default=Path("calibration-work"),
                   help="run file and photos (cached; default ./calibration-work)")
    p.add_argument("--n", type=int, default=200, help="disks of the simulation")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--top-order", type=float, default=2.0,
                   help="mean fringe order of the densest snapshot")
    p.add_argument("--plot", type=Path)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    run = simulate_run(args.work / f"poly-static-n{args.n}-s{args.seed}.h5", args.n, args.seed)
    results, curves = {}, {}
    for name, (optics, px) in optics_sets().items():
        t0 = time.perf_counter()
        photos, rho = render_calibration_photos(run, args.work / f"{name}-o{args.top_order}",
                                                optics, px_per_diameter=px,
                                                top_order=args.top_order, seed=args.seed)
        t_render = time.perf_counter() - t0
        variants = {"defaults": PhotoOptions()}
        if name == "step09":
            variants |= {"g2_blur=0": PhotoOptions(g2_blur=0.0),
                         "g2_clip=1": PhotoOptions(g2_clip=1.0),
                         "statistic=sum": PhotoOptions(statistic="sum")}
        for vname, options in variants.items():
            t0 = time.perf_counter()
            cal = proxy_calibration(photos, options=options, levels=rho)
            key = f"{name} {vname}"
            b, used = rise_exponent(cal)
            results[key] = cal.summary() | {"seconds_render": t_render,
                                            "seconds_analyze": time.perf_counter() - t0,
                                            "rise_exponent": b, "rise_disks": used}
            curves[key] = cal
            if name == "step09" and vname == "defaults":
                main_cal = cal
            print(f"{key}: pooled Spearman {cal.spearman:.3f} (loaded {cal.spearman_loaded:.3f}), "
                  f"G^2 ~ F^{b:.2f} at mean orders <= 0.3 ({used} disks)", flush=True)
    print("\n| rho | mean fringe order | " + " | ".join(curves) + " |")
    print("|---" * (2 + len(curves)) + "|")
    first = next(iter(curves.values()))
    for k, rho in enumerate(first.levels):
        cells = [f"{c.spearman_by_photo[k]:.2f}" for c in curves.values()]
        print(f"| {rho:.2f} | {first.mean_order[k]:.2f} | " + " | ".join(cells) + " |")
    if args.json:
        from forcetopo._atomic import write_text_atomically

        write_text_atomically(args.json, json.dumps(results, indent=1, default=float) + "\n")
    if args.plot:
        plot(args.plot, main_cal, {k: v for k, v in curves.items()
                                   if k.endswith("defaults") or k == "step09 g2_blur=0"},
             REAL)
        print(f"wrote {args.plot}")
    return results


if __name__ == "__main__":
    main()
