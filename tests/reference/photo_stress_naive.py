"""An independent, slow disk stress for the tests: one point and one contact at a time, each
Flamant solution written in the contact's own half-plane frame (textbook Cartesian form for a
normal and a tangential point load) and rotated to image coordinates."""

import math

import numpy as np


def flamant_local(u, v, p, q):
    """Stress (s_uu, s_vv, s_uv) at (u, v) of a half-plane v > 0 loaded at the origin by a
    force (q, p) per unit thickness (p pushes into the body along +v, q along +u)."""
    r4 = (u * u + v * v) ** 2
    k = -2.0 / math.pi
    s_uu = k * (p * u * u * v + q * u ** 3) / r4
    s_vv = k * (p * v ** 3 + q * u * v * v) / r4
    s_uv = k * (p * u * v * v + q * u * u * v) / r4
    return s_uu, s_vv, s_uv


def disk_stress_naive(x, y, radius, angles, fn, ft):
    """(sxx, syy, sxy) at the points (x, y) of a disk with contacts at ``angles`` carrying
    ``-fn n + ft t`` (n outward, t = (-n_y, n_x)): a Python loop over points and contacts."""
    x = np.asarray(x, float).ravel()
    y = np.asarray(y, float).ravel()
    out = np.zeros((3, x.size))
    for m in range(x.size):
        total = np.zeros((2, 2))
        for a, f_n, f_t in zip(angles, fn, ft):
            n = np.array([math.cos(a), math.sin(a)])
            e_v = -n                       # into the body
            e_u = np.array([e_v[1], -e_v[0]])
            rot = np.column_stack([e_u, e_v])  # local -> image
            d = np.array([x[m], y[m]]) - radius * n
            u, v = d @ e_u, d @ e_v
            force = -f_n * n + f_t * np.array([-n[1], n[0]])
            s_uu, s_vv, s_uv = flamant_local(u, v, force @ e_v, force @ e_u)
            local = np.array([[s_uu, s_uv], [s_uv, s_vv]])
            total += rot @ local @ rot.T
        out[:, m] = total[0, 0], total[1, 1], total[0, 1]
    return out
