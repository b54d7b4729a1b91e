"""Compiled kernels of the force solver's pixel model: the residual cost and the normal
equations of one disk's fringes in a linear parametrisation of its loads.

A disk's model at pixel ``i`` is ``I_i = offset + gain * sin^2(c * delta_i)`` (dark field;
light field ``1 - sin^2``), ``c = pi / fsigma``, ``delta_i = hypot(d_i, 2 s_i)`` with
``d_i = DT[i] . q`` (``sxx - syy``) and ``s_i = ST[i] . q`` (``sxy``), where ``DT`` and ``ST``
are the disk's stress basis already multiplied by the parametrisation (``D @ T * unit``), so
``q`` is the vector of unknowns. The exact derivative (the stress is linear in the loads)::

    dI_i / dq_j = sign * gain * c * sin(2 c delta_i) / delta_i * (d_i DT[i, j] + 4 s_i ST[i, j])

(``sign`` = +1 dark, -1 light; the limit at ``delta_i = 0`` is 0), and with ``fit_gain`` also
``dI/dgain = sin^2`` (or ``1 - sin^2``) and ``dI/doffset = 1``.

White light (``decay > 0``): the fringe modulation fades with the order ``N = delta /
fsigma`` as ``V = exp(-decay N^2)`` (the average of ``cos(2 pi N lambda0 / lambda)`` over a
Gaussian spectrum), ``sin^2 -> (1 - V cos(2 c delta)) / 2``, and the derivative's
``c sin(2 c delta)`` becomes ``V (c sin(2 c delta) + decay N (c / pi) cos(2 c delta))``
(``forcetopo.photo.render.fringe``). ``decay = 0`` is monochrome light, the formulas above.

The kernels accumulate ``sum r_i^2``, ``J^T J`` and ``J^T r`` over the pixels (``r = I - obs``)
without forming the ``(P, k)`` Jacobian: ``O(P k^2)`` per call, no temporaries of size ``P``.

With the optics' blur (:func:`blurred_normal_equations`) the model and its derivatives are
formed on every pixel of the disk's grid, blurred by a separable Gaussian (the columns of
the grid, then its rows at the fitted pixels only; boundaries as ``mode="nearest"`` of
:func:`scipy.ndimage.gaussian_filter`, the taps its ``truncate=4``) and accumulated like
the unblurred kernel's: ``O(G k taps)`` per call, ``G`` the grid's pixels. Each pass is
formed only where the next one reads it (per row, the span of columns within the blur's
reach of a fitted pixel), the vertical pass a tap at a time over a row's span.

Monochrome ``sin^2`` and ``sin 2x`` are polynomials after the reduction by ``pi``
(:func:`_sin2`, :func:`_sin2_sin2x`): within 5e-16 of ``math.sin``, a third of its time and
free of calls (vector loops where the loop allows).
"""

from __future__ import annotations

import math

import numpy as np

from ..._numba import jit, jit_inline

__all__ = ["pixel_cost", "pixel_normal_equations", "candidate_costs", "blurred_normal_equations",
           "blurred_bases", "box_lm"]


#: pi in three parts (30, 30 and 53 bits) for the range reduction of :func:`_sin2`:
#: ``k * _PI_A`` and ``k * _PI_B`` are exact for ``|k| < 2**23`` (phases below 2.6e7, a
#: million fringes; beyond, the error grows as ``x * 1e-16``).
_PI_A = 3.141592651605606
_PI_B = 1.9841871583270443e-09
_PI_C = 1.034036596358821e-18
_INV_PI = 1.0 / math.pi


@jit_inline
def _reduced(x):
    """``x - k pi`` in ``[-pi/2, pi/2]`` (``sin^2``, ``sin 2x`` and ``cos 2x`` have period
    ``pi``)."""
    k = np.floor(x * _INV_PI + 0.5)
    return ((x - k * _PI_A) - k * _PI_B) - k * _PI_C


