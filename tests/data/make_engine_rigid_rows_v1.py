"""Writes engine_rigid_rows_v1.npz, the rigid-row reference of tests/test_simulate_walls.py.

Run with forcetopo at commit a34e889 (before ``wall_rows``; engine state version 1), e.g. from
``git worktree add --detach ../base a34e889``: ``PYTHONPATH=../base python
tests/data/make_engine_rigid_rows_v1.py``. The file holds, for a kinetic and a static run, a
state after 3000 steps and the positions, velocities and averaged force 3000 steps later.
"""
from pathlib import Path

import numpy as np
from engine_reference import reference_run

out = {}
for name, preset in (("kinetic", "poly-kinetic"), ("static", "poly-static")):
    reference_run(preset, out, name, keep_state=True)
np.savez_compressed(Path(__file__).with_name("engine_rigid_rows_v1.npz"), **out)
