"""The packing fraction's definition and its systematic: ρ with other wall reference lines.

forcetopo's ``ρ = A / L_in²``, ``A = Σ π r_i²`` the disks' area and ``L_in`` the distance
between opposite walls' centre lines minus one wall-disk diameter (``docs/model.md``, "The
packing fraction and its definition"). The paper does not say which line of its rough walls
it measures the box from. Moving each wall's reference line outward by ``δ`` (inward for
``δ < 0``) turns a packing fraction ``ρ`` into

    ρ_δ(ρ) = A / (sqrt(A / ρ) + 2 δ)²

(square box, ``L_in = sqrt(A / ρ)``). :data:`RHO_SHIFTS` are the alternatives the claims
are evaluated with: each line moved by a quarter or half a wall-disk diameter, either way.
The area comes from the stored geometry: the ``disk_area`` of an ensemble's run file (an
export's ``snapshots.h5``, or ``r0000.h5``), else the expected area of the summary's
``n`` disks with radii uniform in ``r_ave (1 ± rp / 2)``, ``N π r_ave² (1 + rp² / 12)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError

__all__ = ["RHO_SHIFTS", "WALL_DISK_DIAMETER", "Geometry", "geometry_of", "shifted_rho", "shifted_error",
           "rho_factor", "shift_label", "shift_nulling"]

#: Alternative reference lines: each wall's line moved by these fractions of a wall-disk
#: diameter (positive: outward, a larger box and a smaller ρ).
RHO_SHIFTS = (-0.5, -0.25, 0.25, 0.5)


@dataclass(frozen=True)
class Geometry:
    """What the ρ definition of one ensemble depends on.

    Attributes
    ----------
    area : float
        Total area of the bulk disks [d_ave²].
    wall_diameter : float
        Diameter of the wall disks [d_ave].
    source : str
        Where the area came from (``"run file"`` or ``"n and rp"``).
    """

    area: float
    wall_diameter: float
    source: str

    def inner_size(self, rho: np.ndarray | float) -> np.ndarray | float:
        """``L_in`` at packing fraction ``rho`` (square box) [d_ave]."""
        return np.sqrt(self.area / np.asarray(rho, dtype=np.float64))


#: Diameter of the wall disks [d_ave] (``forcetopo.simulate.model.WALL_DISK_DIAMETER``; not
#: imported, to keep the simulation's kernels out of the claims).
WALL_DISK_DIAMETER = 1.0


def _wall_diameter(config: dict) -> float:
    return float(config.get("wall_diameter", WALL_DISK_DIAMETER))


def geometry_of(entry: Any) -> Geometry:
    """The :class:`Geometry` of an :class:`~forcetopo.figures.sources.EnsembleEntry`.

    The area is the run file's ``disk_area`` attribute (realization 0, or the export's
    ``snapshots.h5``) when the entry has one, else the expected area of its ``n`` and
    ``rp``; InputError if neither is known.
    """
    config = entry.summary.parameters.get("config", {}) or {}
    path = getattr(entry, "snapshots", None)
    if path is not None and Path(path).is_file():
        import h5py

        try:
            with h5py.File(path, "r") as f:
                area = float(f.attrs["disk_area"])
            if math.isfinite(area) and area > 0:
                return Geometry(area, _wall_diameter(config), "run file")
        except (OSError, KeyError, ValueError):
            pass
    n = int(config.get("n", getattr(entry, "n", 0)) or 0)
    rp = float(config.get("rp", getattr(entry, "rp", math.nan)))
    if n <= 0 or not math.isfinite(rp):
        raise InputError(f"{entry.path}: no disk area for the ρ definition (no run file and "
                         "no n, rp in the summary); re-run its ensemble")
    area = n * math.pi * 0.25 * (1.0 + rp ** 2 / 12.0)
    return Geometry(area, _wall_diameter(config), "n and rp")


def shifted_rho(rho: np.ndarray | float, geometry: Geometry,
                shift: float) -> np.ndarray | float:
    """ρ measured with each wall's reference line moved out by ``shift`` wall diameters.

    Parameters
    ----------
    rho : float or ndarray
        Packing fractions of forcetopo's definition.
    geometry : Geometry
    shift : float
        In wall-disk diameters (positive: outward).

    Returns
    -------
    float or ndarray
        ``A / (L_in + 2 shift d_w)²``.
    """
    rho = np.asarray(rho, dtype=np.float64)
    out = geometry.area / (geometry.inner_size(rho) + 2.0 * shift * geometry.wall_diameter) ** 2
    return float(out) if out.ndim == 0 else out


def shifted_error(rho: float, error: float, geometry: Geometry, shift: float) -> float:
    """An error on ``rho`` carried to the shifted definition (times dρ_δ/dρ)."""
    if not (math.isfinite(rho) and math.isfinite(error)):
        return error
    h = 1e-6
    slope = (shifted_rho(rho + h, geometry, shift) - shifted_rho(rho - h, geometry, shift)) / (2 * h)
    return float(abs(slope) * error)


def rho_factor(rho: float, geometry: Geometry, shift: float) -> float:
    """``ρ / ρ_δ(ρ)``: how much larger forcetopo's ρ is than the shifted one."""
    return float(rho / shifted_rho(rho, geometry, shift))


def shift_label(shift: float) -> str:
    """``"½ d_w out"``, ``"¼ d_w in"``, ...: the alternative, in words."""
    size = {0.25: "¼", 0.5: "½"}.get(abs(shift), f"{abs(shift):g}")
    return f"{size} d_w {'out' if shift > 0 else 'in'}"


def shift_nulling(points: list[tuple[float, Geometry]], *, lo: float = -1.0,
                  hi: float = 1.0) -> float:
    """The reference-line shift that makes a ρ equal across ensembles of different sizes.

    ``points`` are ``(ρ, geometry)`` pairs (e.g. ρ_c at N = 1000 and 2000); returns the
    shift (in wall diameters) at which the least-squares slope of ρ_δ against ``1/sqrt(A)``
    vanishes, by bisection on ``[lo, hi]``; NaN if it does not change sign there.
    """
    if len(points) < 2:
        return math.nan
    inv = np.array([1.0 / math.sqrt(g.area) for _, g in points])

    def slope(shift: float) -> float:
        vals = np.array([shifted_rho(r, g, shift) for r, g in points])
        return float(np.polyfit(inv, vals, 1)[0])

    a, b = slope(lo), slope(hi)
    if not (math.isfinite(a) and math.isfinite(b)) or a * b > 0:
        return math.nan
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        m = slope(mid)
        if (m > 0) == (a > 0):
            lo, a = mid, m
        else:
            hi = mid
    return 0.5 * (lo + hi)