@jit_inline
def _sin_poly(y, y2):
    """``sin(y)`` for ``y`` in ``[-pi/2, pi/2]`` and ``y2 = y * y``: its Taylor polynomial to
    degree 21 (truncation below 2e-18), in Horner form."""
    p = 1.9572941063391263e-20
    p = p * y2 + -8.22063524662433e-18
    p = p * y2 + 2.8114572543455206e-15
    p = p * y2 + -7.647163731819816e-13
    p = p * y2 + 1.6059043836821613e-10
    p = p * y2 + -2.505210838544172e-08
    p = p * y2 + 2.7557319223985893e-06
    p = p * y2 + -0.0001984126984126984
    p = p * y2 + 0.008333333333333333
    p = p * y2 + -0.16666666666666666
    return y + y * y2 * p


@jit_inline
def _sin2(x):
    """``sin(x)^2`` by a polynomial (Taylor to degree 21 on ``[-pi/2, pi/2]``, truncation
    below 2e-18) after the reduction by ``pi``: within 5e-16 of ``math.sin(x)**2`` (measured
    on ``[0, 1e6]``) for a third of its time, and free of calls and branches, so that the
    loops calling it can be vector loops. NaN and infinite ``x`` give NaN."""
    y = _reduced(x)
    sn = _sin_poly(y, y * y)
    return sn * sn


@jit_inline
def _sin2_sin2x(x):
    """``(sin(x)^2, sin(2 x))`` as :func:`_sin2` (``sin 2x = 2 sin y cos y``, the cosine's
    Taylor polynomial to degree 22)."""
    y = _reduced(x)
    y2 = y * y
    sn = _sin_poly(y, y2)
    r = -8.896791392450574e-22
    r = r * y2 + 4.110317623312165e-19
    r = r * y2 + -1.5619206968586225e-16
    r = r * y2 + 4.779477332387385e-14
    r = r * y2 + -1.1470745597729725e-11
    r = r * y2 + 2.08767569878681e-09
    r = r * y2 + -2.755731922398589e-07
    r = r * y2 + 2.48015873015873e-05
    r = r * y2 + -0.001388888888888889
    r = r * y2 + 0.041666666666666664
    r = r * y2 + -0.5
    cs = 1.0 + y2 * r
    return sn * sn, 2.0 * sn * cs


@jit
def _pixel(DT, ST, q, i, c, dark, decay):
    """(d, s, delta, base, slope) of pixel ``i``; ``slope`` is the dark-field
    ``d base / d delta``."""
    d = 0.0
    s = 0.0
    for j in range(q.size):
        d += DT[i, j] * q[j]
        s += ST[i, j] * q[j]
    delta = math.sqrt(d * d + 4.0 * s * s)
    if decay > 0.0:
        n = c * delta / math.pi
        v = math.exp(-decay * n * n)
        cs = math.cos(2.0 * c * delta)
        dark_base = 0.5 - 0.5 * v * cs
        slope = v * (c * math.sin(2.0 * c * delta) + decay * n * (c / math.pi) * cs)
    else:
        dark_base, s2x = _sin2_sin2x(c * delta)
        slope = c * s2x
    base = dark_base if dark else 1.0 - dark_base
    return d, s, delta, base, slope


@jit
def _pixel_base(DT, ST, q, i, c, dark, decay):
    """``base`` of pixel ``i`` alone (as :func:`_pixel`, to the last bit, without the
    slope's second sine: the cost-only loops)."""
    d = 0.0
    s = 0.0
    for j in range(q.size):
        d += DT[i, j] * q[j]
        s += ST[i, j] * q[j]
    delta = math.sqrt(d * d + 4.0 * s * s)
    if decay > 0.0:
        n = c * delta / math.pi
        v = math.exp(-decay * n * n)
        dark_base = 0.5 - 0.5 * v * math.cos(2.0 * c * delta)
    else:
        dark_base = _sin2(c * delta)
    return dark_base if dark else 1.0 - dark_base


