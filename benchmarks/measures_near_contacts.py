"""Why the image B0 and the contact-network B0 differ below jamming: the near contacts.

For snapshots near the requested packing fractions, prints

- B0 at F̄ = 0 and 1 of the contact network (positive F_n at the snapshot step), of the
  network of all pairs whose gap is at most ``tau`` for tau = 0 (overlapping) ... 0.1 d_ave,
  and of the force image at 10 and 160 px/d_ave (which joins gaps up to ~1 px);
- the loaded disks (F̄ > 0) and how many of them have no contact at the snapshot step;
- the pairs of loaded disks with a gap in (0, 1e-4] d_ave, their relative normal velocity,
  and how many of them were touching within the exposure window (gap / separation speed
  shorter than the exposure): recently separated collision partners, not disks at rest.

Usage::

    python benchmarks/measures_near_contacts.py [--n 400] [--vc 1e-3 2.5e-4] [--seed 1]
        [--rhos 0.70 0.75 0.78 0.85]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from forcetopo.homology import betti_curve
from forcetopo.io import read_run
from forcetopo.measures import bulk_contacts, network_curve, snapshot_network
from forcetopo.raster import contact_pairs, snapshot_image

TAUS = (0.0, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 0.1)
T = np.array([0.0, 1.0])


def _simulate(n, vc, seed):
    from forcetopo.simulate import build_config, simulate

    out = Path(tempfile.mkdtemp()) / "run.h5"
    cfg = build_config(preset="poly-kinetic", overrides={"n": n, "vc": vc, "seed": seed})
    t = time.perf_counter()
    simulate(cfg, out, progress=False)
    run = read_run(out)
    print(f"\n## poly-kinetic N={n} vc={vc:g} seed={seed}: simulated in "
          f"{time.perf_counter() - t:.1f} s, exposure {run.config['exposure']} steps x dt "
          f"{run.config['dt']}")
    return run


def _gaps(snap, pairs):
    d = snap.positions[pairs[:, 0]] - snap.positions[pairs[:, 1]]
    dist = np.hypot(d[:, 0], d[:, 1])
    return dist - snap.radii[pairs[:, 0]] - snap.radii[pairs[:, 1]], d / dist[:, None]


def report(run, rhos):
    exposure_time = run.config["exposure"] * run.config["dt"]
    rho = np.array([s.rho for s in run.snapshots])
    head = ("| ρ | F̄ | network | " + " | ".join(f"≤{t:g}" for t in TAUS)
            + " | image 10 | image 160 |")
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    notes = []
    for target in rhos:
        snap = run.snapshots[int(np.argmin(np.abs(rho - target)))]
        fbar = snap.normalized_force
        net = snapshot_network(snap, T).b0
        tol = [network_curve(fbar, contact_pairs(snap.positions, snap.radii, tolerance=t),
                             T).b0 for t in TAUS]
        img = [betti_curve(snapshot_image(snap, resolution=r).image, T).b0 for r in (10, 160)]
        for k, t in enumerate(T):
            cells = [str(net[k])] + [str(b[k]) for b in tol] + [str(b[k]) for b in img]
            print(f"| {snap.rho:.3f} | {t:g} | " + " | ".join(cells) + " |")
        loaded = fbar > 0
        touching = np.zeros(snap.n, bool)
        touching[bulk_contacts(snap).reshape(-1)] = True
        near = contact_pairs(snap.positions, snap.radii, tolerance=1e-4)
        gap, nvec = _gaps(snap, near)
        near = near[(gap > 0) & loaded[near[:, 0]] & loaded[near[:, 1]]]
        gap, nvec = _gaps(snap, near)
        dv = snap.velocities[near[:, 0]] - snap.velocities[near[:, 1]]
        vn = np.sum(dv * nvec, axis=1)  # > 0: separating
        recent = (vn > 0) & (gap / np.where(vn > 0, vn, 1.0) < exposure_time)
        notes.append(
            f"ρ = {snap.rho:.3f}: {loaded.sum()} loaded disks of {snap.n}, "
            f"{(loaded & ~touching).sum()} of them without a contact at the snapshot step; "
            f"{near.shape[0]} loaded pairs with gap in (0, 1e-4] d_ave "
            f"(median gap {np.median(gap) if gap.size else np.nan:.1e}), "
            f"{(vn > 0).sum()} separating, {recent.sum()} separated within the exposure "
            f"(median |v_n| {np.median(np.abs(vn)) if vn.size else np.nan:.1e} d_ave/tau_c)")
    print()
    for line in notes:
        print("- " + line)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=400)
    p.add_argument("--vc", type=float, nargs="+", default=[1e-3, 2.5e-4])
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--rhos", type=float, nargs="+", default=[0.70, 0.75, 0.78, 0.85])
    args = p.parse_args(argv)
    for vc in args.vc:
        report(_simulate(args.n, vc, args.seed), args.rhos)


if __name__ == "__main__":
    main()
