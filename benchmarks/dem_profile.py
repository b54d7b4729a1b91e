"""The DEM step's parts timed inside the running step, and the contacts they work on.

Run by hand (never from the test suite)::

    python benchmarks/dem_profile.py --friction static --states STATE.npz ...

``dem_kernels.py`` times each part of the force step alone, as the minimum of repeated calls
on one state. That misses what the running step sees: the contacts change as the state
evolves (a loose state restarted with zero springs can lose most of its contacts within a
few thousand steps), and the parts run one after another on caches the others left.
This script times the parts inside ``run_steps`` itself: it copies the ``forcetopo`` package
of this tree (or ``--tree``) into a temporary directory, inserts reads of the processor's
cycle counter (``llvm.readcyclecounter``, a constant-rate clock) between the parts of the
serial step loop, and steps each state in blocks of ``--block`` steps. Per block it prints
the median over the compacting steps that used the near entries of: the number of contacts
and of near entries, each part's time and the whole step [µs], and the CPU time per step of
the block. Medians of per-step times are robust to the time slices a loaded machine takes
away (they inflate a step's whole time, and the CPU time per step, not its median).

The parts: ``walls+test`` (wall disks placed, the displacement counts, and the Gear predictor
at a run's first step only), ``near gather``, ``spring reset`` (static friction), ``pair``
(the contact law on the gathered contacts), ``zeroing+stripes``, ``scatter``,
``corrector+predictor`` (this step's corrector and the next step's predictor, one pass). A
dense step (``forces_dense``, written out in the loop) is timed by its own parts: ``gather``
(the pair data of every list entry), ``pair`` (the contact law on every entry, the capped
ones redone), ``zeroing`` and ``scatter``; its line gives the median over the block's dense
steps. The list rebuilds of a block are counted, with the median time of one and their
share of a step. The copy is patched by
exact text: if the step loop of ``_kernels.py`` has changed, the script says which anchor is
missing and stops. The instrumented copy is the only code that runs; this tree is untouched.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent
FRICTION_KT = {"kinetic": 0.0, "static": 0.8 * 4.934802200544679}  # as dem.py (KN_DEFAULT)

#: slots of the per-step record (``tref[16 + 16 s + slot]``, s the step of the run)
PARTS = {1: "walls+test", 3: "near gather", 4: "spring reset", 11: "pair",
         12: "zeroing+stripes", 13: "scatter", 7: "corrector+predictor"}
#: the parts of a dense step (``forces_dense`` written out in the loop)
DENSE_PARTS = {1: "walls+test", 6: "gather", 11: "pair", 12: "zeroing", 13: "scatter",
               7: "corrector+predictor"}
WHOLE, NEAR_STEP, CONTACTS, NEAR = 8, 9, 14, 15
DENSE_STEP, ENTRIES, REBUILD = 10, 0, 2

_COUNTER = '''
from numba.extending import intrinsic as _intrinsic
from numba.core import types as _types
from llvmlite import ir as _ir


@_intrinsic
def _cycles(typingctx):
    def codegen(context, builder, signature, args):
        fnty = _ir.FunctionType(_ir.IntType(64), [])
        fn = builder.module.declare_intrinsic("llvm.readcyclecounter", fnty=fnty)
        return builder.call(fn, [])
    return _types.int64(), codegen


@jit
def cycles_now():
    return _cycles()
'''

# (anchor in run_steps, replacement): each anchor must occur exactly once in run_steps
_STEP_PATCHES = [
    ("        if has_walls:\n            set_walls(",
     "        c0 = _cycles()\n        if has_walls:\n            set_walls("),
    ("        if dmax > half_skin:\n            lines",
     "        c1 = _cycles()\n        R[1] += c1 - c0\n        if dmax > half_skin:\n"
     "            lines"),
    ("        last = s == nsteps - 1\n",
     "        c2 = _cycles()\n        R[2] += c2 - c1\n        last = s == nsteps - 1\n"),
    ("                    _reset_springs(npc, pidx, xi)\n",
     "                    c3 = _cycles()\n                    R[3] += c3 - c2\n"
     "                    _reset_springs(npc, pidx, xi)\n"
     "                    R[4] += _cycles() - c3\n                    R[9] += 1\n"),
    ("                elif near_ok:\n                    nc = _gather_near_rows(mn, near, nown, "
     "nnj, nrs, g, rad, xi, mb, T, idx,\n                                           oc)\n",
     "                elif near_ok:\n                    nc = _gather_near_rows(mn, near, nown, "
     "nnj, nrs, g, rad, xi, mb, T, idx,\n                                           oc)\n"
     "                    R[3] += _cycles() - c2\n                    R[9] += 1\n"),
    ("                    tnear = t\n",
     "                    tnear = t\n                    R[5] += _cycles() - c2\n"),
    ("                _compact_finish(nc, N, Nt, nj, xi, frc, fn_sum, par, sstart, T, idx, oc, "
     "cs,\n                                accumulate)\n",
     "                c4 = _cycles()\n                _pair_math(0, nc, T, par)\n"
     "                c6 = _cycles()\n                R[11] += c6 - c4\n"
     "                for d in range(3):\n                    for i in range(Nt):\n"
     "                        frc[d, i] = 0.0\n                if accumulate:\n"
     "                    for i in range(Nt):\n                        fn_sum[i] = 0.0\n"
     "                _stripe_contacts(nc, oc, sstart, cs)\n"
     "                c7 = _cycles()\n                R[12] += c7 - c6\n"
     "                for phase in range(2):\n"
     "                    for s2 in range(phase, sstart.shape[0] - 1, 2):\n"
     "                        _scatter_flat(cs[s2], cs[s2 + 1], N, nj, xi, T, idx, oc, frc, "
     "fn_sum,\n                                      accumulate, kt_on)\n"
     "                R[13] += _cycles() - c7\n"),
    ("                nc = forces_dense(N, Nt, g, frc, rad, nstart, nj, xi, mb, fn_sum, par, "
     "sstart,\n                                  T, own, accumulate, radii_ready)\n",
     "                c4 = _cycles()\n                if not radii_ready:\n"
     "                    _gather_radii(0, N, rad, nstart, nj, T)\n"
     "                _gather_all(0, nstart[N], g, own, nj, T)\n"
     "                c6 = _cycles()\n                R[6] += c6 - c4\n"
     "                nc = _pair_math_all(0, N, g, nstart, nj, T, xi, mb, par)\n"
     "                c7 = _cycles()\n                R[11] += c7 - c6\n"
     "                for d in range(3):\n                    for i in range(Nt):\n"
     "                        frc[d, i] = 0.0\n                if accumulate:\n"
     "                    for i in range(Nt):\n                        fn_sum[i] = 0.0\n"
     "                c8 = _cycles()\n                R[12] += c8 - c7\n"
     "                for phase in range(2):\n"
     "                    for s2 in range(phase, sstart.shape[0] - 1, 2):\n"
     "                        _scatter_all(nstart[sstart[s2]], nstart[sstart[s2 + 1]], own, nj, "
     "T, frc,\n                                     fn_sum, accumulate)\n"
     "                R[13] += _cycles() - c8\n                R[10] += 1\n"
     "                R[0] = nstart[N]\n"),
    ("        if last:\n            correct(",
     "        c5 = _cycles()\n        if last:\n            correct("),
    ("        ahead = not last\n",
     "        ahead = not last\n"
     "        R[7] += _cycles() - c5\n        R[8] += _cycles() - c0\n"
     "        R[14] = nc\n        R[15] = mn\n"),
]


def instrumented_copy(tree: Path, dest: Path) -> Path:
    """Copy ``tree/forcetopo`` into ``dest`` with the step loop timed; returns ``dest``."""
    src = tree / "forcetopo"
    if not src.is_dir():
        sys.exit(f"--tree {tree}: no forcetopo package there")
    shutil.copytree(src, dest / "forcetopo", ignore=shutil.ignore_patterns("__pycache__"))
    kpath = dest / "forcetopo" / "simulate" / "_kernels.py"
    text = kpath.read_text()
    a, b = text.index("def run_steps("), text.index("def thread_steps(")
    loop = text[a:b]
    for anchor, new in _STEP_PATCHES:
        if loop.count(anchor) != 1:
            sys.exit("dem_profile.py: run_steps in _kernels.py has changed (anchor not found "
                     f"once: {anchor.strip()[:60]!r}); update _STEP_PATCHES")
        loop = loop.replace(anchor, new)
    # the per-step record R is a view of tref's tail: R[k] of step s is tref[16 + 16 s + k]
    loop = loop.replace("    for s in range(nsteps):\n", "    for s in range(nsteps):\n"
                        "        R = tref[16 + 16 * s:32 + 16 * s]\n", 1)
    text = text[:a] + loop + text[b:] + _COUNTER
    kpath.write_text(text)
    epath = dest / "forcetopo" / "simulate" / "engine.py"
    etext = epath.read_text()
    if etext.count('st["tref"] = np.zeros(1)') != 1:
        sys.exit("dem_profile.py: engine.py's tref allocation has changed; update the script")
    epath.write_text(etext.replace('st["tref"] = np.zeros(1)',
                                   'st["tref"] = np.zeros(16 + 16 * int(os.environ.get('
                                   '"FORCETOPO_PROFILE_STEPS", "1")))'))
    if "\nimport os\n" not in etext:
        epath.write_text(epath.read_text().replace("import numpy as np\n",
                                                   "import os\n\nimport numpy as np\n", 1))
    return dest


_CHILD = r"""
import sys, time
import numpy as np
from forcetopo.simulate.engine import Engine
from forcetopo.simulate.model import KN_DEFAULT
from forcetopo.simulate._kernels import cycles_now
PARTS = {parts!r}
DENSE_PARTS = {dense_parts!r}
path, kt, block, blocks = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
cycles_now()
c0, t0 = cycles_now(), time.perf_counter()
time.sleep(0.3)
rate = (cycles_now() - c0) / (time.perf_counter() - t0) / 1e6  # counter ticks per µs
with np.load(path, allow_pickle=False) as z:
    st = {{k: z[k] for k in z.files}}