@jit
def pixel_cost(DT, ST, obs, q, gain, offset, c, dark, decay=0.0):
    """``sum_i (offset + gain * base_i - obs_i)^2`` over the pixels (module docstring).

    Parameters
    ----------
    DT, ST : (P, k) ndarray of float64
        Stress basis times the parametrisation ``sxx - syy`` and ``sxy`` per unit ``q``.
    obs : (P,) ndarray
        Observed intensity.
    q : (k,) ndarray
        Unknowns.
    gain, offset, c : float
        Intensity model; ``c = pi / fsigma``.
    dark : bool
        Dark field (``sin^2``), else light field (``cos^2``).
    decay : float
        White-light fading of the fringe contrast with the order (module docstring).
    """
    # the model of _CHUNK pixels at a time in vector loops (:func:`_chunk_base`: the same
    # bits as :func:`_pixel_base`), then their residuals summed in order
    dch = np.empty(_CHUNK)
    sch = np.empty(_CHUNK)
    bch = np.empty(_CHUNK)
    cost = 0.0
    for i0 in range(0, obs.size, _CHUNK):
        n = min(_CHUNK, obs.size - i0)
        _chunk_base(DT, ST, q, i0, n, c, dark, decay, dch, sch, bch)
        for a in range(n):
            r = offset + gain * bch[a] - obs[i0 + a]
            cost += r * r
    return cost


@jit
def pixel_normal_equations(DT, ST, obs, q, gain, offset, c, dark, fit_gain, JtJ, Jtr,
                           decay=0.0):
    """Cost ``sum r^2`` (returned), ``J^T J`` and ``J^T r`` (written into ``JtJ`` and ``Jtr``)
    of the pixel residuals, over ``(q..., [gain, offset])`` (``fit_gain``) or ``q`` alone.

    ``JtJ`` is ``(kk, kk)`` and ``Jtr`` ``(kk,)``, ``kk = k + 2`` with ``fit_gain``, else
    ``k``. Arguments otherwise as :func:`pixel_cost`.
    """
    k = q.size
    kk = Jtr.size
    row = np.zeros(kk)
    sign = 1.0 if dark else -1.0
    for a in range(kk):
        Jtr[a] = 0.0
        for b in range(kk):
            JtJ[a, b] = 0.0
    dch = np.empty(_CHUNK)
    sch = np.empty(_CHUNK)
    ech = np.empty(_CHUNK)
    bch = np.empty(_CHUNK)
    lch = np.empty(_CHUNK)
    cost = 0.0
    for i0 in range(0, obs.size, _CHUNK):
        n = min(_CHUNK, obs.size - i0)
        _chunk_pixel(DT, ST, q, i0, n, c, dark, decay, dch, sch, ech, bch, lch)
        for e in range(n):
            i = i0 + e
            d, s, delta, base, slope = dch[e], sch[e], ech[e], bch[e], lch[e]
            r = offset + gain * base - obs[i]
            cost += r * r
            f = sign * gain * slope / delta if delta > 0.0 else 0.0
            for j in range(k):
                row[j] = f * (d * DT[i, j] + 4.0 * s * ST[i, j])
            if fit_gain:
                row[k] = base
                row[k + 1] = 1.0
            for a in range(kk):
                Jtr[a] += row[a] * r
                for b in range(a, kk):
                    JtJ[a, b] += row[a] * row[b]
    for a in range(kk):
        for b in range(a):
            JtJ[a, b] = JtJ[b, a]
    return cost


#: Pixels per chunk of :func:`candidate_costs` (their model formed in vector loops first).
_CHUNK = 64


@jit
def _chunk_phases(DT, ST, q, i0, n, dch, sch):
    """The phases' sums ``d = DT q``, ``s = ST q`` of pixels ``i0 .. i0 + n - 1`` into
    ``dch``, ``sch`` (the sums of :func:`_pixel` in its order, a load at a time for all the
    pixels, so that the loops are vector loops)."""
    for a in range(n):
        dch[a] = 0.0
        sch[a] = 0.0
    for j in range(q.size):
        qj = q[j]
        for a in range(n):
            dch[a] += DT[i0 + a, j] * qj
            sch[a] += ST[i0 + a, j] * qj


@jit
def _chunk_base(DT, ST, q, i0, n, c, dark, decay, dch, sch, bch):
    """``base`` of pixels ``i0 .. i0 + n - 1`` into ``bch`` (as :func:`_pixel_base` to the
    last bit: the same sums in the same order, pixel by pixel), the phases' sums first for
    all of them a load at a time, so that the loops are vector loops."""
    if decay > 0.0:
        for a in range(n):
            bch[a] = _pixel_base(DT, ST, q, i0 + a, c, dark, decay)
        return
    _chunk_phases(DT, ST, q, i0, n, dch, sch)
    for a in range(n):
        d = dch[a]
        s = sch[a]
        b = _sin2(c * math.sqrt(d * d + 4.0 * s * s))
        bch[a] = b if dark else 1.0 - b


