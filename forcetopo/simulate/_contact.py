"""The pair contact law of the DEM: one function, inlined into every force loop.

:func:`pair_force` is the force between two overlapping disks (or a disk and a wall disk,
which is a disk of infinite mass): a linear normal spring and dashpot, and a tangential
force that is either a dashpot alone (kinetic friction, ``kt = 0``) or a spring on the
tangential displacement plus a dashpot (static friction), capped at ``mu |F_n|`` (Coulomb)
with the spring reset to the length that gives the capped force (``docs/model.md``).

Every force loop of :mod:`._kernels` calls it: the recording scalar loop, the compacting
and the dense vector loops and the redo of the capped contacts. Its flags are constants at
each call site, so after inlining (:data:`~forcetopo._numba.jit_inline`) each loop keeps
only the branch it needs and stays a vector loop; the arithmetic of every value is this one
sequence of floating-point operations wherever it runs, so all loops give the same bits.

Its parameters are one record, :func:`law`, read from the slots ``P_KN .. P_MU`` of the
engine's parameter vector (filled from the run's configuration by :func:`pack_law`).
``docs/model.md``, "Adding a contact law", says what a new law changes. Numba's cache does not
see an edit of this file in the kernels that inline it: delete the cached kernels after one.
Square root and division are numpy's (no zero-division check to break a vector loop): two
disks at the same centre give non-finite forces, which the engine's health check reports.
"""

from __future__ import annotations

import numpy as np

from .._numba import jit, jit_inline

# the contact law's slots in the engine's parameter vector (its layout is that of the
# engine states in run files: do not move them)
P_KN = 0  # normal spring constant kn [average-disk mass / tau_c**2]
P_KT = 1  # tangential spring constant kt (0: kinetic friction)
P_GN_DT = 2  # gamma_n / dt [1 / tau_c**2]
P_GT_DT = 3  # gamma_t / dt
P_MU = 4  # Coulomb friction coefficient


def pack_law(par: np.ndarray, *, kn: float, kt: float, gamma_n: float, mu: float,
             dt: float) -> None:
    """Write the contact law's parameters into the engine's parameter vector ``par``.

    Parameters
    ----------
    par : (NPAR,) ndarray of float64
        The engine's parameter vector (:mod:`._kernels`); the slots ``P_KN .. P_MU`` are set.
    kn, kt : float
        Normal and tangential spring constants [average-disk mass / tau_c**2].
    gamma_n : float
        Normal damping rate [1 / tau_c]; the tangential one is ``gamma_n / 2``.
    mu : float
        Coulomb friction coefficient.
    dt : float
        Time step [tau_c]: the kernels work with velocities scaled by ``dt``, so the damping
        rates are stored divided by it.
    """
    gamma_t = 0.5 * gamma_n
    par[P_KN] = kn
    par[P_KT] = kt
    par[P_GN_DT] = gamma_n / dt
    par[P_GT_DT] = gamma_t / dt
    par[P_MU] = mu


@jit
def law(par):
    """The contact law's parameters as one record, ``(kn, kt, gn, gt, mu, 1 / kt)``, from the
    engine's parameter vector (``1 / kt`` is 0 for kinetic friction). The kernels read it
    once per call and pass it to :func:`pair_force`."""
    kt = par[P_KT]
    return (par[P_KN], kt, par[P_GN_DT], par[P_GT_DT], par[P_MU],
            1.0 / kt if kt > 0.0 else 0.0)


