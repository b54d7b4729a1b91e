"""Writes engine_rigid_rows_v1.npz, the rigid-row reference of tests/test_simulate_walls.py.

Run with forcetopo at commit a34e889 (before ``wall_rows``; engine state version 1), e.g. from
``git worktree add --detach ../base a34e889``: ``PYTHONPATH=../base python
tests/data/make_engine_rigid_rows_v1.py``. The file holds, for a kinetic and a static run, a
state after 3000 steps and the positions, velocities and averaged force 3000 steps later.
"""
from pathlib import Path

import numpy as np
from forcetopo.simulate import build_config
from forcetopo.simulate.run import make_engine, prepare_initial
out = {}
for name, preset in (("kinetic", "poly-kinetic"), ("static", "poly-static")):
    cfg = build_config(preset=preset, overrides={"n": 64, "vc": 5e-3, "seed": 5})
    st = prepare_initial(cfg)
    eng = make_engine(st.config, st.state)
    eng.run(3000)
    state = eng.get_state()
    for k, v in state.items():
        out[f"{name}/state/{k}"] = v
    eng.run(3000, accumulate=True)
    out[f"{name}/positions"] = eng.positions
    out[f"{name}/velocities"] = eng.velocities
    out[f"{name}/angular_velocities"] = eng.angular_velocities
    out[f"{name}/averaged_force"] = eng.averaged_force()
    print(name, eng.packing_fraction(), eng.coordination())
np.savez_compressed(Path(__file__).with_name("engine_rigid_rows_v1.npz"), **out)