@jit
def _chunk_pixel(DT, ST, q, i0, n, c, dark, decay, dch, sch, ech, bch, lch):
    """``(d, s, delta, base, slope)`` of pixels ``i0 .. i0 + n - 1`` into the five arrays (as
    :func:`_pixel` to the last bit: the same sums in the same order, pixel by pixel), the
    phases' sums first for all of them a load at a time, so that the loops are vector
    loops (:func:`pixel_normal_equations`)."""
    if decay > 0.0:
        for a in range(n):
            d, s, delta, base, slope = _pixel(DT, ST, q, i0 + a, c, dark, decay)
            dch[a] = d
            sch[a] = s
            ech[a] = delta
            bch[a] = base
            lch[a] = slope
        return
    _chunk_phases(DT, ST, q, i0, n, dch, sch)
    for a in range(n):
        d = dch[a]
        s = sch[a]
        delta = math.sqrt(d * d + 4.0 * s * s)
        b, s2x = _sin2_sin2x(c * delta)
        ech[a] = delta
        bch[a] = b if dark else 1.0 - b
        lch[a] = c * s2x


@jit
def candidate_costs(DT, ST, obs, trial, gain, offset, c, dark, fit_gain, max_gain,
                    decay=0.0, keep=0):
    """Sum of squared residuals of each candidate (column of ``trial``, ``(k, C)``); with
    ``fit_gain`` at each candidate's own best gain in ``[0, max_gain]`` and best offset (a
    linear fit of ``obs`` on its ``base``, in closed form). Arguments otherwise as
    :func:`pixel_cost`. ``O(P k C)``.

    ``keep > 0``: only the ``keep`` lowest costs are needed. A candidate stops, its cost
    ``inf``, once a lower bound of its cost over the pixels so far exceeds the ``keep``-th
    lowest cost of the candidates before it: the partial sum of squares, or with
    ``fit_gain`` the best fit of gain and offset to the pixels so far (a fit to fewer
    pixels leaves less), with a margin for rounding (``1e-9`` of ``sum (obs - mean)^2``).
    The ``keep`` lowest costs and their order are the same to the last bit."""
    n_cand = trial.shape[1]
    out = np.empty(n_cand)
    q = np.empty(trial.shape[0])
    npx = obs.size
    mean_obs = 0.0
    for i in range(npx):
        mean_obs += obs[i]
    mean_obs /= max(npx, 1)
    nkeep = min(keep, n_cand) if keep > 0 else 0
    best = np.full(max(nkeep, 1), np.inf)  # the nkeep lowest costs so far, ascending
    margin = 0.0
    if nkeep > 0 and fit_gain:
        for i in range(npx):
            o = obs[i] - mean_obs
            margin += o * o
        margin = 1e-9 * margin + 1e-12 * npx * (1.0 + max_gain * max_gain)
    dch = np.empty(_CHUNK)
    sch = np.empty(_CHUNK)
    bch = np.empty(_CHUNK)
    for j in range(n_cand):
        for a in range(q.size):
            q[a] = trial[a, j]
        bound = best[nkeep - 1] if nkeep > 0 else np.inf
        stopped = False
        if not fit_gain:
            cost = 0.0
            for i0 in range(0, npx, _CHUNK):
                n_ch = min(_CHUNK, npx - i0)
                _chunk_base(DT, ST, q, i0, n_ch, c, dark, decay, dch, sch, bch)
                for a in range(n_ch):
                    i = i0 + a
                    r = offset + gain * bch[a] - obs[i]
                    cost += r * r
                    if (i & 15) == 15 and cost > bound:
                        stopped = True
                        break
                if stopped:
                    break
            out[j] = np.inf if stopped else cost
        else:
            sb = 0.0
            sbb = 0.0
            sbo = 0.0
            soo = 0.0
            so = 0.0
            for i0 in range(0, npx, _CHUNK):
                n_ch = min(_CHUNK, npx - i0)
                _chunk_base(DT, ST, q, i0, n_ch, c, dark, decay, dch, sch, bch)
                for a in range(n_ch):
                    i = i0 + a
                    base = bch[a]
                    o = obs[i] - mean_obs
                    sb += base
                    sbb += base * base
                    sbo += base * o
                    soo += o * o
                    if nkeep > 0:
                        so += o
                        if (i & 31) == 31 and bound < np.inf:
                            n = i + 1.0
                            vbb = sbb - sb * sb / n
                            vbo = sbo - sb * so / n
                            voo = soo - so * so / n
                            if vbb > 0.0:
                                g = min(max(vbo / vbb, 0.0), max_gain)
                                if voo - 2.0 * g * vbo + g * g * vbb > bound + margin:
                                    stopped = True
                                    break
                if stopped:
                    break
            if stopped:
                out[j] = np.inf
            else:
                vbb = sbb - sb * sb / max(npx, 1)   # sum (b - mean b)^2
                g = min(max(sbo / max(vbb, 1e-12), 0.0), max_gain)  # sbo = sum (b - mean b) o'
                out[j] = soo - 2.0 * g * sbo + g * g * vbb
        if nkeep > 0 and out[j] < best[nkeep - 1]:
            pos = nkeep - 1
            while pos > 0 and best[pos - 1] > out[j]:
                best[pos] = best[pos - 1]
                pos -= 1
            best[pos] = out[j]
    return out


