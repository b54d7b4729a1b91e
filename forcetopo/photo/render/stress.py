"""Stress in a photoelastic disk under point contact forces, and its fringe intensity.

The 2D (plane-stress) field of a disk of radius ``R`` loaded at contact points on its rim is the
sum of one Flamant (point load on a half-plane) solution per contact. With the contact point
``P_k = R n_k`` (``n_k = (cos a_k, sin a_k)`` the unit vector from the centre), the force ``F_k``
acting on the disk there and ``r = x - P_k``::

    sigma(x) = -(2/pi) sum_k (F_k . r) r r^T / |r|^4        [N/m: force per unit thickness]

For balanced loads (zero net force and torque) this is the exact disk solution up to an
isotropic term: the sum leaves a uniform compressive normal traction ``sum_k fn_k / (2 pi R)``
(and no shear traction) on the rim, which the exact solution cancels by adding the uniform
tension ``sum_k fn_k / (2 pi R)`` to ``sxx`` and ``syy``. That term changes neither
``sigma_1 - sigma_2`` nor the fringes and is *not* added here (``tests/test_photo_stress.py``
checks the rim traction).

Conventions (``docs/render.md``): image coordinates, ``x`` along columns, ``y`` along rows (y
down); lengths in metres; ``fn >= 0`` compressive; the force on the disk at contact ``k`` is
``-fn n_k + ft t_k`` with ``t_k = (-n_y, n_x)``.

Singular contact points: the field of contact ``k`` grows like ``1/|r|`` at ``P_k``. A point
closer than ``core`` (default ``1e-6 R``) to ``P_k`` takes that contact's field at the point
``P_k - core n_k`` (at distance ``core`` inward along the normal), so the stress is finite
everywhere, at most ``2 |F_k| / (pi core)`` per contact, and does not depend on round-off in the
direction of a vanishing ``r``. Points that close to a contact lie deep in the region where
fringes are denser than any pixel grid, so the value there is a convention, not physics: a
renderer should supersample or blur there. Points outside the disk get the same formula (the
caller masks them).

Cost: ``O(M K)`` for ``M`` points and ``K`` contacts, one compiled Numba loop (about 6-15 ns
per point and contact on one core, ``benchmarks/render.py``), no temporaries of size ``M K``.
"""

from __future__ import annotations

import math

import numpy as np

from ... import defaults
from ..._numba import jit
from ...errors import InputError

__all__ = [
    "DEFAULT_CORE",
    "FIELDS",
    "contact_forces",
    "disk_stress",
    "stress_difference",
    "fringe_intensity",
    "stress_basis",
    "hertz_nodes",
    "principal_difference",
]

#: Default regularisation length at a contact point, as a fraction of the radius.
DEFAULT_CORE = 1e-6

#: Polariscope fields: "dark" (crossed circular polarisers, sin^2) and "light" (cos^2).
FIELDS = defaults.POLARISCOPE_FIELDS

_TWO_OVER_PI = 2.0 / math.pi


@jit
def _flamant_sum(x, y, start, stop, px, py, nx, ny, fx, fy, core, legacy_s2):
    """``(sxx, syy, sxy)`` at one point (x, y) [m] of contacts ``start:stop`` at (px, py) with
    outward normals (nx, ny) and forces (fx, fy) on the disk; ``legacy_s2[k]`` is PeGS's
    pre-2023 extra radial term (zero for the correct physics)."""
    core2 = core * core
    a = 0.0
    b = 0.0
    c = 0.0
    for k in range(start, stop):
        rx = x - px[k]
        ry = y - py[k]
        r2 = rx * rx + ry * ry
        if r2 < core2:  # the value at distance ``core`` inward along the normal
            rx = -nx[k] * core
            ry = -ny[k] * core
            r2 = core2
        # -(2/pi) (F . r) r r^T / |r|^4
        w = -_TWO_OVER_PI * (fx[k] * rx + fy[k] * ry) / (r2 * r2)
        a += w * rx * rx
        b += w * ry * ry
        c += w * rx * ry
        if legacy_s2[k] != 0.0:
            a -= legacy_s2[k] * rx * rx / r2
            b -= legacy_s2[k] * ry * ry / r2
    return a, b, c


