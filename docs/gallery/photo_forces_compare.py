"""A photo -> its disks and forces -> its Betti curves against the committed simulations.

The sample photo that ships with forcetopo (``forcetopo.step09_photo()``: 29 photoelastic
disks, from the PeGS test data) is read on its green channel (the fringes) with the disks found
on its red channel; each disk's force is estimated by the per-disk ``G²`` proxy
(``forcetopo.photo``), and the photo's Betti curves B0/N, B1/N against F̄ = G²/<G²> are compared
with those of the simulated poly-static ensemble committed in ``data/reproduction/machine``
(``forcetopo.compare``): the packing fraction ρ whose curves are closest. The full version also
solves the photo for its contact forces (``forcetopo.solve_photo``) and compares those
forces, counted like a simulated snapshot, too.

Writes ``OUT/distance.csv`` (d(ρ) of each comparison) and ``OUT/distance.png``; the full
version also ``OUT/solved/`` (``forcetopo solve``'s files).

    python docs/gallery/photo_forces_compare.py OUT            # with the solve: 12 s of CPU
    python docs/gallery/photo_forces_compare.py OUT --quick    # the G² proxy only: 5 s
"""

from __future__ import annotations

import csv
from pathlib import Path

import forcetopo
from forcetopo.compare import compare_photo, photo_disks, read_simulated_curves

#: The committed reproduction's poly-static ensemble (reduced data, no run files needed).
ENSEMBLE = (Path(__file__).resolve().parents[2] / "data" / "reproduction" / "machine"
            / "systems" / "poly-static")


def main(out: str | Path, *, quick: bool = False, ensemble: str | Path = ENSEMBLE) -> dict:
    """Run the example into ``out``; returns the comparisons, by mode."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    photo = forcetopo.step09_photo()
    sim = read_simulated_curves(ensemble)

    # the disks (found on the red channel) and their G² proxy on the green one
    disks = photo_disks(photo, channel="green", detect_channel="red")
    print(f"{len(disks.radii)} disks found, {len(disks.contacts)} contacts; G²/<G²> from "
          f"{disks.f_bar.min():.2f} to {disks.f_bar.max():.2f}")

    # its Betti curves against the ensemble's at every ρ (the disks found above reused)
    comparisons = {"g2-disks": compare_photo(sim, photo, channel="green",
                                             disks=(disks.centers, disks.radii))}
    if not quick:
        # contact forces fitted to the fringes (`forcetopo solve`), then compared as forces
        options = forcetopo.SolveOptions(fsigma=140, m_per_px=4.375e-5, channel="green",
                                         fit_gain=True)
        solution = forcetopo.solve_photo(photo, options)
        forcetopo.write_solution(out / "solved", solution)
        print(f"solved: {len(solution.radii)} disks, {solution.contacts.m} contacts, "
              f"joint fit converged: {solution.solution.converged}")
        comparisons["solved"] = compare_photo(sim, photo, mode="solved",
                                              solution=out / "solved")

    with open(out / "distance.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["mode", "rho", "distance", "spread"])
        for mode, c in comparisons.items():
            for rho, d, s in zip(c.profile.rho, c.profile.d, c.profile.spread):
                writer.writerow([mode, f"{rho:.4f}", f"{d:.6g}", f"{s:.6g}"])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.5))
    for mode, c in comparisons.items():
        ax.plot(c.profile.rho, c.profile.d, marker=".", label=mode)
        print(f"{mode}: closest rho {c.match.rho_best:.3f} (d = {c.match.distance:.4f})")
    ax.set(xlabel="ρ of the simulated ensemble", ylabel="distance d(ρ) of the Betti curves")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "distance.png", dpi=100)
    plt.close(fig)
    return comparisons


if __name__ == "__main__":
    from _command_line import run_from_command_line

    run_from_command_line(main, __doc__, "the G² proxy only, no solve")
