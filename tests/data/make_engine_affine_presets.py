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
from engine_reference import reference_run


def _affine(eng):
    assert eng.wall_rows == "affine"


out = {}
for preset in ("poly-kinetic", "poly-static", "mono-kinetic", "mono-static"):
    reference_run(preset, out, preset, check=_affine)
np.savez_compressed(Path(__file__).with_name("engine_affine_presets.npz"), **out)