e = Engine(st["positions"], st["radii"], velocities=st["velocities"],
           angular_velocities=st["angular_velocities"], kn=KN_DEFAULT, kt=kt, e_n=0.5,
           mu=0.5, dt=0.02, walls=st["walls"], wall_speed=2.5e-5)
e.run(10)
print(f"  counter {{rate / 1e3:.2f}} GHz; N={{e.n}} rho={{float(st['rho']):.3f}}", flush=True)
for b in range(blocks):
    e.tref[1:] = 0.0
    c = time.process_time()
    e.run(block)
    cpu = (time.process_time() - c) / block * 1e6
    R = e.tref[16:16 + 16 * block].reshape(block, 16)[:-1]  # (the last step records)
    reb = R[:, {rebuild}] / rate > 5.0  # (a step without a rebuild spends ~0 there)
    if reb.any():
        print(f"  steps {{10 + b * block}}-{{10 + (b + 1) * block}}: {{int(reb.sum())}} list "
              f"rebuilds, median {{np.median(R[reb, {rebuild}]) / rate:.1f}} µs each, "
              f"{{R[reb, {rebuild}].sum() / rate / len(R):.2f}} µs a step", flush=True)
    dense = R[:, {dense_step}] > 0
    if dense.any():
        P = R[dense] / rate
        med = {{k: float(np.median(P[:, k])) for k in DENSE_PARTS}}
        print(f"  steps {{10 + b * block}}-{{10 + (b + 1) * block}}: {{int(dense.sum())}} dense "
              f"steps, contacts {{np.median(R[dense, {contacts}]):.0f}} of "
              f"{{np.median(R[dense, {entries}]):.0f}} entries, CPU {{cpu:.1f}} µs a step; "
              f"median step {{np.median(P[:, {whole}]):.1f}} µs = "
              + ", ".join(f"{{DENSE_PARTS[k]}} {{v:.2f}}" for k, v in med.items())
              + f" (parts {{sum(med.values()):.1f}})", flush=True)
    sel = R[:, {near_step}] > 0
    if not sel.any():
        if not dense.any():
            print(f"  steps {{10 + b * block}}-{{10 + (b + 1) * block}}: no step on the near "
                  f"entries; CPU {{cpu:.1f}} µs a step", flush=True)
        continue
    P = R[sel] / rate
    med = {{k: float(np.median(P[:, k])) for k in PARTS}}
    print(f"  steps {{10 + b * block}}-{{10 + (b + 1) * block}}: contacts "
          f"{{np.median(R[sel, {contacts}]):.0f}}, near entries {{np.median(R[sel, {near}]):.0f}}, "
          f"CPU {{cpu:.1f}} µs a step; median step {{np.median(P[:, {whole}]):.1f}} µs = "
          + ", ".join(f"{{PARTS[k]}} {{v:.2f}}" for k, v in med.items())
          + f" (parts {{sum(med.values()):.1f}})", flush=True)