@jit
def _stress_kernel(x, y, px, py, nx, ny, fx, fy, core, legacy_s2, sxx, syy, sxy):
    """:func:`_flamant_sum` at every point, written into sxx, syy, sxy."""
    for m in range(x.size):
        sxx[m], syy[m], sxy[m] = _flamant_sum(x[m], y[m], 0, px.size, px, py, nx, ny, fx, fy,
                                              core, legacy_s2)


def _points(x, y) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    try:
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    except ValueError as exc:
        raise InputError(f"x and y must have the same shape ({np.shape(x)} vs "
                         f"{np.shape(y)})") from exc
    if not (np.isfinite(xa).all() and np.isfinite(ya).all()):
        raise InputError("x and y must be finite (metres from the disk centre)")
    shape = xa.shape
    return np.ascontiguousarray(xa.ravel()), np.ascontiguousarray(ya.ravel()), shape


def _contacts(radius, angles, fn, ft) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    radius = float(radius)
    if not (math.isfinite(radius) and radius > 0):
        raise InputError(f"radius must be a positive number of metres, got {radius}")
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    if angles.ndim != 1:
        raise InputError("angles must be a 1-D array (one angle per contact, radians)")
    try:
        fn_a = np.broadcast_to(np.asarray(fn, dtype=float), angles.shape)
        ft_a = np.broadcast_to(np.asarray(ft, dtype=float), angles.shape)
    except ValueError as exc:
        raise InputError(
            f"fn and ft must have one value per contact ({angles.size} angles given)"
        ) from exc
    for name, arr in (("angles", angles), ("fn", fn_a), ("ft", ft_a)):
        if not np.isfinite(arr).all():
            raise InputError(f"{name} must be finite")
    return radius, angles, fn_a, ft_a


def contact_forces(angles, fn, ft) -> tuple[np.ndarray, np.ndarray]:
    """Force vectors on the disk, ``-fn n + ft t`` [N], with ``n = (cos a, sin a)`` and
    ``t = (-sin a, cos a)``: returns ``(fx, fy)``, each of shape ``(K,)``."""
    angles = np.atleast_1d(np.asarray(angles, dtype=float))
    fn = np.broadcast_to(np.asarray(fn, dtype=float), angles.shape)
    ft = np.broadcast_to(np.asarray(ft, dtype=float), angles.shape)
    c, s = np.cos(angles), np.sin(angles)
    return -fn * c - ft * s, -fn * s + ft * c


