"""A slow, obvious twin of the DEM engine (``docs/model.md``), for tests only.

All pairs are checked every step (no neighbour list, no sorting); springs live in a dict keyed
by the pair; the Gear predictor-corrector is written with unscaled derivatives. Wall disks
follow the layout documented in ``forcetopo/simulate/engine.py``.
"""

from __future__ import annotations

import math

import numpy as np

C = (19.0 / 120.0, 3.0 / 4.0, 1.0, 1.0 / 2.0, 1.0 / 12.0)


def gamma_from_e(e_n, kn, mbar=0.5):
    a = -math.log(e_n)
    return 2.0 * a * math.sqrt(kn / mbar) / math.sqrt(math.pi**2 + a**2)


def wall_layout(walls):
    """List of (wall id, along-wall coordinate at t = 0) for every wall disk."""
    out = []
    xl, xr, yb, yt = walls
    for w in range(4):
        lo, hi = (yb, yt) if w < 2 else (xl, xr)
        m = math.ceil((hi - lo) / 2.0) + 1
        for k in range(2 * m + 1):
            out.append((w, 0.5 * (lo + hi) - m + k))
    return out


def wall_disk_state(walls0, vc, t, layout, rows="rigid"):
    """Centres and velocities of the wall disks at time t.

    ``rows="affine"``: each row contracts about the midpoint of its side in proportion to the
    perpendicular side, ``a(t) = mid + (a0 - mid) L(t) / L(0)``, so its along-wall velocity is
    ``(a0 - mid) dL/dt / L(0)`` with ``dL/dt = -2 vc``.
    """
    xl = walls0[0] + vc * t
    xr = walls0[1] - vc * t
    yb = walls0[2] + vc * t
    yt = walls0[3] - vc * t
    lines = (xl, xr, yb, yt)
    pos = []
    vel = []
    for w, a0 in layout:
        if w < 2:
            mid = 0.5 * (walls0[2] + walls0[3])
            span0, span = walls0[3] - walls0[2], yt - yb
        else:
            mid = 0.5 * (walls0[0] + walls0[1])
            span0, span = walls0[1] - walls0[0], xr - xl
        if rows == "affine":
            along = mid + (a0 - mid) * span / span0
            va = -(a0 - mid) * 2.0 * vc / span0
        else:
            along, va = a0, 0.0
        if w < 2:
            pos.append((lines[w], along))
            vel.append((vc if w == 0 else -vc, va))
        else:
            pos.append((along, lines[w]))
            vel.append((va, vc if w == 2 else -vc))
    return np.array(pos).reshape(-1, 2), np.array(vel).reshape(-1, 2)


def pair_force(xi_pos, xj_pos, vi, vj, wi, wj, ri, rj, mi, mj, spring, kn, kt, gn, gt, mu, dt,
               advance):
    """Force on i, torques on i and j, new spring, |F_n| signed, |F_t|; None if no contact.

    ``mj = inf`` is a wall disk.
    """
    rij = np.asarray(xi_pos, float) - np.asarray(xj_pos, float)
    dist = math.hypot(rij[0], rij[1])
    overlap = ri + rj - dist
    if overlap <= 0.0:
        return None
    n = rij / dist
    ai = ri - overlap / 2
    aj = rj - overlap / 2
    mbar = mi if math.isinf(mj) else mi * mj / (mi + mj)
    zxn = np.array([-n[1], n[0]])
    vij = np.asarray(vi, float) - np.asarray(vj, float) - (wi * ai + wj * aj) * zxn
    vn = float(vij @ n)
    fn = kn * overlap - gn * mbar * vn
    vt = vij - vn * n
    if kt > 0:
        xi = np.array(spring, float) + (vt * dt if advance else 0.0)
        xi = xi - n * float(n @ xi)
        ft = -kt * xi - gt * mbar * vt
    else:
        xi = np.zeros(2)
        ft = -gt * mbar * vt
    fmax = mu * abs(fn)
    norm = math.hypot(ft[0], ft[1])
    if norm > fmax:
        ft = ft * (fmax / norm)
        if kt > 0:
            xi = -(ft + gt * mbar * vt) / kt
    cross = n[0] * ft[1] - n[1] * ft[0]
    force_i = fn * n + ft
    return force_i, -ai * cross, -aj * cross, xi, fn, math.hypot(ft[0], ft[1])


