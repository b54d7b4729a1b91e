"""Write tests/data/run-v1.0.h5, the sample of run-file format 1.0 (read by tests/test_io_hdf5.py).

Run once when the format version was released; the file is committed and must never be
regenerated with a newer writer (it stands for files users already have).
"""

from pathlib import Path

import numpy as np

from forcetopo.io import Checkpoint, Snapshot, create_run_file, update_run_file

OUT = Path(__file__).with_name("run-v1.0.h5")


def sample_snapshot(k: int) -> Snapshot:
    n = 3
    return Snapshot(
        rho=0.62 + 0.005 * k,
        step=1000 * (k + 1),
        time=20.0 * (k + 1),
        positions=np.array([[1.0, 1.0], [2.0, 1.0], [1.5, 1.8]]) + 0.01 * k,
        radii=np.array([0.45, 0.5, 0.55]),
        velocities=np.full((n, 2), 1e-3 * k),
        angular_velocities=np.array([0.0, 0.1, -0.1]),
        force=np.array([1.0, 2.0, 3.0]) * (k + 1),
        force_instant=np.array([1.5, 2.5, 3.5]),
        contacts=np.array([[0, 1], [0, 2], [1, 2], [0, -1]], dtype=np.int64),
        contact_normal_force=np.array([0.5, 0.25, 0.125, 1.0]),
        contact_tangential_force=np.array([0.0, 0.01, 0.02, 0.0]),
        wall_positions=np.array([-0.5, 3.5, -0.5, 3.5]) + np.array([1, -1, 1, -1]) * 1e-3 * k,
        exposure_steps=450,
        kind="rho",
        rho_target=0.62 + 0.005 * k,
    )


if __name__ == "__main__":
    config = {"n": 3, "rp": 0.2, "kn": 4.934802200544679, "kt": 0.0, "mu": 0.5, "e_n": 0.5,
              "dt": 0.02, "vc": 2.5e-5, "rho0": 0.6, "rho_min": 0.62, "rho_max": 0.9,
              "rho_step": 0.005, "exposure": 450, "seed": 0, "v_init": 0.001, "every_steps": 0,
              "steps": 0, "checkpoint_every": 500000, "check_every": 1000, "preset": ""}
    create_run_file(
        OUT, config=config, forcetopo_version="0.1.0",
        attrs={"status": "complete", "status_message": "", "init": "lattice", "walls": "box",
               "initial_wall_positions": np.array([-0.5, 3.5, -0.5, 3.5]), "rho_start": 0.6,
               "disk_area": 2.377654665, "end_step": 2000},
    )
    for k in range(2):
        update_run_file(OUT, snapshot=sample_snapshot(k))
    update_run_file(OUT, checkpoint=Checkpoint(
        attrs={"step": 2000, "snapshot_count": 2, "ke_limit": 1.0},
        state={"g": np.arange(6.0).reshape(2, 3), "step": np.array(2000, dtype=np.int64)},
    ))
    print(OUT, OUT.stat().st_size)
