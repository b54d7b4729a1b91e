"""Speed of the threaded DEM sweep against one thread, on the same dense states.

Run by hand (never from the test suite)::

    python benchmarks/dem_threads.py                       # N = 8000 and 40,000, rho 0.85
    python benchmarks/dem_threads.py --n 8000 --steps 1000 --repeats 3

The engine uses more than one thread only from ``forcetopo.simulate.engine.MIN_THREADED_N``
disks on and in dense packings (``MIN_THREADED_CONTACT_FRACTION``); this script lifts both
bounds so that ``Engine(threads=k)`` runs :func:`forcetopo.simulate._kernels.thread_steps` on
``k`` Python threads at any size, and times it against the serial engine on the states of
``dem.py`` (``--friction``, kinetic by default, prepared at ``--prep-vc``, cached in ``--workdir``). The runs alternate (serial,
then each thread count, in every repeat); rates are particle-steps per second of wall clock
(bulk disks x steps / seconds of ``Engine.run``), medians over the repeats, and the speed-up
is the median of the per-repeat ratios. It also checks that every thread count ends in the
same bits as the serial run.

Only a quiet machine gives a meaningful wall-clock speed-up (two threads that wait for each
other at every step lose whenever one of them is descheduled): the script prints the load
average at the start and the end. It also prints the CPU seconds of every run and the
CPU-time ratio ``k * cpu(1 thread) / cpu(k threads)``, the speed-up the same runs would reach
with every thread on a core of its own (waiting at a barrier counts as CPU time, so an
imbalance between the threads lowers it); on a loaded machine that ratio is the better guide,
but it is an estimate, not a measurement.

``--work`` measures instead what does not depend on the load, on this one thread: the CPU
time per step of the serial engine (with and without its rebuild steps), of the threaded
sweep's whole work, and of each thread's share of it alone (:func:`work`), alternating and
medians over the repeats; the serial parts of a threaded run (at every rebuild: the rebuild,
the stripes' links and one serial step); and from them the bounds ``step / max(share)`` and,
with the serial parts, ``serial / (max(share) + serial parts)`` on the speed-up that the
same work allows with every thread on a core of its own (memory shared between the cores
and the waits at the barrier lower it further). ``taskset -c 1`` with the default mode puts
both threads on one core: the case of a partner thread that is descheduled at every step.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import dem  # noqa: E402

import forcetopo.simulate.engine as engine_module  # noqa: E402
import forcetopo.simulate._kernels as K  # noqa: E402
from forcetopo.simulate.engine import Engine, _share_stripes, _stripe_cost  # noqa: E402


def timed(state: dict, *, threads: int, nsteps: int, kt: float = 0.0) -> tuple[float, float, Engine]:
    """Particle-steps per second of ``nsteps`` steps from ``state`` with ``threads``, and the
    CPU seconds of the process (all threads) they took."""
    e = Engine(state["positions"], state["radii"], velocities=state["velocities"],
               angular_velocities=state["angular_velocities"], kn=dem.KN_DEFAULT, kt=kt,
               e_n=dem.E_N, mu=dem.MU, dt=dem.DT, walls=state["walls"],
               wall_speed=dem.VC_PAPER, threads=threads)
    e.run(3)  # compile outside the timing
    c0 = time.process_time()
    t0 = time.perf_counter()
    e.run(nsteps)
    wall = time.perf_counter() - t0
    return e.n * nsteps / wall, time.process_time() - c0, e


def _engine(state: dict, kt: float) -> Engine:
    return Engine(state["positions"], state["radii"], velocities=state["velocities"],
                  angular_velocities=state["angular_velocities"], kn=dem.KN_DEFAULT, kt=kt,
                  e_n=dem.E_N, mu=dem.MU, dt=dem.DT, walls=state["walls"],
                  wall_speed=dem.VC_PAPER, threads=1)


def _share_steps(e: Engine, nsteps: int, k: int, t: int | None, cost=None) -> float:
    """CPU seconds per step of the threaded sweep's work on this thread alone, over
    ``nsteps`` steps: all stripes (``t`` None: the sweep on one thread) or the stripes of
    thread ``t`` of ``k`` (the rest of the packing frozen: only the timing is meant). Only
    the sweep's steps are timed: the scratch, the links of each list and the steps with a
    rebuild (on one thread, as the engine takes them) are not."""
    done = 0
    swept = 0
    cpu = 0.0
    while done < nsteps:
        full = _share_stripes(e.nstart, e.sstart, k, cost)
        sub = (np.array([0, e.sstart.shape[0] - 1], dtype=np.int64) if t is None
               else full[t:t + 2].copy())
        T, W, tj, xk, own, rsum = e._sweep_scratch(e.nj.shape[0], k)
        xstart = np.empty(e.sstart.shape[0], dtype=np.int64)
        K.stripe_links(e.n, e.nstart, e.nj, e.sstart, full if t is not None else sub, tj,
                       xk, xstart)
        K.entry_owners(e.n, e.nstart, e.nj, e.rad_all, own, rsum)
        sync = np.zeros(8 * (k + 1), dtype=np.int64)
        d2 = np.zeros(16 * k)
        c0 = time.process_time()
        took = int(K.thread_steps(
            0, 1, nsteps - done, e.step, False, e.n, e.g, e.frc, e.rad_all, e.inv_m, e.inv_i,
            e.accum, e.fn_sum, e.nstart, e.nj, e.xi, e.mb, e.ref, e.tref, e.sstart, e.par,
            e.wall0, e.wlo, e.woff, T, W, own, tj, xk, xstart, sub, sync, d2,
            np.zeros(8 * k, dtype=np.int64)))
        cpu += time.process_time() - c0
        e.step += took
        done += took
        swept += took
        if done < nsteps:  # the rebuild step, untimed
            # (the largest slot decides as the current one does, the other holding a value
            # within half the skin; it also suits a sweep with one slot a thread)
            e._run_serial(1, False, True, float(d2.max()), record=False)
            done += 1
    return cpu / max(swept, 1)


def work(state: dict, kt: float, nsteps: int, repeats: int, k: int) -> dict:
    """CPU seconds per step on this one thread of: the serial engine (``serial``), the
    threaded sweep's whole work (``sweep``) and the share of each of ``k`` threads
    (``share t``), alternating, medians over ``repeats``; and the shares' list entries and
    disks. Load-independent measures of the threaded algorithm: its work inflation
    ``sweep / serial`` and the speed-up bound ``serial / max(share)``."""
    base = _engine(state, kt)
    base.run(20)  # compile, and a list for the state
    st = base.get_state()
    _share_steps(Engine.from_state(st, threads=1), 2, k, None)  # compile the sweep
    times = {"serial": [], "sweep": [], **{f"share {t}": [] for t in range(k)}}
    for _ in range(repeats):
        for name in times:
            e = Engine.from_state(st, threads=1)
            if name == "serial":  # (its rebuild steps included: a few per cent)
                c0 = time.process_time()
                e._run_serial(nsteps, False, record=False)
                times[name].append((time.process_time() - c0) / nsteps)
            else:
                t = None if name == "sweep" else int(name.split()[1])
                times[name].append(_share_steps(e, nsteps, k, t))
    # the shares again, the stripes shared as the engine does after a threaded call: by the
    # cost per unit each share took (its median time here, on this thread)
    e = Engine.from_state(st, threads=1)
    bounds = _share_stripes(e.nstart, e.sstart, k)
    cost = _stripe_cost(None, e.nstart, e.sstart, bounds,
                        np.array([statistics.median(times[f"share {t}"]) for t in range(k)]))
    again = {t: [] for t in range(k)}
    for _ in range(repeats):
        for t in range(k):
            again[t].append(_share_steps(Engine.from_state(st, threads=1), nsteps, k, t, cost))
    rebuilds = []
    for _ in range(repeats):  # the serial parts of a threaded run: a rebuild, the links
        e = Engine.from_state(st, threads=1)
        lines = e.wall_positions
        c0 = time.process_time()
        e.nj, e.xi, e.mb, e.rec, e.sstart = K.rebuild(
            e.n, e.g, e.rad_all, e.inv_m, e.inv_i, e.order, e.accum, e.nstart, e.nj, e.xi,
            e.mb, e.rec, e.ref, e.par, lines, e.wlo, e.woff, e._rmax, e.par[K.P_KT] > 0.0)
        c1 = time.process_time()
        bounds = _share_stripes(e.nstart, e.sstart, k)
        T, W, tj, xk, own, rsum = e._sweep_scratch(e.nj.shape[0], k)
        xstart = np.empty(e.sstart.shape[0], dtype=np.int64)
        K.stripe_links(e.n, e.nstart, e.nj, e.sstart, bounds, tj, xk, xstart)
        K.entry_owners(e.n, e.nstart, e.nj, e.rad_all, own, rsum)
        rebuilds.append((c1 - c0, time.process_time() - c1))
    e = Engine.from_state(st, threads=1)
    r0 = e.n_rebuilds
    e.run(nsteps)
    nreb = e.n_rebuilds - r0
    m = int(e.nstart[e.n])
    frac = float(np.count_nonzero(e.rec[0, :m] > 0.0)) / m  # contacts per list entry
    bounds = _share_stripes(e.nstart, e.sstart, k)
    shares = [(int(e.nstart[e.sstart[bounds[t + 1]]] - e.nstart[e.sstart[bounds[t]]]),
               int(e.sstart[bounds[t + 1]] - e.sstart[bounds[t]])) for t in range(k)]
    return {"median": {n: statistics.median(v) for n, v in times.items()},
            "rebuild": statistics.median(a for a, _ in rebuilds),
            "links": statistics.median(b for _, b in rebuilds),
            "rebuilds": int(nreb), "contact_fraction": frac,
            "reshared": [statistics.median(again[t]) for t in range(k)],
            "all": times, "shares": shares, "stripes": int(e.sstart.shape[0] - 1)}


def parts(state: dict, kt: float, repeats: int, calls: int = 40) -> dict:
    """The least over ``repeats`` rounds of the CPU µs per call of the threaded sweep's parts
    and of their serial counterparts, each called ``calls`` times on one state in turn (two
    threads' stripe links): ``gather``, ``pair`` (shared by both), ``finish`` (every
    stripe's :func:`finish_stripe`), ``advance`` (:func:`advance_range` of all disks),
    ``serial gear`` (``correct_predict`` + ``_moved``) and ``serial forces``
    (``forces_dense``: gather, pair, zeroing and scatter). With static friction the repeated
    force calls grow the springs until contacts are capped: compare kinetic figures."""
    import numba

    e = _engine(state, kt)
    e.run(20)
    n = e.n
    T, W, tj, xk, own, rsum = e._sweep_scratch(e.nj.shape[0], 2)
    bounds = _share_stripes(e.nstart, e.sstart, 2)
    xstart = np.empty(e.sstart.shape[0], dtype=np.int64)
    K.stripe_links(n, e.nstart, e.nj, e.sstart, bounds, tj, xk, xstart)
    K.entry_owners(n, e.nstart, e.nj, e.rad_all, own, rsum)
    T2 = np.empty_like(T)
    K._gather_radii(0, n, e.rad_all, e.nstart, e.nj, T)
    K._gather_radii(0, n, e.rad_all, e.nstart, e.nj, T2)
    half = 0.5 * dem.DT ** 2
    thr2 = (0.5 * e.par[K.P_SKIN]) ** 2
    ns = e.sstart.shape[0] - 1

    @numba.njit
    def finish_all(ns, frc, nstart, nj, own, T, W, tj, xk, xstart, fn_sum, sstart):
        for a in range(ns):
            K.finish_stripe(a, frc, nstart, nj, own, T, W, tj, xk, xstart, fn_sum, sstart,
                            False)

    fns = {
        "gather": lambda: K._gather_all(0, e.nstart[n], e.g, own, e.nj, T),
        "pair": lambda: K._pair_math_all(0, n, e.g, e.nstart, e.nj, T, e.xi, e.mb, e.par),
        "finish": lambda: finish_all(ns, e.frc, e.nstart, e.nj, own, T, W, tj, xk, xstart,
                                     e.fn_sum, e.sstart),
        "advance": lambda: K.advance_range(0, n, e.g, e.frc, e.inv_m, e.inv_i, e.fn_sum,
                                           e.accum, e.ref, False, half, True, thr2),
        "serial gear": lambda: (K.correct_predict(n, e.g, e.frc, e.inv_m, e.inv_i, half),
                                K._moved(n, e.g, e.ref, thr2, e.ref, np.inf)),
        "serial forces": lambda: K.forces_dense(n, e.g.shape[2], e.g, e.frc, e.rad_all,
                                                e.nstart, e.nj, e.xi, e.mb, e.fn_sum, e.par,
                                                e.sstart, T2, own, False, True),
    }
    g0 = e.g.copy()
    xi0 = e.xi.copy()
    for f in fns.values():  # compile
        f()
    out = {name: [] for name in fns}
    for _ in range(repeats):
        for name, f in fns.items():
            e.g[...] = g0
            e.xi[...] = xi0
            c0 = time.process_time()
            for _ in range(calls):
                f()
            out[name].append(1e6 * (time.process_time() - c0) / calls)
    return {name: min(v) for name, v in out.items()}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, nargs="+", default=[8000, 40_000])
    p.add_argument("--threads", type=int, nargs="+", default=[2])
    p.add_argument("--steps", type=int, default=2000)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rho", type=float, default=0.85)
    p.add_argument("--timed", action="store_true",
                   help="threaded runs as the engine makes them by default: timed stretches "
                        "that fall back to one thread where that is faster (without: the "
                        "threaded sweep throughout)")
    p.add_argument("--friction", choices=sorted(dem.FRICTION_KT), default="kinetic")
    p.add_argument("--prep-vc", type=float, default=None,
                   help="preparation wall speed (default: 1e-3 below N = 20,000, else 1e-2)")
    p.add_argument("--workdir", type=Path,
                   default=Path(tempfile.gettempdir()) / "forcetopo-bench-dem",
                   help="cache of the prepared states (shared with dem.py)")
    p.add_argument("--work", action="store_true",
                   help="instead of wall-clock speed-ups, the load-independent work measures "
                        "of the threaded sweep on this one thread (work()): CPU time per step "
                        "of the serial engine, the sweep's whole work and each thread's share")
    p.add_argument("--parts", action="store_true",
                   help="the CPU time of the threaded sweep's parts and of their serial "
                        "counterparts on one thread (parts()), least of --repeats rounds")
    args = p.parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    engine_module.MIN_THREADED_N = 0
    engine_module.MIN_THREADED_CONTACT_FRACTION = 0.0
    engine_module.TIMED_STRETCHES = args.timed  # default: the sweep itself, untimed
    print(f"load average at the start: {os.getloadavg()}")
    for n in args.n:
        vc = args.prep_vc or (1e-3 if n < 20_000 else 1e-2)
        kt = dem.FRICTION_KT[args.friction]
        state = dem.prepare_states(n, [args.rho], kt=kt, rp=0.2, seed=0, prep_vc=vc,
                                   workdir=args.workdir, reuse=True)[args.rho]
        if args.parts:
            r = parts(state, kt, args.repeats)
            print(f"N={n} rho={float(state['rho']):.3f} {args.friction}, CPU us per call, "
                  f"least of {args.repeats} rounds: "
                  + ", ".join(f"{name} {v:.1f}" for name, v in r.items()), flush=True)
            continue
        if args.work:
            for k in args.threads:
                w = work(state, kt, args.steps, args.repeats, k)
                m = w["median"]
                shares = [m[f"share {t}"] for t in range(k)]
                # serial parts per step: at each rebuild the rebuild, one serial step and the
                # links of the new list, spread over the steps between rebuilds
                per = w["rebuilds"] / args.steps
                step1 = m["serial"] - per * w["rebuild"]  # a serial step without rebuilds
                ser = per * (w["rebuild"] + w["links"] + step1)
                bound = m["serial"] / (max(shares) + ser)
                print(f"N={n} rho={float(state['rho']):.3f} {args.friction}, {k} threads, "
                      f"{args.steps} steps x {args.repeats}, contacts per entry "
                      f"{w['contact_fraction']:.2f}: CPU us/step serial "
                      f"{1e6 * m['serial']:.1f} ({1e6 * step1:.1f} without its rebuilds), "
                      f"sweep on one thread {1e6 * m['sweep']:.1f} (work inflation "
                      f"{m['sweep'] / step1:.3f}), shares "
                      f"{' '.join(f'{1e6 * x:.1f}' for x in shares)} (sum "
                      f"{1e6 * sum(shares):.1f}, max/mean {k * max(shares) / sum(shares):.3f})"
                      f", re-shared by their times "
                      f"{' '.join(f'{1e6 * x:.1f}' for x in w['reshared'])} (max/mean "
                      f"{k * max(w['reshared']) / sum(w['reshared']):.3f}, bound "
                      f"{step1 / max(w['reshared']):.2f})"
                      f"; bound on the speed-up step/max(share) "
                      f"{step1 / max(shares):.2f}; entries/disks per share "
                      f"{' '.join(f'{a}/{b}' for a, b in w['shares'])} of {w['stripes']} "
                      f"stripes; {w['rebuilds']} rebuilds in "
                      f"{args.steps} steps, rebuild {1e3 * w['rebuild']:.2f} ms, links "
                      f"{1e3 * w['links']:.2f} ms: serial part {1e6 * ser:.1f} us/step, "
                      f"bound with it {bound:.2f} (re-shared "
                      f"{m['serial'] / (max(w['reshared']) + ser):.2f})", flush=True)
            continue
        rates = {k: [] for k in [1, *args.threads]}
        cpu = {k: [] for k in [1, *args.threads]}
        same = True
        for _ in range(args.repeats):
            r1, c1, e1 = timed(state, threads=1, nsteps=args.steps, kt=kt)
            rates[1].append(r1)
            cpu[1].append(c1)
            for k in args.threads:
                rk, ck, ek = timed(state, threads=k, nsteps=args.steps, kt=kt)
                rates[k].append(rk)
                cpu[k].append(ck)
                same &= bool(np.array_equal(e1.positions, ek.positions)
                             and np.array_equal(e1.instant_force(), ek.instant_force()))
        for k in args.threads:
            ratio = statistics.median(b / a for a, b in zip(rates[1], rates[k]))
            est = statistics.median(k * a / b for a, b in zip(cpu[1], cpu[k]))
            print(f"N={n} rho={float(state['rho']):.3f} {args.friction}, {args.steps} steps: 1 thread "
                  f"{statistics.median(rates[1]):.3g}, {k} threads "
                  f"{statistics.median(rates[k]):.3g} particle-steps/s, speed-up {ratio:.2f} "
                  f"(per repeat: {' '.join(f'{b / a:.2f}' for a, b in zip(rates[1], rates[k]))})"
                  f"; CPU s 1 thread {' '.join(f'{c:.2f}' for c in cpu[1])}, {k} threads "
                  f"{' '.join(f'{c:.2f}' for c in cpu[k])}, CPU-time ratio {est:.2f}"
                  f"; same bits as one thread: {same}", flush=True)
    print(f"load average at the end: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
