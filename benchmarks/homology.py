"""Benchmark: forcetopo.homology.betti_curve against GUDHI and Cubical Ripser.

Images of random overlapping disks (each painted with a random value, background 0, about
10 pixels per diameter, like force images) at 1024^2, 2048^2 and 4096^2; Betti curves at 128
thresholds, single thread, all three computed on the same image in the same run, and checked
to give identical curves. Prints median and minimum seconds (runs of the three methods are
interleaved, so they share the machine's load), ratios, and peak memory.

Peak memory is measured two ways:

* ``tracemalloc``: peak of the memory NumPy allocates during the call (in-process; for
  betti_curve every large array is allocated by NumPy, the kernels allocate none);
* ``maxrss``: in a fresh subprocess, after the image is built and the code is warmed up,
  the peak resident set size is reset (``echo 5 > /proc/self/clear_refs``, Linux) and the
  peak reached during one call (``VmHWM`` in ``/proc/self/status``) minus the resident size
  before it (``VmRSS``) is reported. This covers the C++ allocations of GUDHI and cripser
  that tracemalloc cannot see.

cripser is GPL: it is imported here only, never by the package.

Usage::

    python benchmarks/homology.py                      # 1024, 2048, 4096
    python benchmarks/homology.py --sizes 1024 2048 --repeats 5
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
import time
import tracemalloc

import numpy as np

from forcetopo._numba import jit
from forcetopo.homology import betti_curve

N_THRESHOLDS = 128


@jit
def _paint_disks(img, centers, radii, values):
    height, width = img.shape
    for k in range(radii.shape[0]):
        r0 = centers[k, 0]
        c0 = centers[k, 1]
        rad = radii[k]
        lo_r = max(0, int(np.floor(r0 - rad)))
        hi_r = min(height - 1, int(np.ceil(r0 + rad)))
        lo_c = max(0, int(np.floor(c0 - rad)))
        hi_c = min(width - 1, int(np.ceil(c0 + rad)))
        for i in range(lo_r, hi_r + 1):
            for j in range(lo_c, hi_c + 1):
                if (i - r0) ** 2 + (j - c0) ** 2 <= rad * rad:
                    img[i, j] = values[k]


def disk_image(side: int, seed: int = 0, diameter: float = 10.0) -> np.ndarray:
    """Random overlapping disks (radius 0.4..0.6 diameter, area fraction ~0.9 before
    overlap), each painted with an exponential random value of mean 1; float64."""
    rng = np.random.default_rng(seed)
    n = int(0.9 * side * side / (np.pi * (diameter / 2) ** 2))
    centers = rng.uniform(0, side, size=(n, 2))
    radii = rng.uniform(0.4, 0.6, size=n) * diameter
    values = rng.exponential(1.0, size=n)
    img = np.zeros((side, side))
    _paint_disks(img, centers, radii, values)
    return img


def noise_image(side: int, seed: int = 0) -> np.ndarray:
    """Uniform noise in [0, 1): every pixel its own plateau, the worst case for forcetopo."""
    return np.random.default_rng(seed).random((side, side))


IMAGES = {"disks": disk_image, "noise": noise_image}


def thresholds_for(img: np.ndarray) -> np.ndarray:
    """128 thresholds from 0 to the 99.9th percentile, nudged off the pixel values so that
    GUDHI's and cripser's closed sublevel sets give the same sets as ``image > t``."""
    thr = np.linspace(0.0, np.quantile(img, 0.999), N_THRESHOLDS)
    values = np.unique(img)
    hit = np.isin(thr, values)
    thr[hit] = np.nextafter(thr[hit], np.inf)
    assert not np.isin(thr, values).any()
    return thr


def _counts(dims, births, deaths, thr):
    """b0, b1 of ``image > t`` from a diagram of the sublevel filtration of ``-image``:
    a pair (b, d) is alive just below level ``-t`` when ``b < -t <= d``."""
    out = np.zeros((2, thr.size), dtype=np.int64)
    for dim in (0, 1):
        sel = dims == dim
        b = np.sort(births[sel])
        d = np.sort(deaths[sel])
        s = -thr
        out[dim] = np.searchsorted(b, s, side="left") - np.searchsorted(d, s, side="left")
    return out


def run_forcetopo(img, thr):
    curve = betti_curve(img, thr, min_hole_area=0)
    return np.stack([curve.b0, curve.b1])


def run_gudhi(img, thr):
    import gudhi

    cc = gudhi.CubicalComplex(top_dimensional_cells=-img)
    cc.compute_persistence(homology_coeff_field=2, min_persistence=0)
    out = []
    for dim in (0, 1):
        dgm = cc.persistence_intervals_in_dimension(dim)
        out.append(dgm.reshape(-1, 2))
    dims = np.concatenate([np.full(len(d), k) for k, d in enumerate(out)])
    pairs = np.concatenate(out)
    return _counts(dims, pairs[:, 0], pairs[:, 1], thr)


def run_cripser(img, thr):
    import cripser

    ph = cripser.compute_ph(-img, filtration="T", maxdim=1, location="no", n_threads=1)
    ph = np.asarray(ph)
    return _counts(ph[:, 0].astype(int), ph[:, 1], ph[:, 2], thr)


METHODS = {"forcetopo": run_forcetopo, "gudhi": run_gudhi, "cripser": run_cripser}


def _warm_up(name):
    small = disk_image(64, seed=1)
    METHODS[name](small, thresholds_for(small))


def measure_times(names, img, thr, rounds, repeats):
    """Interleaved timing, so that every method sees the same load on a shared machine: in
    each of ``rounds`` rounds forcetopo runs ``repeats`` times, then every peer once.
    Returns {name: list of seconds} and {name: result}."""
    times = {name: [] for name in names}
    results = {}
    for _ in range(rounds):
        for name in names:
            for _ in range(repeats if name == "forcetopo" else 1):
                t0 = time.perf_counter()
                results[name] = METHODS[name](img, thr)
                times[name].append(time.perf_counter() - t0)
    return times, results


def time_kernels(wrapper_module, call, repeats, clock=time.perf_counter):
    """Median seconds per kernel of forcetopo.homology._kernels over ``repeats`` calls of
    ``call()``, the kernels being looked up through ``wrapper_module._kernels`` (the module
    of the wrapper timed); returns the median of the whole calls and ``{kernel: seconds}``
    for the kernels used."""
    import types

    from forcetopo.homology import _kernels

    spent = {name: [] for name in _kernels.__all__}
    timed = types.SimpleNamespace()
    for name in _kernels.__all__:
        def wrapper(*args, _kernel=getattr(_kernels, name), _name=name):
            t0 = clock()
            out = _kernel(*args)
            spent[_name][-1] += clock() - t0
            return out
        setattr(timed, name, wrapper)
    totals = []
    wrapper_module._kernels = timed
    try:
        for _ in range(repeats):
            for name in spent:
                spent[name].append(0.0)
            t0 = clock()
            call()
            totals.append(clock() - t0)
    finally:
        wrapper_module._kernels = _kernels
    return float(np.median(totals)), {n: float(np.median(v)) for n, v in spent.items()
                                      if any(v)}


def profile_kernels(img, thr, repeats):
    """Median seconds per kernel of forcetopo.homology over ``repeats`` betti_curve calls."""
    from forcetopo.homology import curves

    return time_kernels(curves, lambda: betti_curve(img, thr, min_hole_area=0), repeats)


def measure_tracemalloc(name, img, thr):
    tracemalloc.start()
    tracemalloc.reset_peak()
    METHODS[name](img, thr)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak


def _status_kib(field):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"{field} not in /proc/self/status")


def _maxrss_child(name, kind, side, seed):
    img = IMAGES[kind](side, seed)
    thr = thresholds_for(img)
    _warm_up(name)
    with open("/proc/self/clear_refs", "w") as fh:  # reset the peak RSS (VmHWM, ru_maxrss)
        fh.write("5")
    before = _status_kib("VmRSS")
    METHODS[name](img, thr)
    # VmHWM is the address space's high-water mark, reset above; ru_maxrss also folds in the
    # peak recorded when earlier threads exited, which clear_refs does not reset
    peak = _status_kib("VmHWM")
    print(json.dumps({"delta_bytes": (peak - before) * 1024}))


def measure_maxrss(name, kind, side, seed):
    out = subprocess.run([sys.executable, __file__, "--maxrss-child", name, kind, str(side),
                          str(seed)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])["delta_bytes"]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[1024, 2048, 4096])
    parser.add_argument("--repeats", type=int, default=5,
                        help="forcetopo runs per round (default 5)")
    parser.add_argument("--peer-repeats", type=int, default=3,
                        help="rounds, i.e. runs of GUDHI and cripser (default 3; 1 at 4096^2)")
    parser.add_argument("--no-gudhi", action="store_true", help="skip GUDHI (slow)")
    parser.add_argument("--no-memory", action="store_true", help="skip memory measurements")
    parser.add_argument("--image", choices=sorted(IMAGES), default="disks",
                        help="random overlapping disks (default) or uniform noise")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--profile", action="store_true",
                        help="only print forcetopo's time per kernel at each size")
    parser.add_argument("--maxrss-child", nargs=4, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.maxrss_child:
        name, kind, side, seed = args.maxrss_child
        _maxrss_child(name, kind, int(side), int(seed))
        return 0

    if args.profile:
        _warm_up("forcetopo")
        for side in args.sizes:
            img = IMAGES[args.image](side, args.seed)
            total, per_kernel = profile_kernels(img, thresholds_for(img), max(args.repeats, 7))
            print(f"{args.image} {side}x{side}: betti_curve median {total:.3f} s")
            for name, sec in per_kernel.items():
                print(f"  {name:16s} {sec:.4f} s  {sec / total:5.1%}")
        return 0
    names = ["forcetopo", "cripser"] + ([] if args.no_gudhi else ["gudhi"])
    print(f"# machine: {platform.processor() or platform.machine()}, "
          f"{platform.python_implementation()} {platform.python_version()}, "
          f"numpy {np.__version__}; single thread; {N_THRESHOLDS} thresholds")
    for name in names:
        _warm_up(name)
    for side in args.sizes:
        img = IMAGES[args.image](side, args.seed)
        thr = thresholds_for(img)
        image_mb = img.nbytes / 2**20
        print(f"\n## {args.image} {side}x{side} float64 image ({image_mb:.0f} MiB), "
              f"{np.unique(img).size} distinct values")
        rounds = 1 if side >= 4096 else args.peer_repeats
        times, results = measure_times(names, img, thr, rounds, args.repeats)
        rows = {}
        for name in names:
            row = {"median": float(np.median(times[name])), "min": float(np.min(times[name])),
                   "n": len(times[name])}
            if not args.no_memory:
                # tracemalloc sees NumPy allocations only, so it is run for forcetopo alone
                if name == "forcetopo":
                    row["tracemalloc"] = measure_tracemalloc(name, img, thr) / 2**20
                row["maxrss"] = measure_maxrss(name, args.image, side, args.seed) / 2**20
            rows[name] = row
        ref = rows["forcetopo"]
        for name in names:
            same = np.array_equal(results[name], results["forcetopo"])
            row = rows[name]
            mem = ""
            if "maxrss" in row:
                if "tracemalloc" in row:
                    mem = (f"  tracemalloc peak {row['tracemalloc']:7.1f} MiB "
                           f"({row['tracemalloc'] / image_mb:4.2f}x image)")
                else:
                    mem = f"  tracemalloc peak {'n/a':>7s}                 "
                mem += (f"  RSS peak {row['maxrss']:7.1f} MiB "
                        f"({row['maxrss'] / image_mb:5.2f}x image)")
            print(f"{name:10s} median {row['median']:8.3f} s  min {row['min']:8.3f} s "
                  f"(n={row['n']:2d})  ratio to forcetopo: median "
                  f"{row['median'] / ref['median']:6.1f}x  min {row['min'] / ref['min']:6.1f}x"
                  f"{mem}  curves identical: {same}")
        if not all(np.array_equal(results[n], results["forcetopo"]) for n in names):
            print("MISMATCH between methods", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
