"""The in-memory form of one simulation snapshot, shared by the simulator, raster and analysis.

The on-disk layout (HDF5) is specified in ``docs/file-format.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["Snapshot", "WALL_IDS"]

#: Contact indices used for wall disks in ``Snapshot.contacts``.
WALL_IDS = {"left": -1, "right": -2, "bottom": -3, "top": -4}


@dataclass
class Snapshot:
    """One snapshot of a 2D disk packing.

    Attributes
    ----------
    rho : float
        Packing fraction (bulk disk area over the area between the walls' inner tangent lines;
        of a periodic box, over the cell's area).
    step : int
        Time step at which the snapshot was taken.
    time : float
        Simulation time [tau_c].
    positions : (N, 2) ndarray of float64
        Disk centres (x, y) [d_ave].
    radii : (N,) ndarray of float64
        Disk radii [d_ave].
    velocities : (N, 2) ndarray of float64
        [d_ave / tau_c].
    angular_velocities : (N,) ndarray of float64
        [1 / tau_c].
    force : (N,) ndarray of float64
        Per-particle normal force, the sum of ``|F_n|`` over its contacts (wall contacts
        included), time-averaged over the exposure window before the snapshot
        [average-disk mass * d_ave / tau_c**2].
    force_instant : (N,) ndarray of float64
        The same sum at the snapshot step, not averaged.
    contacts : (M, 2) ndarray of int64
        Particle indices of each contact; wall disks are -1 (left), -2 (right), -3 (bottom),
        -4 (top).
    contact_normal_force, contact_tangential_force : (M,) ndarray of float64
        Signed normal force (positive = repulsive) and magnitude of the tangential force of
        each contact.
    wall_positions : (4,) ndarray of float64
        Centre lines of the wall-disk rows: x_left, x_right, y_bottom, y_top [d_ave]
        (NaN where the run has no walls).
    exposure_steps : int
        Number of steps ``force`` was averaged over (0 if unknown).
    kind : str
        Why the snapshot was taken: ``"rho"`` (packing-fraction target), ``"every"`` (every K
        steps), ``"end"`` (end of a fixed-length run), or ``""`` if unknown.
    rho_target : float
        The packing-fraction target of a ``"rho"`` snapshot (NaN otherwise).
    periodic : (bool, bool)
        Whether the box is periodic in x and in y (a periodic box has no walls there:
        ``wall_positions`` is NaN). Default ``(False, False)``: the walled box of
        ``forcetopo simulate``.
    box : (4,) ndarray of float64
        The periodic cell ``x0, x1, y0, y1`` [d_ave]: a disk at ``x`` is also at
        ``x + k (x1 - x0)`` in a periodic direction, and contacts join the nearest images.
        NaN when the box is not periodic.
    """

    rho: float
    step: int
    time: float
    positions: np.ndarray
    radii: np.ndarray
    velocities: np.ndarray
    angular_velocities: np.ndarray
    force: np.ndarray
    force_instant: np.ndarray
    contacts: np.ndarray
    contact_normal_force: np.ndarray
    contact_tangential_force: np.ndarray
    wall_positions: np.ndarray
    exposure_steps: int = 0
    kind: str = ""
    rho_target: float = field(default=math.nan)
    periodic: tuple = (False, False)
    box: np.ndarray = field(default_factory=lambda: np.full(4, np.nan))

    @property
    def is_periodic(self) -> bool:
        """True if the box is periodic in x or in y."""
        return bool(self.periodic[0] or self.periodic[1])

    @property
    def n(self) -> int:
        """Number of bulk disks."""
        return int(self.radii.shape[0])

    @property
    def normalized_force(self) -> np.ndarray:
        """``F / <F>``: the per-particle force divided by its mean over the bulk disks
        (zeros where ``<F>`` is zero)."""
        mean = float(np.mean(self.force)) if self.force.size else 0.0
        if mean <= 0.0:
            return np.zeros_like(self.force)
        return self.force / mean
