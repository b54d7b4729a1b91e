"""The solver's blurred-model kernels on fixed random inputs: a fingerprint of their results
and the median CPU time of a call, to compare two checkouts of forcetopo (same bits, same
speed) when a kernel is rewritten.

The kernels: ``_fit_kernels.blurred_normal_equations`` (cost, ``J^T J``, ``J^T r``) and
``blurred_bases`` on a random 40 x 40 grid (8 loads, 900 fitted pixels, 30 candidates), and
the per-contact start's zone costs ``contact_start._zone_costs`` / ``_zone_bounded`` on a
random 36 x 44 zone (500 scored pixels, 155 candidates). The fingerprint covers blur 1.5 px
and none, a fringe decay 0 and 0.3, dark and light field, with and without a fitted gain;
the times are those of the dark field, no decay, with a fitted gain. Run each checkout in its
own process, alternating, on one core::

    for c in OLD NEW OLD NEW; do PYTHONPATH=$c OMP_NUM_THREADS=1 NUMBA_NUM_THREADS=1 \\
        taskset -c 1 python benchmarks/solve_kernels.py --repeats 40; done

The fingerprints must be equal; the times are medians over ``--repeats`` calls [ms].
"""

from __future__ import annotations

import argparse
import hashlib
import time

import numpy as np


def _median_ms(call, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        call()
        times.append(time.process_time() - t0)
    return float(np.median(times)) * 1e3


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=40, help="calls timed per kernel")
    args = parser.parse_args(argv)
    from forcetopo.photo.solve import _fit_kernels as fk
    from forcetopo.photo.solve import contact_start as cs

    rng = np.random.default_rng(4)
    rows_n, cols_n, k = 40, 40, 8
    grid = rows_n * cols_n
    DT, ST = rng.normal(0, 1, (grid, k)), rng.normal(0, 1, (grid, k))
    sel = np.sort(rng.choice(grid, 900, replace=False)).astype(np.int64)
    obs = rng.uniform(0, 1, sel.size)
    q, trial = rng.normal(0, 0.5, k), rng.normal(0, 0.5, (k, 30))
    zr, zc = 36, 44
    cols = rng.normal(0, 1, (zr * zc, 6)) * np.array([3.0, 3.0, 2.0, 1.0, 2.0, 1.0])
    where = np.sort(rng.choice(zr * zc, 500, replace=False)).astype(np.int64)
    zobs = rng.uniform(0, 1, where.size)
    fn_c, ft_c = rng.uniform(0, 2, 155), rng.uniform(-0.5, 0.5, 155)
    prior = rng.uniform(0, 5, fn_c.size)
    digest = hashlib.sha256()
    times = {}
    for sigma in (1.5, 0.0):
        taps = cs._gaussian_taps(sigma)
        for decay in (0.0, 0.3):
            for dark in (True, False):
                for fit_gain in (True, False):
                    kk = k + 2 if fit_gain else k
                    JtJ, Jtr = np.zeros((kk, kk)), np.zeros(kk)
                    cost = fk.blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, 0.9,
                                                       0.05, 1.3, dark, fit_gain, taps, decay,
                                                       True, JtJ, Jtr)
                    for a in (np.float64(cost), JtJ, Jtr):
                        digest.update(a.tobytes())
                digest.update(fk.blurred_bases(DT, ST, rows_n, cols_n, sel, trial, 1.3, dark,
                                               taps, decay).tobytes())
        for dark in (True, False):
            zone = (cols, zr, zc, where, zobs, fn_c, ft_c, taps, 0.9, 0.05, dark)
            costs = cs._zone_costs(*zone)
            best = float(np.median(prior + costs))
            digest.update(costs.tobytes())
            digest.update(cs._zone_bounded(*zone, prior, 1.0, best, True).tobytes())
        JtJ, Jtr = np.zeros((k + 2, k + 2)), np.zeros(k + 2)
        zone = (cols, zr, zc, where, zobs, fn_c, ft_c, taps, 0.9, 0.05, True)
        zeros = np.zeros(fn_c.size)
        calls = {
            "normal equations": lambda: fk.blurred_normal_equations(
                DT, ST, rows_n, cols_n, sel, obs, q, 0.9, 0.05, 1.3, True, True, taps, 0.0,
                True, JtJ, Jtr),
            "bases": lambda: fk.blurred_bases(DT, ST, rows_n, cols_n, sel, trial, 1.3, True,
                                              taps, 0.0),
            "zone costs": lambda: cs._zone_costs(*zone),
            "zone bounded": lambda: cs._zone_bounded(*zone, zeros, 1.0, np.inf, True),
        }
        for name, call in calls.items():
            call()  # compiled or loaded before timing
            times[f"{name}, blur {sigma}"] = _median_ms(call, args.repeats)
    print("fingerprint", digest.hexdigest()[:16])
    for name, ms in times.items():
        print(f"{name}: {ms:.3f} ms")


if __name__ == "__main__":
    main()
