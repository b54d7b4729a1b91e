"""Small run files shared by the tests: the three-disk sample run (``tests/data``) and short
compressions simulated once per module."""

import sys
from pathlib import Path

import numpy as np

from forcetopo.io import Checkpoint, create_run_file, read_run, update_run_file
from forcetopo.simulate import build_config, simulate

sys.path.insert(0, str(Path(__file__).with_name("data")))
from make_run_v1_0 import sample_snapshot  # noqa: E402


def sample_run_file(path, snapshots: int = 2):
    """Write a complete run file of the first ``snapshots`` three-disk sample snapshots
    (``make_run_v1_0.sample_snapshot``) to ``path``; return ``path``."""
    create_run_file(path, config={"n": 3, "dt": 0.02}, attrs={"status": "complete"},
                    checkpoint=Checkpoint({"step": 1, "snapshot_count": 0}, {"x": np.ones(3)}))
    for k in range(snapshots):
        update_run_file(path, snapshot=sample_snapshot(k))
    return path


def compressed_run(path, preset: str, **overrides):
    """Simulate a compression of ``preset`` with the parameter ``overrides`` to ``path`` and
    return it as read back (:func:`forcetopo.io.read_run`)."""
    simulate(build_config(preset=preset, overrides=overrides), path, progress=False)
    return read_run(path)
