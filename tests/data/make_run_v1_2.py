"""Write tests/data/run-v1.2.h5, the sample of run-file format 1.2 (read by tests/test_io_hdf5.py).

Format 1.2 is the last before the periodic box (1.3): an imported file with ``provenance``
and no ``periodic`` or ``box`` snapshot attributes. Run once, with the 1.2 writer; the file
is committed and must never be regenerated with a newer writer (it stands for files users
already have).
"""

from pathlib import Path

import numpy as np
from make_run_v1_0 import sample_snapshot

from forcetopo.io import RunFileWriter

OUT = Path(__file__).with_name("run-v1.2.h5")

if __name__ == "__main__":
    with RunFileWriter(OUT) as writer:
        for k in range(2):
            snap = sample_snapshot(k)
            snap.kind = "every"
            snap.rho_target = float("nan")
            writer.append(snap)
        writer.finish(
            config={"n": 3, "kt": 1.0, "mu": 1.0, "friction": "static", "dt": float("nan"),
                    "preset": "", "imported": "table"},
            attrs={"status": "complete", "status_message": "", "init": "import:table",
                   "walls": "box", "initial_wall_positions": np.array([-0.5, 3.5, -0.5, 3.5]),
                   "rho_start": 0.62, "disk_area": 2.377654665, "end_step": 2000,
                   "max_wall_overlap": float("nan")},
            provenance={"source_format": "table", "files": [], "warnings": []},
            forcetopo_version="0.1.0")
    print(OUT, OUT.stat().st_size)
