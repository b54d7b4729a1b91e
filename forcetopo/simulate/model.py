"""Physical constants and closed-form relations of the DEM model (``docs/model.md``).

Units: length ``d_ave`` (mean diameter), mass of an average disk, time ``tau_c`` (binary
collision time of two average disks).
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults

__all__ = [
    "KN_DEFAULT",
    "MU_DEFAULT",
    "WALL_DISK_DIAMETER",
    "MAX_OVERLAP_FRACTION",
    "mass",
    "moment_of_inertia",
    "damping_from_restitution",
    "collision_time",
]

#: Normal spring constant in simulation units, ``pi**2 / 2`` [average-disk mass / tau_c**2].
#: With it the collision of two average disks (reduced mass 1/2) lasts ``tau_c = 1`` when
#: undamped.
KN_DEFAULT: float = defaults.KN

#: Coulomb friction coefficient of the paper.
MU_DEFAULT: float = defaults.MU

#: Diameter of the wall disks and their centre spacing along a wall [d_ave].
WALL_DISK_DIAMETER: float = 1.0

#: Largest contact overlap of a healthy run, as a fraction of the smaller diameter. The wall
#: contacts of a disk wedged in a corner pocket (touching two walls) are exempt: with rigid
#: rows and static friction their overlap grows with the compression by geometry
#: (``docs/model.md``, "Walls").
MAX_OVERLAP_FRACTION: float = 0.4


def mass(radii) -> np.ndarray:
    """Mass of 2D disks of uniform density, ``m = d**2``.

    Parameters
    ----------
    radii : (N,) array_like of float
        Disk radii [d_ave].

    Returns
    -------
    (N,) ndarray of float64
        Masses [average-disk mass]; a disk of diameter 1 has mass 1.
    """
    r = np.asarray(radii, dtype=np.float64)
    return (2.0 * r) ** 2


def moment_of_inertia(radii) -> np.ndarray:
    """Moment of inertia of uniform disks, ``I = m r**2 / 2`` [average-disk mass * d_ave**2]."""
    r = np.asarray(radii, dtype=np.float64)
    return 0.5 * mass(r) * r**2


def damping_from_restitution(e_n: float, kn: float, mbar: float = 0.5) -> float:
    """Normal damping coefficient ``gamma_n`` giving restitution ``e_n`` for reduced mass ``mbar``.

    The normal force is ``kn x - gamma_n mbar v_n``; a binary collision is then a damped
    linear oscillator ``x'' + gamma_n x' + w0**2 x = 0`` with ``w0 = sqrt(kn / mbar)``, whose
    restitution is ``exp(-gamma_n t_c / 2)`` with ``t_c`` from :func:`collision_time`. Solving
    for ``gamma_n`` with ``a = -ln(e_n)`` gives ``gamma_n = 2 a w0 / sqrt(pi**2 + a**2)``.

    Parameters
    ----------
    e_n : float
        Normal restitution coefficient, ``0 < e_n <= 1``.
    kn : float
        Normal spring constant [average-disk mass / tau_c**2].
    mbar : float, optional
        Reduced mass of the reference collision; 1/2 for two average disks [average-disk mass].

    Returns
    -------
    float
        ``gamma_n`` [1 / tau_c].

    Examples
    --------
    >>> round(damping_from_restitution(0.5, KN_DEFAULT), 3)
    1.354
    """
    a = -math.log(e_n)
    w0 = math.sqrt(kn / mbar)
    return 2.0 * a * w0 / math.sqrt(math.pi**2 + a**2)


def collision_time(kn: float, gamma_n: float, mbar: float = 0.5) -> float:
    """Contact duration of a binary collision, ``pi / sqrt(w0**2 - (gamma_n / 2)**2)`` [tau_c].

    Parameters
    ----------
    kn : float
        Normal spring constant [average-disk mass / tau_c**2].
    gamma_n : float
        Normal damping coefficient [1 / tau_c].
    mbar : float, optional
        Reduced mass [average-disk mass].

    Examples
    --------
    >>> collision_time(KN_DEFAULT, 0.0)
    1.0
    """
    w0sq = kn / mbar
    return math.pi / math.sqrt(w0sq - 0.25 * gamma_n**2)
