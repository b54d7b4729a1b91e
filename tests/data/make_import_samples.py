"""Write the samples of the import tests (read by tests/test_import_*.py).

- ``import_state.npz``: a forcetopo packing (N = 64, static friction, compressed by the Engine
  from the lattice to rho = 0.84): the start of the LAMMPS round trip.
- ``lammps/``: a LAMMPS run (Debian ``lammps``, 29 Sep 2021) of a smaller packing (N = 16, rho = 0.88, walls moving in at 1e-3)
  with the dumps of docs/import.md: ``in.sample`` (the input script), ``sample.data``,
  ``atoms.dump.gz`` (gzip'd) and ``contacts.dump``, two frames 20 steps apart.

Run from the repository root: ``python tests/data/make_import_samples.py`` (needs ``lmp``).
"""

import gzip
import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
import import_cases as ic  # noqa: E402

if __name__ == "__main__":
    state = ic.packing(64, rho=0.84, kt=0.8 * ic.KN, seed=0)
    np.savez(HERE / "import_state.npz", **state)
    small = ic.packing(16, rho=0.88, kt=0.8 * ic.KN, seed=1)
    out = HERE / "lammps"
    paths = ic.lammps_run(out, small, kt=0.8 * ic.KN, steps=20, every=20,
                          wall_speed=1e-3)
    with open(paths["atoms"], "rb") as src, gzip.open(out / "atoms.dump.gz", "wb") as dst:
        shutil.copyfileobj(src, dst)
    paths["atoms"].unlink()
    paths["log"].unlink()
    for p in sorted(out.iterdir()):
        print(p, p.stat().st_size)