"""


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--states", type=Path, nargs="+", required=True,
                   help="state files (.npz, as dem.py's), e.g. those of --prep-vc 2.5e-5")
    p.add_argument("--friction", choices=sorted(FRICTION_KT), default="static")
    p.add_argument("--block", type=int, default=1500, help="steps per block")
    p.add_argument("--blocks", type=int, default=4, help="blocks per state")
    p.add_argument("--tree", type=Path, default=HERE, help="checkout whose engine is timed")
    args = p.parse_args(argv)
    if args.block < 2 or args.blocks < 1:
        sys.exit("--block must be at least 2 and --blocks at least 1")
    missing = [str(p) for p in args.states if not p.is_file()]
    if missing:
        sys.exit(f"no state file {', '.join(missing)}: give states written by dem.py "
                 "(e.g. `python benchmarks/dem.py --prep-vc 2.5e-5 ...` caches them)")
    child = _CHILD.format(parts=PARTS, dense_parts=DENSE_PARTS, near_step=NEAR_STEP,
                          contacts=CONTACTS, near=NEAR, whole=WHOLE, dense_step=DENSE_STEP,
                          entries=ENTRIES, rebuild=REBUILD)
    print(f"load average {os.getloadavg()[0]:.2f}; {args.friction} friction")
    with tempfile.TemporaryDirectory() as tmp:
        root = instrumented_copy(args.tree.resolve(), Path(tmp))
        env = dict(os.environ, PYTHONPATH=str(root), NUMBA_NUM_THREADS="1",
                   NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"),
                   FORCETOPO_PROFILE_STEPS=str(args.block))
        for path in args.states:
            print(path.name, flush=True)
            subprocess.run([sys.executable, "-c", child, str(path),
                            repr(FRICTION_KT[args.friction]), str(args.block),
                            str(args.blocks)], env=env, check=True, cwd=tmp)
    print(f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