def disk_stress(
    x,
    y,
    radius: float,
    angles,
    fn,
    ft,
    *,
    core: float = DEFAULT_CORE,
    legacy: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stress ``(sxx, syy, sxy)`` [N/m] at points of a disk under point contact forces.

    Parameters
    ----------
    x, y : array_like
        Points [m] relative to the disk centre, image coordinates (x = column direction, y =
        row direction, y down); any shape, broadcast together.
    radius : float
        Disk radius [m].
    angles : array_like, shape (K,)
        Direction [rad] of each contact point seen from the centre: ``n = (cos a, sin a)``.
    fn, ft : array_like, shape (K,) or scalar
        Normal (``>= 0`` compressive) and tangential force [N] of each contact; the force on the
        disk is ``-fn n + ft t``, ``t = (-n_y, n_x)``. The field is linear in them, so any sign
        is accepted (solvers may step through negative values).
    core : float
        Regularisation length at a contact point, as a fraction of ``radius`` (module
        docstring): closer points take the value at ``core * radius`` inward of the contact.
    legacy : bool
        Reproduce PeGS's engine before its 2023 fix (jekollmer/PEGS commit a4dcb23, 2023-11-29): for each
        contact an extra radial stress ``f sin(alpha) / (pi R)`` is subtracted from the
        diagonal components (but not the shear) along the contact's radial direction, which
        is not isotropic and so changes the fringes of any force with a tangential part. Only
        for matching images made with that engine; wrong physics.

    Returns
    -------
    sxx, syy, sxy : ndarray
        Stress components [N/m] with the broadcast shape of ``x`` and ``y``. Without contacts,
        zeros.

    Notes
    -----
    Cost ``O(M K)`` (module docstring). Tension is positive.
    """
    xs, ys, shape = _points(x, y)
    radius, angles, fn_a, ft_a = _contacts(radius, angles, fn, ft)
    core = float(core)
    if not (math.isfinite(core) and core > 0):
        raise InputError(f"core must be a positive fraction of the radius, got {core}")
    nx, ny = np.cos(angles), np.sin(angles)
    fx, fy = contact_forces(angles, fn_a, ft_a)
    if legacy:
        # PeGS: s2 = f sin(alpha) / (pi R), f sin(alpha) being the tangential part ft.
        s2 = ft_a / (math.pi * radius)
    else:
        s2 = np.zeros_like(angles)
    sxx = np.empty_like(xs)
    syy = np.empty_like(xs)
    sxy = np.empty_like(xs)
    _stress_kernel(
        xs, ys, radius * nx, radius * ny, nx, ny,
        np.ascontiguousarray(fx), np.ascontiguousarray(fy), core * radius,
        np.ascontiguousarray(s2), sxx, syy, sxy,
    )
    return sxx.reshape(shape), syy.reshape(shape), sxy.reshape(shape)


def principal_difference(sxx, syy, sxy) -> np.ndarray:
    """``sigma_1 - sigma_2 = sqrt((sxx - syy)^2 + 4 sxy^2)`` (>= 0, same units)."""
    sxx, syy, sxy = (np.asarray(v, dtype=float) for v in (sxx, syy, sxy))
    return np.hypot(sxx - syy, 2.0 * sxy)


def stress_difference(
    x, y, radius: float, angles, fn, ft, *, core: float = DEFAULT_CORE, legacy: bool = False
) -> np.ndarray:
    """Principal stress difference ``sigma_1 - sigma_2`` [N/m] (>= 0) at the points; arguments
    as :func:`disk_stress`. Shape of the broadcast ``x``, ``y``.

    Examples
    --------
    The centre of a disk of diameter D = 1 cm under diametral loads of 1 N: 8 P / (pi D).

    >>> d = stress_difference(0.0, 0.0, 0.005, [math.pi / 2, -math.pi / 2], 1.0, 0.0)
    >>> round(float(d), 6), round(8 / (math.pi * 0.01), 6)
    (254.647909, 254.647909)
    """
    return principal_difference(*disk_stress(x, y, radius, angles, fn, ft, core=core,
                                             legacy=legacy))


def fringe_intensity(delta_sigma, fsigma, field: str = defaults.POLARISCOPE_FIELD, *,
                     decay: float = 0.0) -> np.ndarray:
    """Polariscope intensity in [0, 1] of a principal stress difference.

    ``sin^2(pi delta_sigma / fsigma)`` in a dark field (crossed circular polarisers: unloaded
    material is black), ``cos^2`` in a light field.

    Parameters
    ----------
    delta_sigma : array_like
        ``sigma_1 - sigma_2`` [N/m].
    fsigma : float or array_like
        Stress-optic coefficient [N/m] (``lambda / C`` per unit thickness: one fringe order per
        ``fsigma`` of stress difference); broadcast against ``delta_sigma`` (e.g. one per colour
        channel on a trailing axis).
    field : {"dark", "light"}
    decay : float
        White-light fading of the fringe contrast with the order, ``>= 0``:
        ``sin^2 -> (1 - exp(-decay N^2) cos(2 pi N)) / 2`` (:mod:`forcetopo.photo.render.fringe`);
        0, monochrome light.
    """
    if field not in FIELDS:
        raise InputError(f"field must be one of {', '.join(FIELDS)}, got {field!r}")
    fs = np.asarray(fsigma, dtype=float)
    if not (np.isfinite(fs).all() and (fs > 0).all()):
        raise InputError(f"fsigma must be positive (N/m), got {fsigma}")
    if not (math.isfinite(decay) and decay >= 0):
        raise InputError(f"decay must be a finite number >= 0, got {decay}")
    if decay > 0:
        from .fringe import fringe_base

        s = fringe_base(np.pi * np.asarray(delta_sigma, dtype=float) / fs, decay)
        return s if field == "dark" else 1.0 - s
    s = np.sin(np.pi * np.asarray(delta_sigma, dtype=float) / fs)
    s *= s
    return s if field == "dark" else 1.0 - s


@jit
def _basis_kernel(x, y, px, py, nx, ny, core, out):
    """Stress of a unit normal and a unit tangential force of each contact at every point,
    written into ``out`` ``(K, 2, 3, M)`` (:func:`stress_basis`)."""
    fxn, fyn = -nx, -ny    # fn = 1: force -n
    fxt, fyt = -ny, nx     # ft = 1: force t = (-n_y, n_x)
    zero = np.zeros(px.size)
    for m in range(x.size):
        for k in range(px.size):
            out[k, 0, 0, m], out[k, 0, 1, m], out[k, 0, 2, m] = _flamant_sum(
                x[m], y[m], k, k + 1, px, py, nx, ny, fxn, fyn, core, zero)
            out[k, 1, 0, m], out[k, 1, 1, m], out[k, 1, 2, m] = _flamant_sum(
                x[m], y[m], k, k + 1, px, py, nx, ny, fxt, fyt, core, zero)


@jit
def _spread_basis_kernel(x, y, angles, radius, offsets, weights, core, out):
    """As :func:`_basis_kernel` for contacts spread over an arc: contact ``k``'s unit force
    (the fixed vectors ``-n_k`` and ``t_k``) is shared with ``weights`` among the rim points
    at angles ``angles[k] + offsets[k, i]``.

    The rim points, their normals and the shared forces are computed once, not per point;
    each point then takes :func:`_flamant_sum`'s operations in the same order (the same
    bits)."""
    n_k = angles.size
    n_sub = offsets.shape[1]
    px = np.empty((n_k, n_sub))
    py = np.empty((n_k, n_sub))
    nx = np.empty((n_k, n_sub))
    ny = np.empty((n_k, n_sub))
    fxn = np.empty((n_k, n_sub))
    fyn = np.empty((n_k, n_sub))
    fxt = np.empty((n_k, n_sub))
    fyt = np.empty((n_k, n_sub))
    for k in range(n_k):
        cn, sn = math.cos(angles[k]), math.sin(angles[k])
        for i in range(n_sub):
            w = weights[i]
            nx[k, i] = math.cos(angles[k] + offsets[k, i])
            ny[k, i] = math.sin(angles[k] + offsets[k, i])
            px[k, i] = radius * nx[k, i]
            py[k, i] = radius * ny[k, i]
            fxn[k, i] = -cn * w
            fyn[k, i] = -sn * w
            fxt[k, i] = -sn * w
            fyt[k, i] = cn * w
    core2 = core * core
    for m in range(x.size):
        xm = x[m]
        ym = y[m]
        for k in range(n_k):
            a0 = 0.0
            a1 = 0.0
            a2 = 0.0
            b0 = 0.0
            b1 = 0.0
            b2 = 0.0
            for i in range(n_sub):
                rx = xm - px[k, i]
                ry = ym - py[k, i]
                r2 = rx * rx + ry * ry
                if r2 < core2:  # as _flamant_sum: the value at ``core`` inward
                    rx = -nx[k, i] * core
                    ry = -ny[k, i] * core
                    r2 = core2
                rr = r2 * r2
                w = -_TWO_OVER_PI * (fxn[k, i] * rx + fyn[k, i] * ry) / rr
                wx = w * rx
                a0 += wx * rx
                a1 += w * ry * ry
                a2 += wx * ry
                w = -_TWO_OVER_PI * (fxt[k, i] * rx + fyt[k, i] * ry) / rr
                wx = w * rx
                b0 += wx * rx
                b1 += w * ry * ry
                b2 += wx * ry
            out[k, 0, 0, m], out[k, 0, 1, m], out[k, 0, 2, m] = a0, a1, a2
            out[k, 1, 0, m], out[k, 1, 1, m], out[k, 1, 2, m] = b0, b1, b2


#: Rim points per contact of a spread (finite-width) contact (:func:`stress_basis`).
DEFAULT_CONTACT_POINTS = 9


def hertz_nodes(points: int = DEFAULT_CONTACT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``u`` in ``(-1, 1)`` and weights (summing to 1) of the elliptical (Hertz)
    pressure ``p(u) ~ sqrt(1 - u^2)`` over a contact of half-width 1: the Gauss-Chebyshev
    rule of the second kind, ``u_i = cos(i pi / (n + 1))``, ``w_i ~ sin^2(i pi / (n + 1))``,
    exact for polynomials of degree ``2n - 1`` times the pressure."""
    n = int(points)
    if n < 1:
        raise InputError(f"contact points must be a positive integer, got {points}")
    t = np.arange(1, n + 1) * math.pi / (n + 1)
    w = np.sin(t) ** 2
    return np.cos(t), w / w.sum()


