"""The DEM force step by parts, and the whole step against an earlier tree.

Run by hand (never from the test suite)::

    python benchmarks/dem_kernels.py                       # parts, N = 2000 and 8000
    git worktree add --detach dem-base e987e32             # an earlier engine, inside the checkout
    python benchmarks/dem_kernels.py --base dem-base       # and the whole step against it

**Parts.** On the cached states of ``dem.py`` (``--workdir``: prepared there by
``python benchmarks/dem.py``), for each N, rho and friction law it times, as the minimum over
``--repeats`` calls (on a shared machine the minimum of a call much shorter than a time slice
is the least disturbed one): the dense variant's gather, pair arithmetic and scatter, the
whole dense force evaluation, the compacting one, the predictor and the corrector.
Times in microseconds per call; ``contacts`` is the fraction of the list entries in contact,
which decides between the two variants (``run_steps``).

**Whole step** (``--base DIR``): the same states are stepped by this tree and by the tree in
``DIR`` (each in its own process), ``--chunk`` steps in turn for ``--rounds`` rounds; each
process reports the CPU seconds of its chunks, and the script prints particle-steps per CPU
second (median over rounds) and the median of the per-round ratios. Both processes must end
in the same positions (printed: ``same bits``).

``--fresh`` starts every turn from a new engine on the state, as ``dem.py`` times it (a
state restarted without its springs rebuilds its list often in its first thousand steps);
``--no-parts`` skips the parts.

``--states FILE ...`` times any states written by ``dem.py`` instead of the cached ones (for
example those of a compression at the paper's wall speed, ``dem.py --prep-vc 2.5e-5``), with
each ``--friction``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent.parent
FRICTION_KT = {"kinetic": 0.0, "static": 0.8 * 4.934802200544679}  # as dem.py (KN_DEFAULT)


def state_path(workdir: Path, n: int, rho: float, friction: str) -> Path:
    kt = FRICTION_KT[friction]
    return workdir / f"state_n{n}_rho{rho:.3f}_kt{kt:.4f}_rp0.2_seed0_vc0.001.npz"


def load(path: Path) -> dict:
    if not path.exists():
        sys.exit(f"no cached state {path}: run `python benchmarks/dem.py` first (it prepares "
                 "and caches the states), or give --workdir")
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def engine_on(state: dict, kt: float):
    from forcetopo.simulate.engine import Engine
    from forcetopo.simulate.model import KN_DEFAULT
    return Engine(state["positions"], state["radii"], velocities=state["velocities"],
                  angular_velocities=state["angular_velocities"], kn=KN_DEFAULT, kt=kt,
                  e_n=0.5, mu=0.5, dt=0.02, walls=state["walls"], wall_speed=2.5e-5)


def best_us(f, repeats: int) -> float:
    f()
    b = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        b = min(b, time.perf_counter() - t0)
    return b * 1e6


def _scatter_stripes():
    """The dense scatter over all stripes in their order, compiled (no Python call per
    stripe)."""
    import numba

    from forcetopo.simulate import _kernels as K
    scatter_all = K._scatter_all

    @numba.njit
    def scatter(nstart, sstart, own, nj, T, frc, fn_sum):
        ns = sstart.shape[0] - 1
        for phase in range(2):
            for s in range(phase, ns, 2):
                scatter_all(nstart[sstart[s]], nstart[sstart[s + 1]], own, nj, T, frc, fn_sum,
                            False)

    return scatter


def parts(state: dict, kt: float, repeats: int) -> dict:
    """Minimum times [µs] of the force step's parts on ``state`` (after 100 steps)."""
    from forcetopo.simulate import _kernels as K
    e = engine_on(state, kt)
    e.run(100)
    n, nt, m, cap = e.n, e.g.shape[2], int(e.nstart[e.n]), e.nj.shape[0]
    own, rsum = np.empty(cap, dtype=np.int64), np.empty(cap)
    K.entry_owners(n, e.nstart, e.nj, e.rad_all, own, rsum)
    T = np.empty((K.NSCRATCH, cap))
    idx, oc = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    cs = np.empty(e.sstart.shape[0], dtype=np.int64)
    g0, xi0 = e.g.copy(), e.xi.copy()
    half_dt2 = 0.5 * 0.02 * 0.02
    out = {}

    def dense_force():
        e.xi[:] = xi0
        return K.forces_dense(n, nt, e.g, e.frc, e.rad_all, e.nstart, e.nj, e.xi, e.mb,
                              e.fn_sum, e.par, e.sstart, T, own, False, False)

    def fast_force():
        e.xi[:] = xi0
        return K.forces_fast(n, nt, e.g, e.frc, e.rad_all, e.nstart, e.nj, e.xi, e.mb,
                             e.fn_sum, e.par, e.sstart, T, idx, own, rsum, oc, cs, False)

    out["contacts"] = dense_force() / m
    K._gather_radii(0, n, e.rad_all, e.nstart, e.nj, T)
    out["gather"] = best_us(lambda: K._gather_all(0, m, e.g, own, e.nj, T), repeats)

    def pair():  # the gather restores the inputs that the pair arithmetic overwrites
        e.xi[:] = xi0
        K._gather_all(0, m, e.g, own, e.nj, T)
        K._pair_math_all(0, n, e.g, e.nstart, e.nj, T, e.xi, e.mb, e.par)

    out["pair"] = best_us(pair, repeats) - out["gather"]

    scatter = _scatter_stripes()
    out["scatter"] = best_us(lambda: scatter(e.nstart, e.sstart, own, e.nj, T, e.frc,
                                             e.fn_sum), repeats)
    out["dense force"] = best_us(dense_force, repeats)
    out["compacting force"] = best_us(fast_force, repeats)
    ref = e.ref.copy()
    out["predict"] = best_us(lambda: K.predict(n, e.g, ref), repeats)
    e.g[:] = g0
    out["correct"] = best_us(lambda: K.correct(n, e.g, e.frc, e.inv_m, e.inv_i, half_dt2),
                             repeats)
    e.g[:] = g0
    return out