@jit
def pass_spans(rows_n, cols_n, where, half):
    """Per row of a box of ``rows_n`` x ``cols_n`` pixels, the spans of columns [lo, hi]
    the separable blur of ``half`` taps each side evaluates so as to score the pixels
    ``where`` (flat indices): the vertical pass's (``vlo``, ``vhi``, where the horizontal
    pass reads it) and the model's (``mlo``, ``mhi``, where the vertical pass reads it); a
    span is empty where lo > hi."""
    vlo = np.full(rows_n, cols_n)
    vhi = np.full(rows_n, -1)
    for e in range(where.size):
        r, col = where[e] // cols_n, where[e] % cols_n
        vlo[r] = min(vlo[r], max(col - half, 0))
        vhi[r] = max(vhi[r], min(col + half, cols_n - 1))
    mlo = np.full(rows_n, cols_n)
    mhi = np.full(rows_n, -1)
    for r in range(rows_n):
        if vlo[r] > vhi[r]:
            continue
        for t in range(-half, half + 1):
            rr = min(max(r + t, 0), rows_n - 1)
            mlo[rr] = min(mlo[rr], vlo[r])
            mhi[rr] = max(mhi[rr], vhi[r])
    return vlo, vhi, mlo, mhi


@jit
def vertical_row(vflat, bflat, taps, r, rows_n, cols_n, ncol, lo, hi, half):
    """The vertical blur pass of row ``r`` over its columns ``lo .. hi`` (none if
    ``lo > hi``): ``vflat`` from ``bflat``, both a ``rows_n x cols_n`` grid flattened by rows
    with ``ncol`` values per cell (flat index ``(row * cols_n + col) * ncol + a``), a tap
    ``taps[t + half]`` at a time over the row's span, all its values at once (a contiguous
    run: a vector loop; per value the same sums in the same order). Boundaries: nearest."""
    a0 = (r * cols_n + lo) * ncol
    a1 = (r * cols_n + hi + 1) * ncol
    for x in range(a0, a1):
        vflat[x] = 0.0
    for t in range(-half, half + 1):
        rr = min(max(r + t, 0), rows_n - 1)
        w = taps[t + half]
        shift = (rr - r) * cols_n * ncol
        for x in range(a0, a1):
            vflat[x] += w * bflat[x + shift]