class NaiveDEM:
    """Direct O(N^2) DEM with the same model and integrator as the engine."""

    def __init__(self, positions, radii, *, velocities=None, angular_velocities=None, kn, kt,
                 e_n, mu, dt, walls=None, wall_speed=0.0, wall_rows="rigid"):
        self.r = np.array(radii, float)
        n = len(self.r)
        self.n = n
        self.m = (2 * self.r) ** 2
        self.inertia = 0.5 * self.m * self.r**2
        self.kn, self.kt, self.mu, self.dt = kn, kt, mu, dt
        self.gn = gamma_from_e(e_n, kn)
        self.gt = self.gn / 2
        self.vc = wall_speed
        self.rows = wall_rows
        self.walls0 = None if walls is None else np.array(walls, float)
        self.layout = [] if walls is None else wall_layout(self.walls0)
        # derivatives q[k] = d^k q / dt^k for q = (x, y, theta)
        self.q = np.zeros((5, n, 3))
        self.q[0, :, :2] = positions
        if velocities is not None:
            self.q[1, :, :2] = velocities
        if angular_velocities is not None:
            self.q[1, :, 2] = angular_velocities
        self.springs = {}
        self.step = 0
        acc, _ = self.accelerations(0.0, advance=False)
        self.q[2] = acc

    def wall_state(self, t):
        if not self.layout:
            return np.zeros((0, 2)), np.zeros((0, 2))
        return wall_disk_state(self.walls0, self.vc, t, self.layout, self.rows)

    def accelerations(self, t, *, advance):
        n = self.n
        force = np.zeros((n, 3))
        fn_sum = np.zeros(n)
        contacts = {}
        wpos, wvel = self.wall_state(t)
        new_springs = {}
        x = self.q[0, :, :2]
        v = self.q[1, :, :2]
        w = self.q[1, :, 2]
        allpos = np.concatenate([x, wpos])
        allvel = np.concatenate([v, wvel])
        allw = np.concatenate([w, np.zeros(len(wpos))])
        allr = np.concatenate([self.r, np.full(len(wpos), 0.5)])
        allm = np.concatenate([self.m, np.full(len(wpos), math.inf)])
        for i in range(n):
            # every later disk and every wall disk; distances first, to skip the far ones fast
            d = np.hypot(*(allpos[i + 1:] - x[i]).T)
            close = np.nonzero(d < allr[i + 1:] + self.r[i])[0] + i + 1
            for j in close:
                xj, vj, wj, rj, mj = allpos[j], allvel[j], allw[j], allr[j], allm[j]
                key = (i, j)
                res = pair_force(x[i], xj, v[i], vj, w[i], wj, self.r[i], rj, self.m[i], mj,
                                 self.springs.get(key, np.zeros(2)), self.kn, self.kt, self.gn,
                                 self.gt, self.mu, self.dt, advance)
                if res is None:
                    continue
                f, ti, tj, xi, fn, ft = res
                new_springs[key] = xi
                force[i, :2] += f
                force[i, 2] += ti
                fn_sum[i] += abs(fn)
                if j < n:
                    force[j, :2] -= f
                    force[j, 2] += tj
                    fn_sum[j] += abs(fn)
                contacts[key] = (fn, ft)
        self.springs = new_springs
        self.force = force
        self.fn_sum = fn_sum
        self.contact_forces = contacts
        acc = np.empty((n, 3))
        acc[:, 0] = force[:, 0] / self.m
        acc[:, 1] = force[:, 1] / self.m
        acc[:, 2] = force[:, 2] / self.inertia
        return acc, fn_sum

    def run(self, nsteps):
        dt = self.dt
        for _ in range(nsteps):
            q = self.q
            p = np.empty_like(q)
            p[0] = q[0] + dt * q[1] + dt**2 / 2 * q[2] + dt**3 / 6 * q[3] + dt**4 / 24 * q[4]
            p[1] = q[1] + dt * q[2] + dt**2 / 2 * q[3] + dt**3 / 6 * q[4]
            p[2] = q[2] + dt * q[3] + dt**2 / 2 * q[4]
            p[3] = q[3] + dt * q[4]
            p[4] = q[4]
            self.q = p
            self.step += 1
            acc, _ = self.accelerations(self.step * dt, advance=True)
            da = acc - p[2]
            # scaled corrections: r_k += c_k * (dt^2/2) da with r_k = dt^k / k! q_k
            for k in range(5):
                self.q[k] = p[k] + C[k] * (dt**2 / 2) * da * math.factorial(k) / dt**k

    @property
    def positions(self):
        return self.q[0, :, :2].copy()

    @property
    def velocities(self):
        return self.q[1, :, :2].copy()

    @property
    def angular_velocities(self):
        return self.q[1, :, 2].copy()