_CHILD = r"""
import json, sys, time
import numpy as np
from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import KN_DEFAULT
with np.load(sys.argv[1], allow_pickle=False) as z:
    st = {k: z[k] for k in z.files}
kt = float(sys.argv[2])
fresh = sys.argv[3] == "fresh"
def engine():
    return Engine(st["positions"], st["radii"], velocities=st["velocities"],
                  angular_velocities=st["angular_velocities"], kn=KN_DEFAULT, kt=kt, e_n=0.5,
                  mu=0.5, dt=0.02, walls=st["walls"], wall_speed=2.5e-5)
e = engine()
e.run(10)
print("ready", flush=True)
for line in sys.stdin:
    k = int(line)
    if k == 0:
        break
    if fresh:  # a new engine on the state for every turn, as dem.py times it (not timed)
        e = engine()
    c0 = time.process_time()
    e.run(k)
    print(time.process_time() - c0, flush=True)
print(json.dumps(float(np.sum(e.positions * np.arange(1, 3)))), flush=True)
"""


def whole_step(path: Path, kt: float, base: Path, chunk: int, rounds: int, n: int,
               fresh: bool = False) -> dict:
    """Particle-steps per CPU second of this tree and of ``base``, stepped in turn (with
    ``fresh``, each turn from a new engine on the state)."""
    procs = {}
    for name, root in (("base", base), ("this", HERE)):
        env = dict(os.environ, PYTHONPATH=str(root), NUMBA_NUM_THREADS="1")
        procs[name] = subprocess.Popen([sys.executable, "-c", _CHILD, str(path), repr(kt),
                                        "fresh" if fresh else "on"],
                                       stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                       text=True, env=env, cwd=root)
        procs[name].stdout.readline()
    secs = {name: [] for name in procs}
    for _ in range(rounds):
        for name, p in procs.items():
            p.stdin.write(f"{chunk}\n")
            p.stdin.flush()
            secs[name].append(float(p.stdout.readline()))
    prints = {}
    for name, p in procs.items():
        p.stdin.write("0\n")
        p.stdin.flush()
        prints[name] = json.loads(p.stdout.readline())
        p.wait()
    ratios = [b / t for b, t in zip(secs["base"], secs["this"])]
    return {"base": n * chunk / statistics.median(secs["base"]),
            "this": n * chunk / statistics.median(secs["this"]),
            "ratio": statistics.median(ratios), "same_bits": prints["base"] == prints["this"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, nargs="+", default=[2000, 8000])
    p.add_argument("--rho", type=float, nargs="+", default=[0.65, 0.85, 0.90])
    p.add_argument("--friction", nargs="+", choices=sorted(FRICTION_KT),
                   default=["kinetic", "static"])
    p.add_argument("--repeats", type=int, default=40, help="calls per part (minimum reported)")
    p.add_argument("--base", type=Path, default=None,
                   help="an earlier tree (e.g. a git worktree) to time the whole step against")
    p.add_argument("--chunk", type=int, default=2000, help="steps per turn (--base)")
    p.add_argument("--rounds", type=int, default=5, help="turns of each tree (--base)")
    p.add_argument("--fresh", action="store_true",
                   help="--base: every turn from a new engine on the state (as dem.py times "
                        "it: a state restarted without springs rebuilds its list often at "
                        "first), not continuing the last turn")
    p.add_argument("--no-parts", action="store_true", help="skip the parts (with --base)")
    p.add_argument("--states", type=Path, nargs="+", default=None,
                   help="state files (.npz, as dem.py's) to time instead of the cached ones, "
                        "e.g. the marks of `dem.py --full-compression`; with each --friction")
    p.add_argument("--workdir", type=Path,
                   default=Path(tempfile.gettempdir()) / "forcetopo-bench-dem")
    args = p.parse_args(argv)
    if args.base is not None and not (args.base / "forcetopo").is_dir():
        sys.exit(f"--base {args.base}: no forcetopo package there; give a checkout, e.g. "
                 "`git worktree add --detach dem-base REV`")
    print(f"load average {os.getloadavg()[0]:.2f}")
    if args.states:
        cases = [(path, friction) for path in args.states for friction in args.friction]
    else:
        cases = [(state_path(args.workdir, n, rho, friction), friction)
                 for n in args.n for rho in args.rho for friction in args.friction]
    for path, friction in cases:
        state = load(path)
        n = len(state["radii"])
        rho = float(state["rho"])
        kt = FRICTION_KT[friction]
        if args.base is None or not args.no_parts:
            r = parts(state, kt, args.repeats)
            print(f"N={n} rho={rho:.2f} {friction}: contacts {r.pop('contacts'):.2f}; "
                  + ", ".join(f"{k} {v:.1f}" for k, v in r.items()) + " µs", flush=True)
        else:
            print(f"N={n} rho={rho:.2f} {friction}", flush=True)
        if args.base is not None:
            chunk = max(10, args.chunk * 2000 // n)
            w = whole_step(path, kt, args.base, chunk, args.rounds, n, args.fresh)
            print(f"  whole step{' (fresh engines)' if args.fresh else ''}, {chunk} steps x "
                  f"{args.rounds}: base {w['base']:.3g}, "
                  f"this {w['this']:.3g} particle-steps per CPU second, ratio "
                  f"{w['ratio']:.3f}, {'same bits' if w['same_bits'] else 'BITS DIFFER'}",
                  flush=True)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
