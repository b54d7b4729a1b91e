"""Benchmark: persistence diagrams of the force image and of the contact network, and distances.

1. **Image diagrams** (PD0, PD1 of the superlevel filtration of F̄) of a 2048² force image:
   :func:`forcetopo.homology.digital_pairs` against Cubical Ripser (``cripser.compute_ph`` of
   ``-image``, ``filtration="T"``, one thread), interleaved in the same run, and checked to
   give the same finite pairs exactly; wall and CPU seconds (the CPU time of the process is
   less inflated by other work on a shared machine). ``--profile``: CPU time per kernel.
2. **Interaction complex** of an N = 40,000 snapshot: building the flag complex
   (:func:`forcetopo.homology.snapshot_interaction_complex`) and its diagrams
   (:func:`forcetopo.homology.interaction_pairs`), against GUDHI's ``SimplexTree`` on the
   same complex (``insert_batch`` of vertices, edges and triangles, then ``persistence``),
   checked to give the same diagrams.
3. **Distances** (gudhi.hera through :func:`forcetopo.homology.diagram_distance`): W1, W2 and
   the bottleneck distance between the interaction diagrams of two consecutive snapshots,
   and the cost of following a whole compression (every consecutive pair, four diagrams).

The snapshots: a simulated compression (poly-kinetic, N = 1000, vc = 1e-3, seed 1; or
``--run FILE``); a big snapshot is ``--tiles`` copies of one side by side (contacts only
within a copy), so its local structure is that of a real packing. The force image paints
``--image-tiles`` copies at the resolution that makes it ``--side`` pixels wide and keeps at
most ``--side`` rows.

cripser is GPL: it is imported here only, never by the package.

Usage::

    python benchmarks/persistence.py                       # all three, N = 40,000
    python benchmarks/persistence.py --tiles 1 --only distances
    python benchmarks/persistence.py --only distances --metrics w2     # W2 at N = 40,000
    python benchmarks/persistence.py --run run.h5 --repeats 5
    python benchmarks/persistence.py --run run.h5 --only image --profile --repeats 9
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from forcetopo.homology import (
    diagram_distance,
    digital_pairs,
    interaction_pairs,
    snapshot_interaction_complex,
)
from forcetopo.io import Snapshot, read_run
from forcetopo.measures import snapshot_diagrams
from forcetopo.raster import snapshot_image

from _common import call_times


def compression(args):
    if args.run:
        run = read_run(args.run)
    else:
        from forcetopo.simulate import build_config, simulate

        out = Path(tempfile.mkdtemp()) / "run.h5"
        cfg = build_config(preset="poly-kinetic", overrides={"n": 1000, "vc": 1e-3, "seed": 1})
        t = time.perf_counter()
        simulate(cfg, out, progress=False)
        print(f"simulated N=1000 vc=1e-3 seed=1 poly-kinetic in {time.perf_counter() - t:.0f} s")
        run = read_run(out)
    return [s for s in run.snapshots if s.kind == "rho"]


def nearest(snaps, rho):
    return min(range(len(snaps)), key=lambda k: abs(snaps[k].rho - rho))


def tiled(snap: Snapshot, tiles: int) -> Snapshot:
    """``tiles`` copies of ``snap`` on a near-square grid; disk-disk contacts only."""
    cols = math.ceil(math.sqrt(tiles))
    lo = snap.positions.min(axis=0) - 1.0
    size = snap.positions.max(axis=0) + 1.0 - lo
    pairs = np.asarray(snap.contacts)
    bulk = (pairs >= 0).all(axis=1)
    pairs, fn = pairs[bulk], np.asarray(snap.contact_normal_force)[bulk]
    pos, con = [], []
    for k in range(tiles):
        shift = np.array([(k % cols) * size[0], (k // cols) * size[1]])
        pos.append(snap.positions - lo + shift)
        con.append(pairs + k * snap.n)
    n = tiles * snap.n

    def rep(a):
        return np.concatenate([np.asarray(a)] * tiles)

    return Snapshot(rho=snap.rho, step=snap.step, time=snap.time,
                    positions=np.concatenate(pos), radii=rep(snap.radii),
                    velocities=np.zeros((n, 2)), angular_velocities=np.zeros(n),
                    force=rep(snap.force), force_instant=rep(snap.force_instant),
                    contacts=np.concatenate(con), contact_normal_force=rep(fn),
                    contact_tangential_force=np.zeros(len(fn) * tiles),
                    wall_positions=np.full(4, np.nan))


def median_time(fn, repeats):
    times, out = call_times(fn, repeats)
    return statistics.median(times), min(times), out


def finite_pairs(d):
    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d).all(axis=1) & (d[:, 0] != d[:, 1])]
    return d[np.lexsort((d[:, 1], d[:, 0]))]


def force_image_of(snap, side):
    width = float(np.ptp(snap.positions[:, 0]) + 2 * snap.radii.max())
    resolution = side / width
    image = np.ascontiguousarray(snapshot_image(snap, resolution=resolution).image
                                 [:side, :side])
    return image, f"force image ({snap.n} disks, {resolution:.2f} px/d_ave)"


def disk_image_of(side):
    from homology import disk_image  # benchmarks/homology.py

    return disk_image(side, seed=0), "random overlapping disks of benchmarks/homology.py"


def bench_image(image, what, args):
    import cripser

    print(f"\n## image diagrams: {image.shape[0]} x {image.shape[1]} {what}, median of "
          f"{args.repeats}")
    digital_pairs(image[:64, :64])  # compile

    def ours():
        return digital_pairs(image)

    def theirs():
        return cripser.compute_ph(-image, filtration="T", maxdim=1, location="no",
                                  n_threads=1)

    t_ours, t_cr, cpu_ours, cpu_cr = [], [], [], []
    for _ in range(args.repeats):  # interleaved: both see the same load
        t, c = time.perf_counter(), time.process_time()
        mine = ours()
        t_ours.append(time.perf_counter() - t)
        cpu_ours.append(time.process_time() - c)
        t, c = time.perf_counter(), time.process_time()
        ph = theirs()
        t_cr.append(time.perf_counter() - t)
        cpu_cr.append(time.process_time() - c)
    same = True
    for dim, got in ((0, mine.components), (1, mine.holes)):
        rows = ph[ph[:, 0] == dim]
        ref = np.column_stack([-rows[:, 1], -rows[:, 2]])  # superlevel orientation
        ref[rows[:, 2] >= 1e300, 1] = -np.inf  # cripser's essential class
        mine_f = finite_pairs(got if dim else got[got[:, 1] != 0])
        ref_f = finite_pairs(ref)
        if dim == 0:  # our essential class dies at the lowest level (0); compare the rest
            ref_f = ref_f[ref_f[:, 1] != 0]
        same &= mine_f.shape == ref_f.shape and np.array_equal(mine_f, ref_f)
        print(f"PD{dim}: {len(got)} points (ours), finite pairs equal to cripser's: "
              f"{mine_f.shape == ref_f.shape and np.array_equal(mine_f, ref_f)}")
    mo, mc = statistics.median(t_ours), statistics.median(t_cr)
    co, cc = statistics.median(cpu_ours), statistics.median(cpu_cr)
    print(f"forcetopo digital_pairs: median {mo:.3f} s (min {min(t_ours):.3f}), "
          f"CPU {co:.3f} s")
    print(f"cripser compute_ph:      median {mc:.3f} s (min {min(t_cr):.3f}), CPU {cc:.3f} s")
    print(f"ratio cripser / forcetopo (same run): {mc / mo:.1f}x wall, {cc / co:.1f}x CPU; "
          f"identical: {same}; load average {os.getloadavg()[0]:.1f}")


def profile_image(image, what, args):
    """CPU seconds per kernel of one :func:`digital_pairs` call (median of the repeats) and
    the rest of the call (NumPy between the kernels, validation, sorting the pairs)."""
    from homology import time_kernels  # benchmarks/homology.py

    from forcetopo.homology import persistence

    print(f"\n## profile of digital_pairs: {image.shape[0]} x {image.shape[1]} {what}, "
          f"CPU time, median of {args.repeats}")
    digital_pairs(image[:64, :64])  # compile
    total, per_kernel = time_kernels(persistence, lambda: digital_pairs(image), args.repeats,
                                     clock=time.process_time)
    for name, sec in per_kernel.items():
        print(f"  {name:22s} {sec * 1e3:7.1f} ms  {sec / total:5.1%}")
    in_kernels = sum(per_kernel.values())
    print(f"  {'rest (NumPy)':22s} {(total - in_kernels) * 1e3:7.1f} ms  "
          f"{1 - in_kernels / total:5.1%}")
    print(f"  {'total':22s} {total * 1e3:7.1f} ms")


def bench_interaction(snap, args):
    import gudhi

    big = tiled(snap, args.tiles)
    print(f"\n## interaction complex: N = {big.n} ({args.tiles} tiles of rho = {snap.rho:.3f}), "
          f"median of {args.repeats}")
    interaction_pairs(snapshot_interaction_complex(snap))  # compile
    tb, _, c = median_time(lambda: snapshot_interaction_complex(big), args.repeats)
    tp, _, pairs = median_time(lambda: interaction_pairs(c), args.repeats)
    print(f"{len(c.edges)} edges, {len(c.triangles)} triangles; PD0 {len(pairs.components)}, "
          f"PD1 {len(pairs.holes)} points")
    print(f"build the complex {tb:.3f} s + diagrams {tp:.3f} s = {tb + tp:.3f} s")

    def with_gudhi():
        st = gudhi.SimplexTree()
        have = np.isfinite(c.vertex_values)
        st.insert_batch(np.flatnonzero(have)[None, :], -c.vertex_values[have])
        st.insert_batch(c.edges.T, -c.edge_values)
        if len(c.triangles):
            st.insert_batch(c.triangles.T, -c.triangle_values)
        st.persistence(homology_coeff_field=2, min_persistence=0, persistence_dim_max=True)
        return st

    tg, _, st = median_time(with_gudhi, max(1, args.repeats // 2))
    same = True
    for dim, got in ((0, pairs.components), (1, pairs.holes)):
        ref = -np.asarray(st.persistence_intervals_in_dimension(dim)).reshape(-1, 2)
        ref[np.isneginf(ref[:, 1]), 1] = 0.0
        same &= np.allclose(finite_pairs(got), finite_pairs(ref), rtol=0, atol=1e-12)
    print(f"GUDHI SimplexTree (insert_batch + persistence, same complex): {tg:.3f} s; "
          f"ratio {tg / tp:.1f}x of our diagrams; same diagrams: {same}")


def bench_distances(snaps, snap_index, args):
    a, b = (tiled(snaps[k], args.tiles) for k in (snap_index - 1, snap_index))
    da, db = snapshot_diagrams(a), snapshot_diagrams(b)
    print(f"\n## distances between consecutive snapshots (rho {snaps[snap_index - 1].rho:.3f}, "
          f"{snaps[snap_index].rho:.3f}; N = {a.n})")
    diagram_distance([[1.0, 0.0]], [[1.0, 0.5]], "w2")  # import gudhi.hera
    for pd in ("pd0", "pd1"):
        x, y = da.diagram("interaction", pd), db.diagram("interaction", pd)
        for metric in args.metrics:
            t = time.perf_counter()
            d = diagram_distance(x, y, metric)
            print(f"interaction {pd.upper()} ({len(x)} vs {len(y)} points) {metric}: {d:.4f} "
                  f"in {time.perf_counter() - t:.2f} s")
    if args.tiles == 1:
        ds = [snapshot_diagrams(s) for s in snaps]
        for metric in ("w1", "w2", "bottleneck"):
            t = time.perf_counter()
            for x, y in zip(ds[:-1], ds[1:]):
                for cx in ("digital", "interaction"):
                    for pd in ("pd0", "pd1"):
                        diagram_distance(x.diagram(cx, pd), y.diagram(cx, pd), metric)
            print(f"a whole compression ({len(ds)} snapshots, 4 diagrams each) {metric}: "
                  f"{time.perf_counter() - t:.1f} s")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--run", help="run file (default: simulate N = 1000, vc = 1e-3)")
    p.add_argument("--rho", type=float, default=0.85, help="snapshot packing fraction")
    p.add_argument("--tiles", type=int, default=40,
                   help="copies in the big snapshot of the interaction complex (40)")
    p.add_argument("--image-tiles", type=int, default=49,
                   help="copies in the snapshot painted as the force image (49: a 7 x 7 grid, "
                        "a square image)")
    p.add_argument("--side", type=int, default=2048, help="force image width [pixels]")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--metrics", nargs="+", choices=("w1", "w2", "bottleneck"),
                   default=("w1", "w2", "bottleneck"), help="distances timed")
    p.add_argument("--only", nargs="+", choices=("image", "interaction", "distances"),
                   default=("image", "interaction", "distances"))
    p.add_argument("--profile", action="store_true",
                   help="image part: CPU time per kernel of digital_pairs instead of the "
                        "comparison with cripser")
    args = p.parse_args(argv)
    print(f"{platform.node()} {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    snaps = compression(args)
    k = nearest(snaps, args.rho)
    if "image" in args.only:
        run_image = profile_image if args.profile else bench_image
        run_image(*force_image_of(tiled(snaps[k], args.image_tiles), args.side), args)
        run_image(*disk_image_of(args.side), args)
    if "interaction" in args.only:
        bench_interaction(snaps[k], args)
    if "distances" in args.only:
        bench_distances(snaps, max(k, 1), args)


if __name__ == "__main__":
    main()