def stress_basis(x, y, radius: float, angles, *, core: float = DEFAULT_CORE,
                 contact_width=0.0, contact_points: int = DEFAULT_CONTACT_POINTS) -> np.ndarray:
    """Stress per unit force of each contact: array ``(K, 2, 3, M)`` with ``[k, 0]`` the
    ``(sxx, syy, sxy)`` [1/m] of a unit normal force (``fn = 1``) at contact ``k`` and
    ``[k, 1]`` that of a unit tangential force (``ft = 1``), at the ``M`` flattened points.

    The stress is linear in the forces, so ``disk_stress == sum_k fn_k B[k,0] + ft_k B[k,1]``:
    a solver can build its model (and Jacobian) from this once per disk. Cost ``O(M K)``, one
    compiled loop (the same Flamant sum as :func:`disk_stress`).

    ``contact_width`` (scalar or one per contact; default 0, point loads) is the half-width
    ``a`` of each contact as a fraction of the radius: real contacts flatten and spread their
    load over an arc (Hertz: ``a ~ sqrt(F R / E*)``). The force of contact ``k`` (a fixed
    vector, so the net force is unchanged) is then carried by an elliptical pressure
    ``~ sqrt(1 - (s / a)^2)`` over the rim arc ``|angle - a_k| < a``, summed as
    ``contact_points`` Flamant loads at the Gauss-Chebyshev nodes of that pressure
    (:func:`hertz_nodes`). The net torque of a tangential force is reduced by the factor
    ``sum_i w_i cos(a u_i) = 1 - O(a^2)`` (``a = 0.1``: 0.2 %). Exact, as the point-load
    sum, far from the contact; near it the fringes are those of a distributed load
    (``tests/test_photo_stress.py`` checks the half-plane Hertz solution), resolved at
    distances beyond about the nodes' spacing ``a R / contact_points``. Cost ``O(M K n)``.
    """
    xs, ys, _ = _points(x, y)
    radius, angles, _, _ = _contacts(radius, angles, 0.0, 0.0)
    core = float(core)
    if not (math.isfinite(core) and core > 0):
        raise InputError(f"core must be a positive fraction of the radius, got {core}")
    width = np.broadcast_to(np.asarray(contact_width, dtype=float), angles.shape)
    if not (np.isfinite(width).all() and (width >= 0).all() and (width < 1).all()):
        raise InputError(f"contact_width must be in [0, 1) (a fraction of the radius), got "
                         f"{contact_width}")
    out = np.empty((angles.size, 2, 3, xs.size))
    if angles.size and (width > 0).any():
        u, w = hertz_nodes(contact_points)
        offsets = np.ascontiguousarray(width[:, None] * u[None, :])
        _spread_basis_kernel(xs, ys, np.ascontiguousarray(angles), radius, offsets, w,
                             core * radius, out)
        return out
    nx, ny = np.cos(angles), np.sin(angles)
    _basis_kernel(xs, ys, radius * nx, radius * ny, nx, ny, core * radius, out)
    return out
