"""Writes engine_affine_presets.npz, the bit-exact reference of the four presets on the default
(affine) wall rows used by tests/test_simulate_walls.py.

Run with forcetopo at commit 0a70c0b (the contact law still written out in each force loop):
``git worktree add --detach ../base 0a70c0b`` then ``PYTHONPATH=../base python
tests/data/make_engine_affine_presets.py``. For each preset (N = 64, vc = 5e-3, seed 5) the
file holds the positions, velocities, angular velocities and averaged force after 3000 steps
and 3000 more with the force averaged, which crosses list rebuilds, sliding and sticking
contacts and wall contacts.
"""
from pathlib import Path

import numpy as np
from forcetopo.simulate import build_config
from forcetopo.simulate.run import make_engine, prepare_initial

out = {}
for preset in ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static"):
    cfg = build_config(preset=preset, overrides={"n": 64, "vc": 5e-3, "seed": 5})
    st = prepare_initial(cfg)
    eng = make_engine(st.config, st.state)
    assert eng.wall_rows == "affine"
    eng.run(3000)
    eng.run(3000, accumulate=True)
    out[f"{preset}/positions"] = eng.positions
    out[f"{preset}/velocities"] = eng.velocities
    out[f"{preset}/angular_velocities"] = eng.angular_velocities
    out[f"{preset}/averaged_force"] = eng.averaged_force()
    print(preset, eng.packing_fraction(), eng.coordination())
np.savez_compressed(Path(__file__).with_name("engine_affine_presets.npz"), **out)