@jit_inline
def pair_force(dx, dy, dvx, dvy, wi, wj, ri, rj, mbar, sx, sy, law, static, advance,
               spring_on, cap):
    """The contact force of the pair ``(i, j)`` on disk ``i``, its torque levers and spring.

    Computes nothing that depends on whether the disks overlap; the caller skips or zeroes a
    non-contact (``contact``). Velocities come scaled by ``dt`` (displacements per step), so
    the damping rates of ``law`` are divided by ``dt``; forces and springs are physical.

    Parameters
    ----------
    dx, dy : float
        Centre of ``i`` minus centre of ``j`` [d_ave].
    dvx, dvy : float
        Velocity of ``i`` minus velocity of ``j``, scaled by ``dt`` [d_ave].
    wi, wj : float
        Angular velocities of ``i`` and ``j``, scaled by ``dt``.
    ri, rj : float
        Radii [d_ave].
    mbar : float
        Reduced mass [average-disk mass].
    sx, sy : float
        Tangential spring of the pair before this step [d_ave] (static friction), oriented
        as ``i`` relative to ``j``; with ``advance`` false, the spring already advanced by
        this step and projected (the trial spring of an earlier call).
    law : tuple
        :func:`law`.
    static : bool
        Static friction (``kt > 0``): a tangential spring is kept. Must agree with ``law``.
    advance : bool
        Advance the spring by ``spring_on`` times this step's tangential displacement and
        project it onto the tangent line.
    spring_on : float
        1.0, or 0.0 to evaluate without advancing the spring (the initial forces).
    cap : bool
        Apply the Coulomb cap; without it the trial (uncapped) force and spring are returned
        and ``capped`` tells where the cap would act (the dense loop redoes those).

    Returns
    -------
    contact : bool
        The disks overlap (the other values are meaningful only then).
    capped : bool
        The trial tangential force exceeds ``mu |F_n|``.
    fx, fy : float
        Force on ``i`` (``-`` of it on ``j``) [average-disk mass d_ave / tau_c**2].
    ti, tj : float
        ``a_i (n x F_t)`` and ``a_j (n x F_t)``: ``-`` the torque on ``i`` and ``-`` that on
        ``j`` (``a`` the lever arms to the contact point).
    fn : float
        Signed normal force (positive: repulsive).
    ov : float
        Overlap ``r_i + r_j - |d|`` [d_ave].
    ftx, fty : float
        Tangential force on ``i``.
    sx, sy : float
        The spring after this step (0 for kinetic friction).
    """
    kn, kt, gn, gt, mu, ikt = law
    # normal: linear spring and dashpot; geometry of the contact point
    rs = ri + rj
    r2 = dx * dx + dy * dy
    dist = np.sqrt(r2)
    inv = np.divide(1.0, dist)
    nx = dx * inv
    ny = dy * inv
    ov = rs - dist
    ai = ri - 0.5 * ov
    aj = rj - 0.5 * ov
    wa = wi * ai + wj * aj
    dvx = dvx + wa * ny
    dvy = dvy - wa * nx
    dvn = dvx * nx + dvy * ny
    fn = kn * ov - gn * mbar * dvn
    dtx = dvx - dvn * nx
    dty = dvy - dvn * ny
    # tangential: trial force (spring and dashpot, or the dashpot alone), then the cap
    fmax = mu * abs(fn)
    if static:
        if advance:
            sx = sx + spring_on * dtx
            sy = sy + spring_on * dty
            sn = sx * nx + sy * ny
            sx = sx - sn * nx
            sy = sy - sn * ny
        ftx = -kt * sx - gt * mbar * dtx
        fty = -kt * sy - gt * mbar * dty
    else:
        sx = 0.0
        sy = 0.0
        ftx = -gt * mbar * dtx
        fty = -gt * mbar * dty
    ft2 = ftx * ftx + fty * fty
    capped = ft2 > fmax * fmax
    if cap:
        s = np.divide(fmax, np.sqrt(ft2))
        ftxc = ftx * s
        ftyc = fty * s
        if static:
            sxc = -(ftxc + gt * mbar * dtx) * ikt
            syc = -(ftyc + gt * mbar * dty) * ikt
            sx = sxc if capped else sx
            sy = syc if capped else sy
        ftx = ftxc if capped else ftx
        fty = ftyc if capped else fty
    cr = nx * fty - ny * ftx  # (n x F_t)_z
    return (r2 < rs * rs, capped, fn * nx + ftx, fn * ny + fty, ai * cr, aj * cr, fn, ov,
            ftx, fty, sx, sy)