@jit
def blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, gain, offset, c, dark,
                             fit_gain, taps, decay, with_jac, JtJ, Jtr):
    """Cost ``sum r^2`` (returned) and, with ``with_jac``, ``J^T J`` and ``J^T r`` (written
    into ``JtJ`` and ``Jtr``, as :func:`pixel_normal_equations`) of the blurred model's
    residuals at the fitted pixels.

    Parameters
    ----------
    DT, ST : (G, k) ndarray
        Stress basis times the parametrisation on every pixel of the disk's grid
        (``rows_n x cols_n``, flattened by rows; zero outside the disk).
    sel : (P,) ndarray of int64
        Grid indices of the fitted pixels; ``obs`` (P,) the photo there.
    taps : (2 h + 1,) ndarray
        Normalised Gaussian weights of the blur in grid steps (``[1]``: none).
    with_jac : bool
        Also the normal equations (else only the cost; ``JtJ``, ``Jtr`` untouched).

    Other arguments as :func:`pixel_normal_equations`.
    """
    k = q.size
    kk = Jtr.size
    ncol = 1 + k if with_jac else 1
    npix = rows_n * cols_n
    half = (taps.size - 1) // 2
    sign = 1.0 if dark else -1.0
    vlo, vhi, mlo, mhi = pass_spans(rows_n, cols_n, sel, half)
    buf = np.empty((npix, ncol))
    for r in range(rows_n):
        for i in range(r * cols_n + mlo[r], r * cols_n + mhi[r] + 1):
            if not with_jac:
                buf[i, 0] = _pixel_base(DT, ST, q, i, c, dark, decay)
                continue
            d, s, delta, base, slope = _pixel(DT, ST, q, i, c, dark, decay)
            buf[i, 0] = base
            if with_jac:
                f = sign * slope / delta if delta > 0.0 else 0.0
                for j in range(k):
                    buf[i, 1 + j] = f * (d * DT[i, j] + 4.0 * s * ST[i, j])
    if half > 0:
        # the vertical pass row by row, each tap over the row's span of all columns at once
        # (a contiguous run of the flat arrays; per value the same sums in the same order)
        vert = np.empty((npix, ncol))
        bflat = buf.reshape(npix * ncol)
        vflat = vert.reshape(npix * ncol)
        for r in range(rows_n):
            vertical_row(vflat, bflat, taps, r, rows_n, cols_n, ncol, vlo[r], vhi[r], half)
    else:
        vert = buf
    if with_jac:
        for a in range(kk):
            Jtr[a] = 0.0
            for b in range(kk):
                JtJ[a, b] = 0.0
    row = np.zeros(kk)
    val = np.empty(ncol)
    cost = 0.0
    for e in range(sel.size):
        i = sel[e]
        r, col = i // cols_n, i % cols_n
        if half > 0:
            for a in range(ncol):
                val[a] = 0.0
            for t in range(-half, half + 1):
                cc = min(max(col + t, 0), cols_n - 1)
                w = taps[t + half]
                src = r * cols_n + cc
                for a in range(ncol):
                    val[a] += w * vert[src, a]
        else:
            for a in range(ncol):
                val[a] = vert[i, a]
        res = offset + gain * val[0] - obs[e]
        cost += res * res
        if not with_jac:
            continue
        for j in range(k):
            row[j] = gain * val[1 + j]
        if fit_gain:
            row[k] = val[0]
            row[k + 1] = 1.0
        for a in range(kk):
            Jtr[a] += row[a] * res
            for b in range(a, kk):
                JtJ[a, b] += row[a] * row[b]
    if with_jac:
        for a in range(kk):
            for b in range(a):
                JtJ[a, b] = JtJ[b, a]
    return cost


