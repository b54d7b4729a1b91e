"""Import a LAMMPS run, then analyze it like a forcetopo simulation.

The example writes a small LAMMPS-style run itself: disks of radii 0.4–0.6 on a jittered
triangular lattice in a periodic box (``boundary p p p``), squeezed in three frames as
``fix deform`` would, with Hookean normal forces ``fn = kn * overlap`` on every overlapping
pair (``dump custom`` atoms ``id type x y z radius``, ``dump local`` contacts
``c_pair[1] c_pair[2] c_force[1] c_force[2]``). ``forcetopo.importers.import_lammps`` turns
the two dumps into a run file (periodic: no walls, the box is the cell), and each snapshot's
force image is read on the torus: B0, and the network loops B1 apart from the torus's own
winding loops (``docs/import.md``, ``docs/homology.md``). Writes ``OUT/atoms.dump``,
``OUT/contacts.dump``, ``OUT/run.h5`` and ``OUT/betti.csv``.

    python docs/gallery/lammps_import.py OUT            # 400 disks
    python docs/gallery/lammps_import.py OUT --quick    # 100 disks, 5 s of CPU
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

import forcetopo
from forcetopo.importers import import_lammps

KN = 100.0      # normal stiffness of the example's contact law [force / length]


def write_lammps_run(out: Path, *, side: int, squeeze=(1.0, 0.98, 0.96), seed: int = 0):
    """Write ``atoms.dump`` and ``contacts.dump`` of ``side**2`` disks into ``out``."""
    rng = np.random.default_rng(seed)
    n = side * side
    col, row = np.meshgrid(np.arange(side), np.arange(side))
    spacing = 1.1                          # lattice constant: ρ ≈ 0.78 before the squeeze
    x0 = (col + 0.5 * (row % 2)).ravel() * spacing
    y0 = row.ravel() * (spacing * np.sqrt(3) / 2)
    width, height = side * spacing, side * spacing * np.sqrt(3) / 2
    x0 += rng.uniform(-0.05, 0.05, n)
    y0 += rng.uniform(-0.05, 0.05, n)
    radius = rng.uniform(0.4, 0.6, n)
    atoms, contacts = [], []
    for frame, s in enumerate(squeeze):
        w, h = width * s, height * s
        x, y = (x0 * s) % w, (y0 * s) % h
        dx = x[:, None] - x[None, :]
        dy = y[:, None] - y[None, :]
        dx -= w * np.round(dx / w)            # nearest images through the seams
        dy -= h * np.round(dy / h)
        overlap = radius[:, None] + radius[None, :] - np.hypot(dx, dy)
        i, j = np.nonzero(np.triu(overlap > 0, k=1))
        box = ["ITEM: BOX BOUNDS pp pp pp", f"0 {w:.17g}", f"0 {h:.17g}", "-0.5 0.5"]
        atoms += ["ITEM: TIMESTEP", str(1000 * frame), "ITEM: NUMBER OF ATOMS", str(n), *box,
                  "ITEM: ATOMS id type x y z radius"]
        atoms += [f"{k + 1} 1 {x[k]:.17g} {y[k]:.17g} 0 {radius[k]:.17g}" for k in range(n)]
        contacts += ["ITEM: TIMESTEP", str(1000 * frame), "ITEM: NUMBER OF ENTRIES",
                     str(i.size), *box, "ITEM: ENTRIES c_pair[1] c_pair[2] c_force[1] c_force[2]"]
        contacts += [f"{a + 1} {b + 1} {KN * overlap[a, b]:.17g} 0" for a, b in zip(i, j)]
    (out / "atoms.dump").write_text("\n".join(atoms) + "\n")
    (out / "contacts.dump").write_text("\n".join(contacts) + "\n")


def main(out: str | Path, *, quick: bool = False) -> list[dict]:
    """Run the example into ``out``; returns the rows of ``betti.csv``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_lammps_run(out, side=10 if quick else 20)
    import_lammps(out / "atoms.dump", out / "contacts.dump", out / "run.h5")

    run = forcetopo.read_run(out / "run.h5")
    thresholds = np.linspace(0.0, 3.0, 31)      # F̄ = F/<F> [1]
    rows = []
    for snap in run.snapshots:
        image = forcetopo.snapshot_image(snap)
        curve = forcetopo.betti_curve(image.image, thresholds, periodic=True)
        for t, b0, b1, wrap in zip(thresholds, curve.b0, curve.b1, curve.b1_wrap):
            rows.append({"rho": round(float(snap.rho), 4), "fbar": round(float(t), 2),
                         "b0": int(b0), "b1": int(b1), "b1_wrap": int(wrap)})
        print(f"rho {snap.rho:.3f}: {snap.positions.shape[0]} disks, "
              f"B0 at F̄ = 1: {curve.b0[10]}, torus loops at F̄ = 0: {curve.b1_wrap[0]}")
    with open(out / "betti.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return rows


if __name__ == "__main__":
    from _command_line import run_from_command_line

    run_from_command_line(main, __doc__, "100 disks instead of 400")
