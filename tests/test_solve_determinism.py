"""The photo solver is bit-reproducible from process to process: the same photo solved twice
in fresh interpreters (different hash seeds, the second with the kernels from Numba's cache
that the first may have compiled) gives the same bits for every disk's fit and the joint
solution (forcetopo.photo.solve.packing_fit)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# every disk loaded at 2 fsigma R with blur 1.5 px: the first pass, the seed, the
# propagation, the packing scans and the joint fit all run
SOLVE = """import hashlib, sys
import numpy as np
sys.path.insert(0, {tests!r})
from test_solve_multifringe import FSIGMA, M_PER_PX, photo
from forcetopo.photo.solve.packing_fit import fit_disks, solve_packing
centers, radii, contacts, fn, ft, image = photo(2.0, 1.5, 3)
kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, blur=1.5)
fits = fit_disks(image, centers, radii, contacts, **kw)
sol = solve_packing(image, centers, radii, contacts, disk_fits=fits, **kw)
h = hashlib.sha256()
for f in fits:
    for a in (f.fn, f.ft, f.fn_err, f.ft_err, [f.rms, f.gain, f.offset]):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    h.update(str(f.flag).encode())
for a in (sol.fn, sol.ft, sol.fn_err, sol.ft_err):
    h.update(np.ascontiguousarray(a, dtype=float).tobytes())
err = np.hypot(sol.fn - fn, sol.ft - ft) / np.mean(np.hypot(fn, ft))
print(h.hexdigest(), float(np.median(err)))
"""


def _solve(hash_seed):
    env = dict(os.environ, PYTHONHASHSEED=str(hash_seed),
               PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    for name in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
        env.setdefault(name, "1")
    out = subprocess.run([sys.executable, "-c", SOLVE.format(tests=str(ROOT / "tests"))],
                         env=env, capture_output=True, text=True, check=True)
    digest, median = out.stdout.split()[-2:]
    return digest, float(median)


@pytest.mark.slow
def test_solver_bit_reproducible_in_fresh_processes():
    first, median = _solve(1)
    second, _ = _solve(2)
    assert median < 0.02  # a case the solver gets right, not a failure reproduced
    assert first == second