@jit
def blurred_bases(DT, ST, rows_n, cols_n, sel, trial, c, dark, taps, decay):
    """The blurred model's ``base`` (``sin^2`` or ``1 - sin^2``, before gain and offset) at
    the fitted pixels for each load vector (column of ``trial``, ``(k, C)``): the values of
    :func:`blurred_normal_equations`'s cost, all candidates in one call (the passes' spans
    formed once). Returns ``(C, P)``. Without blur (``taps = [1]``) the grid may be the
    fitted pixels alone (``rows_n = 1``, ``cols_n = P``, ``sel = 0 .. P - 1``). Arguments as
    :func:`blurred_normal_equations`; ``O(G k C)``."""
    n_cand = trial.shape[1]
    npix = rows_n * cols_n
    half = (taps.size - 1) // 2
    vlo, vhi, mlo, mhi = pass_spans(rows_n, cols_n, sel, half)
    out = np.empty((n_cand, sel.size))
    q = np.empty(trial.shape[0])
    buf = np.empty(npix)
    vert = np.empty(npix)
    for j in range(n_cand):
        for a in range(q.size):
            q[a] = trial[a, j]
        for r in range(rows_n):
            for i in range(r * cols_n + mlo[r], r * cols_n + mhi[r] + 1):
                buf[i] = _pixel_base(DT, ST, q, i, c, dark, decay)
        if half > 0:
            for r in range(rows_n):
                vertical_row(vert, buf, taps, r, rows_n, cols_n, 1, vlo[r], vhi[r], half)
            for e in range(sel.size):
                i = sel[e]
                r, col = i // cols_n, i % cols_n
                v = 0.0
                for t in range(-half, half + 1):
                    cc = min(max(col + t, 0), cols_n - 1)
                    v += taps[t + half] * vert[r * cols_n + cc]
                out[j, e] = v
        else:
            for e in range(sel.size):
                out[j, e] = buf[sel[e]]
    return out


@jit_inline
def _py_max(a, b):
    """Python's ``max(a, b)`` of two floats (``a`` unless ``b > a``: a NaN ``a`` is kept)."""
    return b if b > a else a


@jit_inline
def _np_maximum(a, b):
    """:func:`numpy.maximum` of two floats (a NaN of either is returned)."""
    if a != a or b != b:
        return a + b
    return a if a >= b else b


@jit_inline
def _np_minimum(a, b):
    """:func:`numpy.minimum` of two floats (a NaN of either is returned)."""
    if a != a or b != b:
        return a + b
    return a if a <= b else b


@jit
def _nan_max_abs(x):
    """``np.max(np.abs(x))`` (NaN if any is NaN); ``x`` not empty."""
    m = abs(x[0])
    for v in x:
        a = abs(v)
        if a != a:
            return a
        if a > m:
            m = a
    return m


@jit
def _lm_eval(blurred, with_jac, DT, ST, rows_n, cols_n, sel, obs, taps, theta, k, gain,
             offset, c, dark, fit_gain, decay, A, grad):
    """The cost (and with ``with_jac`` the normal equations into ``A``, ``grad``) of the
    unknowns ``theta = (q..., [gain, offset])``, by :func:`blurred_normal_equations` or
    :func:`pixel_normal_equations` / :func:`pixel_cost` as ``disk_fit._DiskProblem``
    calls them."""
    q = theta[:k].copy()
    g, o = (theta[k], theta[k + 1]) if fit_gain else (gain, offset)
    if blurred:
        if with_jac:
            return blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, g, o, c,
                                            dark, fit_gain, taps, decay, True, A, grad)
        return blurred_normal_equations(DT, ST, rows_n, cols_n, sel, obs, q, g, o, c, dark,
                                        fit_gain, taps, decay, False, np.empty((0, 0)),
                                        np.empty(0))
    if with_jac:
        return pixel_normal_equations(DT, ST, obs, q, g, o, c, dark, fit_gain, A, grad,
                                      decay)
    return pixel_cost(DT, ST, obs, q, g, o, c, dark, decay)


@jit
def box_lm(blurred, DT, ST, rows_n, cols_n, sel, obs, taps, theta0, k, gain, offset, c,
           dark, fit_gain, decay, lower, upper, max_nfev, ftol, xtol):
    """The projected Levenberg-Marquardt of ``disk_fit._box_lm`` on one disk's pixels (no
    Coulomb rows), the whole loop compiled: the same operations in the same order, the
    normal equations and costs from the kernels above (``blurred``: the blurred model on
    the disk's grid, :func:`blurred_normal_equations`; else :func:`pixel_normal_equations`
    and :func:`pixel_cost` on the fitted pixels), the damped systems by
    :func:`numpy.linalg.solve` (the same LAPACK ``gesv``).

    Parameters
    ----------
    blurred : bool
        Which model (the grid arguments ``rows_n``, ``cols_n``, ``sel``, ``taps`` are read
        only with it).
    theta0 : (kk,) ndarray
        Start, already inside the bounds (``kk = k + 2`` with ``fit_gain``, else ``k``).
    k : int
        Loads' unknowns (columns of ``DT``, ``ST``).
    lower, upper : (kk,) ndarray
        Bounds.
    max_nfev : int
        Most evaluations.
    ftol, xtol : float
        Tolerances (``disk_fit._box_lm``).

    Other arguments as :func:`blurred_normal_equations`.

    Returns
    -------
    theta, converged, nfev, status
        ``status`` 0, or 1 when a damped system held a value that is not finite (there
        :func:`numpy.linalg.solve` and Numba's differ: the caller reruns the loop in Python).
    """
    kk = theta0.size
    theta = theta0.copy()
    A = np.empty((kk, kk))
    grad = np.empty(kk)
    cost = _lm_eval(blurred, True, DT, ST, rows_n, cols_n, sel, obs, taps, theta, k, gain,
                    offset, c, dark, fit_gain, decay, A, grad)
    nfev = 1
    lam = 1e-3
    converged = False
    free = np.empty(kk, dtype=np.int64)
    trial = theta.copy()
    new_cost = cost
    while nfev < max_nfev:
        nf = 0
        for a in range(kk):
            held = ((theta[a] <= lower[a]) and (grad[a] > 0)) or (
                (theta[a] >= upper[a]) and (grad[a] < 0))
            if not held:
                free[nf] = a
                nf += 1
        if nf == 0 or not math.isfinite(cost):
            converged = nf == 0
            break
        Af = np.empty((nf, nf))
        gf = np.empty(nf)
        diag = np.empty(nf)
        finite = True
        for a in range(nf):
            gf[a] = grad[free[a]]
            finite = finite and math.isfinite(gf[a])
            for b in range(nf):
                Af[a, b] = A[free[a], free[b]]
                finite = finite and math.isfinite(Af[a, b])
            diag[a] = Af[a, a]
        dmax = diag[0]
        for a in range(nf):
            if diag[a] != diag[a]:
                dmax = diag[a]
                break
            if diag[a] > dmax:
                dmax = diag[a]
        floor = 1e-12 * _py_max(dmax, 1e-300)
        for a in range(nf):
            diag[a] = _np_maximum(diag[a], floor)
        accepted = False
        M = np.empty((nf, nf))
        while nfev < max_nfev and lam < 1e12:
            for a in range(nf):
                for b in range(nf):
                    M[a, b] = Af[a, b] + (lam * diag[a] if a == b else 0.0)
                    finite = finite and math.isfinite(M[a, b])
            if not finite:
                return theta, converged, nfev, 1
            solved = True
            step = np.empty(nf)
            try:
                step = np.linalg.solve(M, gf)
            except Exception:  # singular (LAPACK's info > 0), as numpy's LinAlgError
                solved = False
            if not solved:
                lam *= 4.0
                continue
            for a in range(kk):
                trial[a] = theta[a]
            for a in range(nf):
                trial[free[a]] += -step[a]
            for a in range(kk):
                trial[a] = _np_minimum(_np_maximum(trial[a], lower[a]), upper[a])
            new_cost = _lm_eval(blurred, False, DT, ST, rows_n, cols_n, sel, obs, taps,
                                trial, k, gain, offset, c, dark, fit_gain, decay, A, grad)
            nfev += 1
            if new_cost < cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            converged = lam >= 1e12
            break
        diff = np.empty(kk)
        for a in range(kk):
            diff[a] = trial[a] - theta[a]
        moved = _nan_max_abs(diff)
        change = (cost - new_cost) / _py_max(cost, 1e-300)
        for a in range(kk):
            theta[a] = trial[a]
        lam = _py_max(lam / 3.0, 1e-9)
        if change < ftol or moved <= xtol * _py_max(_nan_max_abs(theta), 1e-12):
            converged = True
            break
        cost = _lm_eval(blurred, True, DT, ST, rows_n, cols_n, sel, obs, taps, theta, k,
                        gain, offset, c, dark, fit_gain, decay, A, grad)
        nfev += 1
    return theta, converged, nfev, 0
