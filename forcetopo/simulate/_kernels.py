"""Numba kernels (serial and threaded) of the DEM engine, wrapped by :mod:`.engine`.

Internal data layout (all C-contiguous float64 unless noted; ``N`` bulk disks, ``Nw`` wall
disks, ``Nt = N + Nw``):

``g`` : (3, 5, Nt)
    Gear values, scaled: ``g[d, k, i] = dt**k / k! * d^k q_d / dt^k`` for the coordinates
    ``q = (x, y, theta)``. Bulk disks occupy ``[0, N)`` in the *internal* (cell-sorted) order,
    wall disks ``[N, Nt)`` in a fixed order (wall 0 = left, 1 = right, 2 = bottom, 3 = top, each
    row from low to high coordinate). For wall disks only ``g[0:2, 0:2]`` is used.
``frc`` : (3, Nt)
    Force x, y and torque of the last evaluation.
``rad`` : (Nt,), ``inv_m`` : (Nt,) (0 for wall disks), ``inv_i`` : (N,)
``order`` : (N,) int64
    ``order[i]`` is the original index of internal disk ``i``.
``nstart`` : (N+1,) int64, ``nj`` : (cap,) int64
    Half neighbour list: the partners of internal disk ``i`` are ``nj[nstart[i]:nstart[i+1]]``,
    bulk partners ``j > i`` and wall disks ``j >= N``.
``xi`` : (2, cap)
    Tangential spring of every list entry, oriented as ``i`` relative to ``j`` [d_ave].
``mb`` : (cap,)
    Reduced mass of every entry (computed at the rebuild).
``rec`` : (3, cap)
    Overlap, signed normal force and ``|F_t|`` of every entry, recorded at the last step of a
    run (overlap <= 0: no contact).
``par`` : (NPAR,) parameters, see the ``P_*`` indices.

Floating-point sums are always formed in the same order (no fastmath), so the results are
bit-reproducible; the threaded sweep (:func:`thread_steps`) forms every sum in the serial
order too, so it gives the same bits for any number of threads.
"""

from __future__ import annotations

import math

import numpy as np

from .._numba import jit, jit_inline
from ._barrier import barrier, cycles, publish, wait_for
from ._shift import shifted
from ._contact import P_GN_DT, P_GT_DT, P_KN, P_KT, P_MU, law, pair_force  # noqa: F401

#: Loop indices are cast to this unsigned type: Numba then drops its negative-index
#: wraparound (a select per array access), which also lets LLVM vectorize the pair loops.
U = np.uint64

# indices into the parameter vector: the contact law's P_KN, P_KT, P_GN_DT, P_GT_DT, P_MU
# (0-4, :mod:`._contact`), then
P_DT = 5
P_VC = 6
P_SKIN = 7
P_ROWS = 8  # wall rows: ROWS_RIGID (model.md) or ROWS_AFFINE (rows contract with the box)
P_LREF_Y = 9  # affine rows: y span of the centre lines at which the left/right rows touch
P_LREF_X = 10  # affine rows: x span at which the bottom/top rows touch
P_WALL_VFAC = 11  # fastest wall disk / vc (1 for rigid rows): bound of the wall displacement
NPAR = 12

ROWS_RIGID = 0.0
ROWS_AFFINE = 1.0

# Gear corrector coefficients for second-order equations, 5 values (Allen & Tildesley)
C0 = 19.0 / 120.0
C1 = 3.0 / 4.0
C3 = 1.0 / 2.0
C4 = 1.0 / 12.0


@jit
def wall_lines(wall0, vc, t):
    """Centre lines (x_left, x_right, y_bottom, y_top) of the walls at time ``t``."""
    out = np.empty(4)
    out[0] = wall0[0] + vc * t
    out[1] = wall0[1] - vc * t
    out[2] = wall0[2] + vc * t
    out[3] = wall0[3] - vc * t
    return out


@jit
def _row_scale(w, lines, par):
    """Spacing of the disks of affine row ``w`` [d_ave]: current span / reference span of the
    perpendicular walls' centre lines (1 at the reference)."""
    if w < 2:
        return (lines[3] - lines[2]) / par[P_LREF_Y]
    return (lines[1] - lines[0]) / par[P_LREF_X]


@jit
def set_walls(N, g, wall0, wlo, woff, vc, dt, t, par):
    """Place the wall disks at time ``t`` and give them their (scaled) velocity.

    Rigid rows (model.md): disk ``k`` of row ``w`` sits at the along-wall coordinate
    ``wlo[w] + k`` and moves only inward. Affine rows: the row of ``2 m + 1`` disks keeps its
    centre ``c = wlo[w] + m`` and contracts with the perpendicular side, disk ``k`` at
    ``c + (k - m) s(t)`` with ``s = L(t) / L_ref`` (``L`` the distance between the
    perpendicular walls' centre lines), so its along-wall velocity is ``-(k - m) 2 vc / L_ref``.
    """
    lines = wall_lines(wall0, vc, t)
    vs = vc * dt
    affine = par[P_ROWS] == ROWS_AFFINE
    for w in range(4):
        nk = woff[w + 1] - woff[w]
        half = 0.5 * (nk - 1)
        centre = wlo[w] + half
        scale = 1.0
        rate = 0.0
        if affine:
            scale = _row_scale(w, lines, par)
            rate = -2.0 * vs / (par[P_LREF_Y] if w < 2 else par[P_LREF_X])
        for k in range(nk):
            j = N + woff[w] + k
            if affine:
                along = centre + (k - half) * scale
                va = (k - half) * rate
            else:
                along = wlo[w] + k
                va = 0.0
            if w < 2:
                g[0, 0, j] = lines[w]
                g[1, 0, j] = along
                g[0, 1, j] = vs if w == 0 else -vs
                g[1, 1, j] = va
            else:
                g[0, 0, j] = along
                g[1, 0, j] = lines[w]
                g[0, 1, j] = va
                g[1, 1, j] = vs if w == 2 else -vs
            g[2, 1, j] = 0.0


@jit
def _predict_range(lo, hi, g, ref):
    """:func:`predict` for the bulk disks ``lo .. hi-1``; returns their largest squared
    displacement from ``ref``."""
    for d in range(3):
        for i in range(U(lo), U(hi)):
            r0 = g[d, 0, i]
            r1 = g[d, 1, i]
            r2 = g[d, 2, i]
            r3 = g[d, 3, i]
            r4 = g[d, 4, i]
            g[d, 0, i] = r0 + r1 + r2 + r3 + r4
            g[d, 1, i] = r1 + 2.0 * r2 + 3.0 * r3 + 4.0 * r4
            g[d, 2, i] = r2 + 3.0 * r3 + 6.0 * r4
            g[d, 3, i] = r3 + 4.0 * r4
    dmax = 0.0
    for i in range(U(lo), U(hi)):
        dx = g[0, 0, i] - ref[0, i]
        dy = g[1, 0, i] - ref[1, i]
        d2 = dx * dx + dy * dy
        if d2 > dmax:
            dmax = d2
    return dmax


@jit
def _displacement(N, g, ref):
    """Largest squared displacement of the bulk disks from ``ref``."""
    dmax = 0.0
    for i in range(U(N)):
        dx = g[0, 0, i] - ref[0, i]
        dy = g[1, 0, i] - ref[1, i]
        d2 = dx * dx + dy * dy
        if d2 > dmax:
            dmax = d2
    return dmax


@jit
def _predict_only(N, g):
    """:func:`predict` without its displacement (:func:`_moved` decides on the list)."""
    for d in range(3):
        for i in range(U(N)):
            r0 = g[d, 0, i]
            r1 = g[d, 1, i]
            r2 = g[d, 2, i]
            r3 = g[d, 3, i]
            r4 = g[d, 4, i]
            g[d, 0, i] = r0 + r1 + r2 + r3 + r4
            g[d, 1, i] = r1 + 2.0 * r2 + 3.0 * r3 + 4.0 * r4
            g[d, 2, i] = r2 + 3.0 * r3 + 6.0 * r4
            g[d, 3, i] = r3 + 4.0 * r4


@jit
def _moved(N, g, ref, thr2, nref, nthr2):
    """Numbers of bulk disks whose squared displacement exceeds ``thr2`` from ``ref`` and
    ``nthr2`` from ``nref``: counts, not maxima, so that it is a vector loop (a maximum
    reduction is not vectorized without fastmath)."""
    cnt = 0
    cntn = 0
    for i in range(U(N)):
        x = g[0, 0, i]
        y = g[1, 0, i]
        dx = x - ref[0, i]
        dy = y - ref[1, i]
        cnt += 1 if dx * dx + dy * dy > thr2 else 0
        ex = x - nref[0, i]
        ey = y - nref[1, i]
        cntn += 1 if ex * ex + ey * ey > nthr2 else 0
    return cnt, cntn


@jit
def _correct_range(lo, hi, g, frc, inv_m, inv_i, half_dt2):
    """:func:`correct` for the bulk disks ``lo .. hi-1``."""
    for d in range(3):
        for i in range(U(lo), U(hi)):
            if d < 2:
                acc = frc[d, i] * inv_m[i]
            else:
                acc = frc[2, i] * inv_i[i]
            corr = half_dt2 * acc - g[d, 2, i]
            g[d, 0, i] += C0 * corr
            g[d, 1, i] += C1 * corr
            g[d, 2, i] += corr
            g[d, 3, i] += C3 * corr
            g[d, 4, i] += C4 * corr


@jit
def correct_predict(N, g, frc, inv_m, inv_i, half_dt2):
    """:func:`correct` of this step and :func:`_predict_only` of the next in one pass over
    the Gear values: each coordinate's five values read once and written once (the
    corrected values of rows 0-3 stay in registers; row 4 is not changed by the predictor).
    Every value is the same sequence of floating-point operations as in the two kernels, so
    the same bits; one loop per coordinate (seven streams), not one over all fifteen values
    (that loop ran at a third of the speed)."""
    for d in range(2):
        for i in range(U(N)):
            corr = half_dt2 * (frc[d, i] * inv_m[i]) - g[d, 2, i]
            r0 = g[d, 0, i] + C0 * corr
            r1 = g[d, 1, i] + C1 * corr
            r2 = g[d, 2, i] + corr
            r3 = g[d, 3, i] + C3 * corr
            r4 = g[d, 4, i] + C4 * corr
            g[d, 0, i] = r0 + r1 + r2 + r3 + r4
            g[d, 1, i] = r1 + 2.0 * r2 + 3.0 * r3 + 4.0 * r4
            g[d, 2, i] = r2 + 3.0 * r3 + 6.0 * r4
            g[d, 3, i] = r3 + 4.0 * r4
            g[d, 4, i] = r4
    for i in range(U(N)):
        corr = half_dt2 * (frc[2, i] * inv_i[i]) - g[2, 2, i]
        r0 = g[2, 0, i] + C0 * corr
        r1 = g[2, 1, i] + C1 * corr
        r2 = g[2, 2, i] + corr
        r3 = g[2, 3, i] + C3 * corr
        r4 = g[2, 4, i] + C4 * corr
        g[2, 0, i] = r0 + r1 + r2 + r3 + r4
        g[2, 1, i] = r1 + 2.0 * r2 + 3.0 * r3 + 4.0 * r4
        g[2, 2, i] = r2 + 3.0 * r3 + 6.0 * r4
        g[2, 3, i] = r3 + 4.0 * r4
        g[2, 4, i] = r4


@jit
def predict(N, g, ref):
    """Gear predictor for the bulk disks; returns the largest squared displacement from ``ref``."""
    return _predict_range(0, N, g, ref)


@jit
def correct(N, g, frc, inv_m, inv_i, half_dt2):
    """Gear corrector for the bulk disks from the forces in ``frc``."""
    _correct_range(0, N, g, frc, inv_m, inv_i, half_dt2)


@jit
def _stripe_forces(lo, hi, N, g, frc, rad, inv_m, nstart, nj, xi, mb, rec, fn_sum, par,
                   spring_on, want_fn, record):
    """Forces of the list entries owned by the internal disks ``lo .. hi-1`` (one stripe).

    Writes to the owners and to their bulk partners, which lie in the same or the next
    stripe; wall disks get nothing written (infinite mass).
    """
    lw = law(par)
    static = par[P_KT] > 0.0
    for i in range(lo, hi):
        xi_ = g[0, 0, i]
        yi_ = g[1, 0, i]
        vxi = g[0, 1, i]
        vyi = g[1, 1, i]
        wi = g[2, 1, i]
        ri = rad[i]
        fxi = 0.0
        fyi = 0.0
        tqi = 0.0
        fni = 0.0
        for k in range(nstart[i], nstart[i + 1]):
            j = nj[k]
            dx = xi_ - g[0, 0, j]
            dy = yi_ - g[1, 0, j]
            rs = ri + rad[j]
            if dx * dx + dy * dy >= rs * rs:
                if xi[0, k] != 0.0 or xi[1, k] != 0.0:
                    xi[0, k] = 0.0
                    xi[1, k] = 0.0
                if record:
                    rec[0, k] = 0.0
                    rec[1, k] = 0.0
                    rec[2, k] = 0.0
                continue
            _, _, fx, fy, ti, tj, fn, ov, ftx, fty, sx, sy = pair_force(
                dx, dy, vxi - g[0, 1, j], vyi - g[1, 1, j], wi, g[2, 1, j], ri, rad[j], mb[k],
                xi[0, k], xi[1, k], lw, static, True, spring_on, True)
            if static:
                xi[0, k] = sx
                xi[1, k] = sy
            fxi += fx
            fyi += fy
            tqi -= ti
            if j < N:
                frc[0, j] -= fx
                frc[1, j] -= fy
                frc[2, j] -= tj
            if want_fn:
                afn = abs(fn)
                fni += afn
                if j < N:
                    fn_sum[j] += afn
            if record:
                rec[0, k] = ov
                rec[1, k] = fn
                rec[2, k] = math.sqrt(ftx * ftx + fty * fty)
        frc[0, i] += fxi
        frc[1, i] += fyi
        frc[2, i] += tqi
        if want_fn:
            fn_sum[i] += fni


@jit
def forces(N, Nt, g, frc, rad, inv_m, nstart, nj, xi, mb, rec, fn_sum, par, sstart,
           spring_on, want_fn, record):
    """Contact forces and torques of all list entries, updating the tangential springs.

    The disks are visited stripe by stripe (a stripe is one row of cells), first the even
    stripes, then the odd ones; :func:`forces_parallel` does the same with the stripes of a
    phase in parallel, so both give the same bits. ``spring_on`` = 0.0 evaluates without
    advancing the springs (initial state).
    """
    for d in range(3):
        for i in range(Nt):
            frc[d, i] = 0.0
    if want_fn:
        for i in range(Nt):
            fn_sum[i] = 0.0
    ns = sstart.shape[0] - 1
    for phase in range(2):
        for s in range(phase, ns, 2):
            _stripe_forces(sstart[s], sstart[s + 1], N, g, frc, rad, inv_m, nstart, nj, xi,
                           mb, rec, fn_sum, par, spring_on, want_fn, record)


# --------------------------------------------------------------------------------------
# The same force evaluation in three passes, for speed: (1) find the list entries in contact
# and gather their pair data into contiguous rows (resetting the springs of the others);
# (2) do the pair arithmetic in a branch-free loop that LLVM turns into SIMD code; (3) scatter
# forces and springs back, owner by owner in the stripe order of forces(). Every loop gets a
# pair's values from the one contact law, _contact.pair_force (inlined), and the order of
# every sum is that of _stripe_forces, so the results are the same bits (tested).
# Rows of the scratch T (one column per contact):
#   in:  dx, dy, dvx, dvy, w_i, w_j, r_i, r_j, xi_x, xi_y, mbar
#   out: F_x, F_y, a_i (n x F_t), a_j (n x F_t), |F_n|, xi_x, xi_y (rows 0-4, 8-9)
NSCRATCH = 11

#: The compacting variant scans only the list entries within ``NEAR_FRACTION * skin`` of
#: contact, refreshed whenever a disk has moved about half that far (:func:`run_steps`): in
#: loose packings most entries are far from contact.
NEAR_FRACTION = 0.1


@jit
def entry_owners(N, nstart, nj, rad, own, rsum):
    """Owner ``own[k]`` and radii sum ``rsum[k]`` of every entry of the current list (the
    flat scan of :func:`_gather` reads them instead of walking the owners' short lists)."""
    for i in range(U(N)):
        ri = rad[i]
        for k in range(U(nstart[i]), U(nstart[i + U(1)])):
            own[k] = i
            rsum[k] = ri + rad[U(nj[k])]


@jit_inline
def _put_contact(T, idx, oc, c, k, i, j, dx, dy, g, rad, xi, mb):
    """Column ``c`` of ``T`` (:func:`_gather`): entry ``k`` of owner ``i`` and neighbour ``j``
    in contact, at separation ``(dx, dy)``; its entry into ``idx[c]``, its owner into
    ``oc[c]``. Inlined into the three gathers."""
    idx[c] = k
    oc[c] = i
    T[0, c] = dx
    T[1, c] = dy
    T[2, c] = g[0, 1, i] - g[0, 1, j]
    T[3, c] = g[1, 1, i] - g[1, 1, j]
    T[4, c] = g[2, 1, i]
    T[5, c] = g[2, 1, j]
    T[6, c] = rad[i]
    T[7, c] = rad[j]
    T[8, c] = xi[0, k]
    T[9, c] = xi[1, k]
    T[10, c] = mb[k]


@jit
def _gather(m, g, rad, nj, xi, mb, own, rsum, T, idx, oc):
    """The entries ``0 .. m-1`` in contact into ``T[:, c]``, their entry in ``idx[c]`` and
    owner in ``oc[c]`` (in entry order); resets the springs of the others. Returns the number
    of contacts. One flat loop over the entries: no branch on the owners' list lengths."""
    c = 0
    for k in range(U(m)):
        i = U(own[k])
        j = U(nj[k])
        dx = g[0, 0, i] - g[0, 0, j]
        dy = g[1, 0, i] - g[1, 0, j]
        rs = rsum[k]
        r2 = dx * dx + dy * dy
        if r2 >= rs * rs:
            if xi[0, k] != 0.0 or xi[1, k] != 0.0:
                xi[0, k] = 0.0
                xi[1, k] = 0.0
            continue
        _put_contact(T, idx, oc, c, k, i, j, dx, dy, g, rad, xi, mb)
        c += 1
    return c


@jit
def _gather_refresh(m, g, rad, nj, xi, mb, own, rsum, T, idx, oc, near, delta, kt_on):
    """:func:`_gather` of all entries ``0 .. m-1`` that also lists in ``near`` (ascending)
    the entries closer than ``delta`` to contact (gap ``|d| - r_i - r_j < delta``); returns
    the numbers of contacts and of near entries. The springs of all non-contacts are reset
    (with ``kt_on``; without it every spring is zero)."""
    c = 0
    q = 0
    for k in range(U(m)):
        i = U(own[k])
        j = U(nj[k])
        dx = g[0, 0, i] - g[0, 0, j]
        dy = g[1, 0, i] - g[1, 0, j]
        rs = rsum[k]
        rd = rs + delta
        r2 = dx * dx + dy * dy
        if r2 < rd * rd:
            near[q] = k
            q += 1
        if r2 >= rs * rs:
            if kt_on:
                if xi[0, k] != 0.0 or xi[1, k] != 0.0:
                    xi[0, k] = 0.0
                    xi[1, k] = 0.0
            continue
        _put_contact(T, idx, oc, c, k, i, j, dx, dy, g, rad, xi, mb)
        c += 1
    return c, q


@jit
def _near_rows(mn, near, own, nj, rsum, nown, nnj, nrs):
    """Owner, neighbour and radii sum of the near entries ``near[0:mn]`` in their order, so
    that :func:`_gather_near_rows` reads them as streams, not through the entry index."""
    for q in range(U(mn)):
        k = U(near[q])
        nown[q] = own[k]
        nnj[q] = nj[k]
        nrs[q] = rsum[k]


@jit
def _gather_near_rows(mn, near, nown, nnj, nrs, g, rad, xi, mb, T, idx, oc):
    """:func:`_gather` over the near entries ``near[0:mn]`` only (:func:`_gather_refresh`),
    their owners, neighbours and radii sums read from :func:`_near_rows`: the same contacts
    in the same order, as long as no entry left out can have come into contact (the
    caller's displacement bound). Springs are not tested: a left-out entry's spring is zero
    (reset at the refresh, and no contact since), and with static friction the caller resets
    those of the last step's contacts afterwards (:func:`_reset_springs`)."""
    c = 0
    for q in range(U(mn)):
        i = U(nown[q])
        j = U(nnj[q])
        dx = g[0, 0, i] - g[0, 0, j]
        dy = g[1, 0, i] - g[1, 0, j]
        rs = nrs[q]
        r2 = dx * dx + dy * dy
        if r2 >= rs * rs:
            continue
        k = U(near[q])
        _put_contact(T, idx, oc, c, k, i, j, dx, dy, g, rad, xi, mb)
        c += 1
    return c


@jit
def _reset_springs(nc, idx, xi):
    """Reset the springs of the entries ``idx[0:nc]`` (where nonzero, as :func:`_gather`
    resets a non-contact's).

    With static friction only the contacts of the last evaluation can have a nonzero spring
    (every other entry was reset then, and the scatter writes the contacts' springs alone).
    So :func:`_gather_near_rows` runs without a spring test (the contacts' springs are
    read into ``T`` as before) and this resets the springs of the last
    evaluation's contacts afterwards: those no longer in contact end as the test would have
    left them, and the scatter rewrites those still in contact. The same springs, without
    two loads and a branch at every near entry that is not a contact."""
    for c in range(U(nc)):
        k = U(idx[c])
        x0 = xi[0, k]
        x1 = xi[1, k]
        z = (x0 != 0.0) | (x1 != 0.0)
        xi[0, k] = 0.0 if z else x0
        xi[1, k] = 0.0 if z else x1


@jit_inline
def _compact_loop(c0, c1, T, lw, static):
    """:func:`.pair_force` of the gathered contacts ``c0 .. c1-1`` (columns of ``T``,
    :func:`_gather`): results into rows 0-4 and, with static friction, the springs into
    rows 8-9. Inlined with ``static`` a constant: one loop for each friction law, the cap a
    select in it."""
    for c in range(U(c0), U(c1)):
        _, _, fx, fy, ti, tj, fn, _, _, _, sx, sy = pair_force(
            T[0, c], T[1, c], T[2, c], T[3, c], T[4, c], T[5, c], T[6, c], T[7, c], T[10, c],
            T[8, c], T[9, c], lw, static, True, 1.0, True)
        if static:
            T[8, c] = sx
            T[9, c] = sy
        T[0, c] = fx
        T[1, c] = fy
        T[2, c] = ti
        T[3, c] = tj
        T[4, c] = abs(fn)


@jit
def _pair_math(c0, c1, T, par):
    """Pair arithmetic of the gathered contacts ``c0 .. c1-1``."""
    lw = law(par)
    if par[P_KT] > 0.0:
        _compact_loop(c0, c1, T, lw, True)
    else:
        _compact_loop(c0, c1, T, lw, False)


@jit
def _scatter_flat(c0, c1, N, nj, xi, T, idx, oc, frc, fn_sum, want_fn, kt_on):
    """Forces and springs of the contacts ``c0 .. c1-1`` (one stripe's, in entry order) onto
    their owners and partners. One flat loop over the contacts (an owner's are consecutive),
    the owners' sums written through at each of their contacts as :func:`_scatter_all` does
    (value before the owner's first contact + partial sum: after its last contact the value
    of summing first and adding once); no branch on an owner's number of contacts. Wall
    partners get their share in the wall rows of ``frc`` and ``fn_sum`` (scratch, never
    read)."""
    prev = U(0xFFFFFFFFFFFFFFFF)
    bx = 0.0
    by = 0.0
    bt = 0.0
    bn = 0.0
    sx = 0.0
    sy = 0.0
    st = 0.0
    sn = 0.0
    for c in range(U(c0), U(c1)):
        i = U(oc[c])
        k = U(idx[c])
        j = U(nj[k])
        first = i != prev
        prev = i
        bx = frc[0, i] if first else bx
        by = frc[1, i] if first else by
        bt = frc[2, i] if first else bt
        if kt_on:
            xi[0, k] = T[8, c]
            xi[1, k] = T[9, c]
        fx = T[0, c]
        fy = T[1, c]
        sx = (0.0 if first else sx) + fx
        sy = (0.0 if first else sy) + fy
        st = (0.0 if first else st) - T[2, c]
        frc[0, j] -= fx
        frc[1, j] -= fy
        frc[2, j] -= T[3, c]
        frc[0, i] = bx + sx
        frc[1, i] = by + sy
        frc[2, i] = bt + st
        if want_fn:
            afn = T[4, c]
            bn = fn_sum[i] if first else bn
            sn = (0.0 if first else sn) + afn
            fn_sum[j] += afn
            fn_sum[i] = bn + sn


@jit
def _stripe_contacts(nc, oc, sstart, cs):
    """``cs[s]``: the first contact whose owner lies in stripe ``s`` or above (``cs[ns]`` =
    ``nc``)."""
    c = 0
    for s in range(sstart.shape[0]):
        lo = sstart[s]
        while c < nc and oc[c] < lo:
            c += 1
        cs[s] = c


@jit
def forces_fast(N, Nt, g, frc, rad, nstart, nj, xi, mb, fn_sum, par, sstart, T, idx, own,
                rsum, oc, cs, want_fn):
    """:func:`forces` (springs advanced, nothing recorded) in three passes; same bits.

    Scratch: ``T`` (NSCRATCH, cap), ``idx``, ``oc`` (cap,) int64, ``cs`` (at least the
    number of stripes + 1) int64; ``own`` (cap,) int64 and ``rsum`` (cap,) filled by
    :func:`entry_owners` for the current list. Returns the number of contacts.
    """
    nc = _gather(nstart[N], g, rad, nj, xi, mb, own, rsum, T, idx, oc)
    _compact_finish(nc, N, Nt, nj, xi, frc, fn_sum, par, sstart, T, idx, oc, cs, want_fn)
    return nc


@jit
def _compact_finish(nc, N, Nt, nj, xi, frc, fn_sum, par, sstart, T, idx, oc, cs, want_fn):
    """Pair arithmetic and scatter of the ``nc`` gathered contacts (:func:`forces_fast`)."""
    _pair_math(0, nc, T, par)
    for d in range(3):
        for i in range(Nt):
            frc[d, i] = 0.0
    if want_fn:
        for i in range(Nt):
            fn_sum[i] = 0.0
    kt_on = par[P_KT] > 0.0
    ns = sstart.shape[0] - 1
    _stripe_contacts(nc, oc, sstart, cs)
    for phase in range(2):
        for s in range(phase, ns, 2):
            _scatter_flat(cs[s], cs[s + 1], N, nj, xi, T, idx, oc, frc, fn_sum, want_fn,
                          kt_on)


# The dense variant of the three passes, for packings where most list entries are contacts:
# no compaction (the contact test of the gather pass would be a poorly predicted branch);
# the pair arithmetic runs on every entry and a non-contact contributes exact zeros, which
# leave every sum unchanged (x + 0.0 == x, and the sums start at +0.0), so again the bits
# are those of forces(). Rows of T: dx, dy, dvx, dvy, w_i, w_j, r_i, r_j, then results
# F_x, F_y, a_i (n x F_t), a_j (n x F_t), |F_n| in rows R_FX .. R_FN (0-4, over the inputs:
# a row read and rewritten in the same pass costs no extra memory traffic).
R_FX = 0
R_FY = 1
R_TI = 2
R_TJ = 3
R_FN = 4


@jit
def _gather_all(k0, k1, g, own, nj, T):
    """Rows 0-5 of ``T`` for the entries ``k0 .. k1-1`` (rows 6-7, the radii, change only with
    the list: :func:`_gather_radii`). One flat loop over the entries, with their owners
    ``own`` (:func:`entry_owners`): no branch on the owners' list lengths."""
    for k in range(U(k0), U(k1)):
        i = U(own[k])
        j = U(nj[k])
        T[0, k] = g[0, 0, i] - g[0, 0, j]
        T[1, k] = g[1, 0, i] - g[1, 0, j]
        T[2, k] = g[0, 1, i] - g[0, 1, j]
        T[3, k] = g[1, 1, i] - g[1, 1, j]
        T[4, k] = g[2, 1, i]
        T[5, k] = g[2, 1, j]


@jit
def _gather_radii(lo, hi, rad, nstart, nj, T):
    """Rows 6-7 of ``T`` (r_i, r_j) for the entries of owners ``lo .. hi-1``."""
    for i in range(U(lo), U(hi)):
        ri = rad[i]
        for k in range(U(nstart[i]), U(nstart[i + U(1)])):
            T[6, k] = ri
            T[7, k] = rad[U(nj[k])]


@jit_inline
def _dense_loop(k0, k1, T, xi, mb, lw, static):
    """:func:`.pair_force` of the entries ``k0 .. k1-1`` without the cap, exact zeros for a
    non-contact, a capped contact marked with ``T[R_FN, k] = -1``; returns the numbers of
    contacts and of capped ones. Inlined with ``static`` a constant: one vector loop for each
    friction law (the loop's arrays are passed once, outside it: no reference counting in
    it)."""
    nc = 0
    ncap = 0
    for k in range(U(k0), U(k1)):
        contact, capped, fx, fy, ti, tj, fn, _, _, _, sx, sy = pair_force(
            T[0, k], T[1, k], T[2, k], T[3, k], T[4, k], T[5, k], T[6, k], T[7, k], mb[k],
            xi[0, k], xi[1, k], lw, static, True, 1.0, False)
        capped = capped & contact
        nc += 1 if contact else 0
        ncap += 1 if capped else 0
        if static:
            xi[0, k] = sx if contact else 0.0
            xi[1, k] = sy if contact else 0.0
        T[R_FX, k] = fx if contact else 0.0
        T[R_FY, k] = fy if contact else 0.0
        T[R_TI, k] = ti if contact else 0.0
        T[R_TJ, k] = tj if contact else 0.0
        afn = abs(fn) if contact else 0.0
        T[R_FN, k] = -1.0 if capped else afn  # (one select each: a nested one is slow)
    return nc, ncap


@jit
def _pair_math_all(lo, hi, g, nstart, nj, T, xi, mb, par):
    """Pair arithmetic of the entries of owners ``lo .. hi-1``; returns the number of contacts.

    The vector loop takes every tangential force as uncapped, which spares it a square root
    and a division per entry; the few contacts where the Coulomb cap acts (under 1 % in slow
    compressions) are marked with ``T[R_FN, k] = -1`` and redone by :func:`_redo_capped`.
    """
    lw = law(par)
    if par[P_KT] > 0.0:
        nc, ncap = _dense_loop(nstart[lo], nstart[hi], T, xi, mb, lw, True)
    else:
        nc, ncap = _dense_loop(nstart[lo], nstart[hi], T, xi, mb, lw, False)
    if ncap > 0:
        _redo_capped(lo, hi, g, nstart, nj, T, xi, mb, par, ncap)
    return nc


@jit
def _redo_capped(lo, hi, g, nstart, nj, T, xi, mb, par, ncap):
    """The entries of owners ``lo .. hi-1`` that :func:`_pair_math_all` marked as capped
    (``T[R_FN, k] < 0``), with the Coulomb cap (:func:`.pair_force` from the trial spring,
    so the same bits as the other loops). Their pair data are gathered again as
    :func:`_gather_all` does (the results overwrote them); ``xi[:, k]`` holds the trial
    spring of the vector loop. Cost: a scan of the entries up to the last of the ``ncap``
    capped ones, and O(log N) for each of them."""
    lw = law(par)
    static = par[P_KT] > 0.0
    k0 = U(nstart[lo])
    k1 = U(nstart[hi])
    left = ncap
    for b0 in range(k0, k1, U(64)):  # blocks of 64 entries, counted by a vector loop
        if left == 0:
            break
        b1 = min(b0 + U(64), k1)
        nb = 0
        for k in range(b0, b1):
            nb += 1 if T[R_FN, k] < 0.0 else 0
        if nb == 0:
            continue
        left -= nb
        for k in range(b0, b1):
            if T[R_FN, k] >= 0.0:
                continue
            i = U(np.searchsorted(nstart, k, side="right") - 1)  # the owner of entry k
            j = U(nj[k])
            _, _, fx, fy, ti, tj, fn, _, _, _, sx, sy = pair_force(
                g[0, 0, i] - g[0, 0, j], g[1, 0, i] - g[1, 0, j], g[0, 1, i] - g[0, 1, j],
                g[1, 1, i] - g[1, 1, j], g[2, 1, i], g[2, 1, j], T[6, k], T[7, k], mb[k],
                xi[0, k], xi[1, k], lw, static, False, 1.0, True)
            if static:
                xi[0, k] = sx
                xi[1, k] = sy
            T[R_FX, k] = fx
            T[R_FY, k] = fy
            T[R_TI, k] = ti
            T[R_TJ, k] = tj
            T[R_FN, k] = abs(fn)


@jit
def _scatter_all(k0, k1, own, nj, T, frc, fn_sum, want_fn):
    """Forces of the entries ``k0 .. k1-1`` (whole owners' lists) onto the owners and their
    partners.

    One flat loop: an owner's entries are consecutive, and its own sums are written through
    at every entry as ``value before its first entry + partial sum``, which after its last
    entry is the value of summing first and adding once (no other entry touches an owner's
    own row while its entries run: partners come later in the order). No branch on the list
    lengths; owners without entries are skipped (their zero sums would change nothing).
    Wall partners get their share too (no branch on ``j < N``): the wall rows of ``frc`` and
    ``fn_sum`` are scratch, never read.
    """
    prev = U(0xFFFFFFFFFFFFFFFF)
    bx = 0.0
    by = 0.0
    bt = 0.0
    bn = 0.0
    sx = 0.0
    sy = 0.0
    st = 0.0
    sn = 0.0
    for k in range(U(k0), U(k1)):
        i = U(own[k])
        j = U(nj[k])
        first = i != prev
        prev = i
        bx = frc[0, i] if first else bx
        by = frc[1, i] if first else by
        bt = frc[2, i] if first else bt
        fx = T[R_FX, k]
        fy = T[R_FY, k]
        sx = (0.0 if first else sx) + fx
        sy = (0.0 if first else sy) + fy
        st = (0.0 if first else st) - T[R_TI, k]
        frc[0, j] -= fx
        frc[1, j] -= fy
        frc[2, j] -= T[R_TJ, k]
        frc[0, i] = bx + sx
        frc[1, i] = by + sy
        frc[2, i] = bt + st
        if want_fn:
            afn = T[R_FN, k]
            bn = fn_sum[i] if first else bn
            sn = (0.0 if first else sn) + afn
            fn_sum[j] += afn
            fn_sum[i] = bn + sn


@jit
def forces_dense(N, Nt, g, frc, rad, nstart, nj, xi, mb, fn_sum, par, sstart, T, own, want_fn,
                 radii_ready=False):
    """:func:`forces_fast` without compaction (same bits); returns the number of contacts.

    ``own``: the entries' owners (:func:`entry_owners`). With ``radii_ready``, rows 6-7 of
    ``T`` already hold the radii of the current list (left there by the last call: the list
    and ``T`` unchanged since).
    """
    if not radii_ready:
        _gather_radii(0, N, rad, nstart, nj, T)
    _gather_all(0, nstart[N], g, own, nj, T)
    nc = _pair_math_all(0, N, g, nstart, nj, T, xi, mb, par)
    for d in range(3):
        for i in range(Nt):
            frc[d, i] = 0.0
    if want_fn:
        for i in range(Nt):
            fn_sum[i] = 0.0
    ns = sstart.shape[0] - 1
    for phase in range(2):
        for s in range(phase, ns, 2):
            _scatter_all(nstart[sstart[s]], nstart[sstart[s + 1]], own, nj, T, frc, fn_sum,
                         want_fn)
    return nc


# --------------------------------------------------------------------------------------
# The force completion of the threaded sweep (thread_steps). The scatter of forces_dense
# writes stripe s's forces into stripes s and s + 1, even stripes first, then odd ones; here
# every disk's force is instead completed by the stripe it lies in, which takes ("pulls") the
# contributions of the stripe below at the point where the phase order put them: before its
# own owners' for an odd stripe, after them for an even one. Every force component is thus the
# same sequence of floating-point operations as in forces() and the bits are the same
# (tested), and a stripe writes only the forces of its own disks: a block of stripes is one
# thread's work with no write shared with another thread. The forces are summed in a per-disk
# scratch W (rows N + 8 t: a dummy row per thread t that takes the writes meant for another
# stripe, so the scatter has no branch) and copied to frc and fn_sum when a disk is complete.
#
#   tj (cap,)  : partner of entry k if it lies in the owner's stripe, else the dummy row
#   xk, xstart : entries whose partner lies in the next stripe, grouped by that stripe
#                (xk[xstart[a]:xstart[a+1]] are the entries pulled by stripe a, in order)


@jit
def stripe_links(N, nstart, nj, sstart, bounds, tj, xk, xstart):
    """Fill ``tj``, ``xk`` and ``xstart`` for the current list (stripes ``bounds[t] ..
    bounds[t+1]-1`` belong to thread ``t``)."""
    ns = sstart.shape[0] - 1
    c = 0
    xstart[0] = 0
    t = 0
    for a in range(ns):
        while a >= bounds[t + 1]:
            t += 1
        hi = sstart[a + 1]
        dummy = N + 8 * t
        for k in range(nstart[sstart[a]], nstart[hi]):
            j = nj[k]
            tj[k] = j if j < hi else dummy
        if a > 0:
            for k in range(nstart[sstart[a - 1]], nstart[sstart[a]]):
                j = nj[k]
                if j >= sstart[a] and j < N:
                    xk[c] = k
                    c += 1
        xstart[a + 1] = c


@jit
def _scatter_own(k0, k1, own, tj, T, W, want_fn):
    """Forces of the entries ``k0 .. k1-1`` (one stripe's) onto the owners and onto their
    partners in the same stripe (the others go to a dummy row); one flat loop, as
    :func:`_scatter_all`."""
    prev = U(0xFFFFFFFFFFFFFFFF)
    bx = 0.0
    by = 0.0
    bt = 0.0
    bn = 0.0
    sx = 0.0
    sy = 0.0
    st = 0.0
    sn = 0.0
    for k in range(U(k0), U(k1)):
        i = U(own[k])
        j = U(tj[k])
        first = i != prev
        prev = i
        bx = W[i, 0] if first else bx
        by = W[i, 1] if first else by
        bt = W[i, 2] if first else bt
        fx = T[R_FX, k]
        fy = T[R_FY, k]
        sx = (0.0 if first else sx) + fx
        sy = (0.0 if first else sy) + fy
        st = (0.0 if first else st) - T[R_TI, k]
        W[j, 0] -= fx
        W[j, 1] -= fy
        W[j, 2] -= T[R_TJ, k]
        W[i, 0] = bx + sx
        W[i, 1] = by + sy
        W[i, 2] = bt + st
        if want_fn:
            afn = T[R_FN, k]
            bn = W[i, 3] if first else bn
            sn = (0.0 if first else sn) + afn
            W[j, 3] += afn
            W[i, 3] = bn + sn


@jit
def _scatter_pull(c0, c1, xk, nj, T, W, want_fn):
    """Forces of the entries ``xk[c0:c1]`` (owners in the stripe below) onto their partners."""
    for c in range(U(c0), U(c1)):
        k = U(xk[c])
        j = U(nj[k])
        W[j, 0] -= T[R_FX, k]
        W[j, 1] -= T[R_FY, k]
        W[j, 2] -= T[R_TJ, k]
        if want_fn:
            W[j, 3] += T[R_FN, k]


@jit
def finish_stripe(a, frc, nstart, nj, own, T, W, tj, xk, xstart, fn_sum, sstart, want_fn):
    """Complete the forces (and with ``want_fn`` the ``|F_n|`` sums) of the disks of stripe
    ``a``, the pair arithmetic of its entries and of the stripe below done."""
    lo = sstart[a]
    hi = sstart[a + 1]
    for i in range(U(lo), U(hi)):
        W[i, 0] = 0.0
        W[i, 1] = 0.0
        W[i, 2] = 0.0
        W[i, 3] = 0.0
    if a % 2 == 1:  # the even stripe below came first in forces()
        _scatter_pull(xstart[a], xstart[a + 1], xk, nj, T, W, want_fn)
    _scatter_own(nstart[lo], nstart[hi], own, tj, T, W, want_fn)
    if a % 2 == 0:  # the odd stripe below came after
        _scatter_pull(xstart[a], xstart[a + 1], xk, nj, T, W, want_fn)
    for i in range(U(lo), U(hi)):
        frc[0, i] = W[i, 0]
        frc[1, i] = W[i, 1]
        frc[2, i] = W[i, 2]
    if want_fn:
        for i in range(U(lo), U(hi)):
            fn_sum[i] = W[i, 3]


@jit
def advance_range(lo, hi, g, frc, inv_m, inv_i, fn_sum, accum, ref, accumulate, half_dt2,
                  predict_next, thr2):
    """Corrector, accumulator and (with ``predict_next``) the next predictor of the disks
    ``lo .. hi-1``. The corrector and predictor are the serial one-pass kernel
    :func:`correct_predict` and the displacement test the serial count :func:`_moved`, run
    on the range through :func:`._shift.shifted` (the same bits, one definition). Returns
    the range's largest squared displacement from ``ref`` if a disk moved more than
    ``thr2`` (squared), else 0 (also without prediction)."""
    if not predict_next:
        _correct_range(lo, hi, g, frc, inv_m, inv_i, half_dt2)
    else:
        correct_predict(hi - lo, shifted(g, lo), shifted(frc, lo), shifted(inv_m, lo),
                        shifted(inv_i, lo), half_dt2)
    if accumulate:
        for i in range(U(lo), U(hi)):
            accum[i] += fn_sum[i]
    if not predict_next:
        return 0.0
    sref = shifted(ref, lo)
    cnt, _ = _moved(hi - lo, shifted(g, lo), sref, thr2, sref, np.inf)
    if cnt == 0:
        return 0.0
    return _displacement(hi - lo, shifted(g, lo), sref)


@jit
def _old_list(N, order, nstart, nj, xi):
    """What :func:`_carry_springs` needs of the list before a rebuild: each bulk disk's
    internal index by original index, and copies of ``nstart``, of the entries' partners and
    of their springs (the rebuild overwrites all three in place)."""
    m = nstart[N]
    inv = np.empty(N, dtype=np.int64)
    for i in range(N):
        inv[order[i]] = i
    onstart = nstart[:N + 1].copy()
    onj = nj[:m].copy()
    oxi = np.empty((2, m))
    for k in range(m):
        oxi[0, k] = xi[0, k]
        oxi[1, k] = xi[1, k]
    return inv, onstart, onj, oxi


@jit
def _carry_springs(N, order, nstart, nj, xi, inv, onstart, onj, oxi):
    """Give every entry of the new list the spring its pair had in the old one (else zero).

    The old list (:func:`_old_list`) is searched directly: entry ``(i, j)`` of the new list
    is the pair of the disks with old internal indices ``io = inv[order[i]]`` and ``jo``
    (``inv[order[j]]``, or ``j`` itself for a wall disk, whose index never changes), listed
    under the lower of the two; its spring is taken with the sign flipped where that owner
    is now the partner (a spring is oriented as owner relative to partner). A spring of two
    zeros is carried as ``(0.0, 0.0)``, as the lists of nonzero springs this replaces did
    (``-0.0`` components included, every spring is the same bits as through them)."""
    for i in range(N):
        io = inv[order[i]]
        for k in range(nstart[i], nstart[i + 1]):
            j = nj[k]
            jo = inv[order[j]] if j < N else j
            if io < jo:
                a = io
                b = jo
                sgn = 1.0
            else:
                a = jo
                b = io
                sgn = -1.0
            x0 = 0.0
            x1 = 0.0
            for p in range(onstart[a], onstart[a + 1]):
                if onj[p] == b:
                    y0 = oxi[0, p]
                    y1 = oxi[1, p]
                    if y0 != 0.0 or y1 != 0.0:
                        x0 = sgn * y0
                        x1 = sgn * y1
                    break
            xi[0, k] = x0
            xi[1, k] = x1


@jit
def _sort_by_cell(N, g, rad, inv_m, inv_i, order, accum, cs):
    """Counting-sort the bulk disks by cell (row-major, rows alternating in direction).

    Returns the cell geometry (x0, y0, cs, ncx, ncy) and the cell start table of the sorted
    disks.
    """
    xmin = np.inf
    xmax = -np.inf
    ymin = np.inf
    ymax = -np.inf
    for i in range(N):
        x = g[0, 0, i]
        y = g[1, 0, i]
        if x < xmin:
            xmin = x
        if x > xmax:
            xmax = x
        if y < ymin:
            ymin = y
        if y > ymax:
            ymax = y
    # keep the grid O(N) even if disks fly apart (open box)
    area = (xmax - xmin + cs) * (ymax - ymin + cs)
    maxcells = 4 * N + 16
    if area / (cs * cs) > maxcells:
        cs = math.sqrt(area / maxcells) * 1.0001
    ncx = int((xmax - xmin) / cs) + 1
    ncy = int((ymax - ymin) / cs) + 1
    ncell = ncx * ncy
    cell = np.empty(N, dtype=np.int64)
    cstart = np.zeros(ncell + 1, dtype=np.int64)
    for i in range(N):
        cx = int((g[0, 0, i] - xmin) / cs)
        cy = int((g[1, 0, i] - ymin) / cs)
        if cx >= ncx:
            cx = ncx - 1
        if cy >= ncy:
            cy = ncy - 1
        if cy % 2 == 1:
            cx = ncx - 1 - cx  # serpentine order: neighbouring rows stay close in memory
        c = cy * ncx + cx
        cell[i] = c
        cstart[c + 1] += 1
    for c in range(ncell):
        cstart[c + 1] += cstart[c]
    perm = np.empty(N, dtype=np.int64)  # perm[new] = old
    fill = cstart[:ncell].copy()
    for i in range(N):
        c = cell[i]
        perm[fill[c]] = i
        fill[c] += 1
    tmp = np.empty(N)
    for d in range(3):
        for q in range(5):
            for i in range(N):
                tmp[i] = g[d, q, perm[i]]
            for i in range(N):
                g[d, q, i] = tmp[i]
    for arr in (rad, inv_m, inv_i, accum):
        for i in range(N):
            tmp[i] = arr[perm[i]]
        for i in range(N):
            arr[i] = tmp[i]
    itmp = np.empty(N, dtype=np.int64)
    for i in range(N):
        itmp[i] = order[perm[i]]
    for i in range(N):
        order[i] = itmp[i]
    return xmin, ymin, cs, ncx, ncy, cstart


@jit
def _stripes(ncx, ncy, cstart):
    """Internal-index bounds of the stripes (one row of cells each)."""
    sstart = np.empty(ncy + 1, dtype=np.int64)
    for r in range(ncy + 1):
        sstart[r] = cstart[r * ncx]
    return sstart


@jit
def _list_rows(i0, p, N, g, rad, skin, xmin, ymin, cs, ncx, ncy, cstart, lines, wlo, woff,
               nstart, nj, par):
    """The list entries of the disks ``i0 ..`` (:func:`_build_list`), written from entry
    ``p`` on while ``nj`` has room. Returns ``(N, entries)`` when done, else the disk whose
    entries did not fit and its first entry (``nj`` unchanged: the caller grows it)."""
    cap = nj.shape[0]
    for i in range(i0, N):
        nstart[i] = p
        x = g[0, 0, i]
        y = g[1, 0, i]
        ri = rad[i]
        cx = int((x - xmin) / cs)
        cy = int((y - ymin) / cs)
        if cx >= ncx:
            cx = ncx - 1
        if cy >= ncy:
            cy = ncy - 1
        for cyy in range(cy, min(cy + 2, ncy)):  # rows below hold only j < i
            for cxx in range(max(cx - 1, 0), min(cx + 2, ncx)):
                sx = cxx if cyy % 2 == 0 else ncx - 1 - cxx
                c = cyy * ncx + sx
                for j in range(max(cstart[c], i + 1), cstart[c + 1]):
                    dx = x - g[0, 0, j]
                    dy = y - g[1, 0, j]
                    rc = ri + rad[j] + skin
                    if dx * dx + dy * dy < rc * rc:
                        if p == cap:
                            return i, nstart[i]
                        nj[p] = j
                        p += 1
        if woff[4] > 0:
            rc = ri + 0.5 + skin
            for w in range(4):
                if w < 2:
                    dn = x - lines[w]
                    al = y
                else:
                    dn = y - lines[w]
                    al = x
                if abs(dn) >= rc:
                    continue
                nk = woff[w + 1] - woff[w]
                if par[P_ROWS] == ROWS_AFFINE:
                    # disks within rc along the row: |c + (k - m) s - al| < rc
                    half = 0.5 * (nk - 1)
                    sc = _row_scale(w, lines, par)
                    u = (al - wlo[w] - half) / sc + half
                    k0 = int(math.ceil(u - rc / sc))
                    k1 = int(math.floor(u + rc / sc))
                else:
                    k0 = int(math.ceil(al - rc - wlo[w]))
                    k1 = int(math.floor(al + rc - wlo[w]))
                if k0 < 0:
                    k0 = 0
                if k1 > nk - 1:
                    k1 = nk - 1
                for kk in range(k0, k1 + 1):
                    j = N + woff[w] + kk
                    dx = x - g[0, 0, j]
                    dy = y - g[1, 0, j]
                    if dx * dx + dy * dy < rc * rc:
                        if p == cap:
                            return i, nstart[i]
                        nj[p] = j
                        p += 1
    nstart[N] = p
    return N, p


@jit
def _build_list(N, g, rad, skin, xmin, ymin, cs, ncx, ncy, cstart,
                lines, wlo, woff, nstart, nj, par):
    """Half neighbour list of the cell-sorted bulk disks (plus wall disks); may grow ``nj``
    (doubling it whenever an entry does not fit, so the same capacity as ever). The rows
    are filled by :func:`_list_rows`, which never reassigns ``nj``: with the growth inside
    its loops the build took 5-6 times as long (330 against 58 µs at N = 2000)."""
    i = 0
    p = 0
    while True:
        i, p = _list_rows(i, p, N, g, rad, skin, xmin, ymin, cs, ncx, ncy, cstart, lines,
                          wlo, woff, nstart, nj, par)
        if i == N:
            return nj
        new = np.empty(2 * nj.shape[0], dtype=np.int64)
        new[:p] = nj[:p]
        nj = new


@jit
def rebuild(N, g, rad, inv_m, inv_i, order, accum, nstart, nj, xi, mb, rec, ref, par,
            lines, wlo, woff, rmax, kt_on):
    """Re-sort the bulk disks by cell, rebuild the neighbour list, carry the springs over.

    Returns the (possibly reallocated) per-entry arrays ``nj, xi, mb, rec`` and the stripe
    bounds ``sstart``.
    """
    skin = par[P_SKIN]
    if kt_on:
        inv, onstart, onj, oxi = _old_list(N, order, nstart, nj, xi)
    else:
        inv = np.empty(0, dtype=np.int64)
        onstart = np.zeros(1, dtype=np.int64)
        onj = np.empty(0, dtype=np.int64)
        oxi = np.empty((2, 0))
    cs = max(2.0 * rmax, rmax + 0.5) + skin
    xmin, ymin, cs, ncx, ncy, cstart = _sort_by_cell(N, g, rad, inv_m, inv_i, order, accum, cs)
    nj = _build_list(N, g, rad, skin, xmin, ymin, cs, ncx, ncy, cstart, lines, wlo, woff,
                     nstart, nj, par)
    cap = nj.shape[0]
    if xi.shape[1] != cap:
        xi = np.zeros((2, cap))
        rec = np.zeros((3, cap))
        mb = np.zeros(cap)
    for i in range(N):
        for k in range(nstart[i], nstart[i + 1]):
            mb[k] = 1.0 / (inv_m[i] + inv_m[nj[k]])
    if kt_on:
        _carry_springs(N, order, nstart, nj, xi, inv, onstart, onj, oxi)
    else:
        for k in range(nstart[N]):
            xi[0, k] = 0.0
            xi[1, k] = 0.0
    for k in range(nstart[N]):
        rec[0, k] = 0.0
        rec[1, k] = 0.0
        rec[2, k] = 0.0
    for i in range(N):
        ref[0, i] = g[0, 0, i]
        ref[1, i] = g[1, 0, i]
    return nj, xi, mb, rec, _stripes(ncx, ncy, cstart)


@jit
def run_steps(nsteps, step0, accumulate, N, g, frc, rad, inv_m, inv_i, order, accum,
              fn_sum, nstart, nj, xi, mb, rec, ref, tref, sstart, par, wall0, wlo, woff, rmax,
              predicted=False, dmax2_in=0.0, record=True):
    """Advance ``nsteps`` Gear steps. Records contacts at the last step (with ``record``).

    ``tref[0]`` is the time of the last rebuild (for the wall displacement). With
    ``predicted``, the bulk disks already carry the predictor of the first step, and
    ``dmax2_in`` is their largest squared displacement from ``ref``. Without ``record``
    (steps in the middle of a threaded run, in a dense packing) the last step is computed
    like the others, starting with the dense variant, and ``rec`` is left as it was (the
    results are the same bits either way). Returns ``(nj, xi, mb, rec, sstart,
    n_rebuilds)``.
    """
    Nt = g.shape[2]
    dt = par[P_DT]
    vc = par[P_VC]
    half_dt2 = 0.5 * dt * dt
    half_skin = 0.5 * par[P_SKIN]
    kt_on = par[P_KT] > 0.0
    has_walls = woff[4] > 0
    vfac = par[P_WALL_VFAC]  # no wall disk moves faster than vfac * vc
    nreb = 0
    T = np.empty((NSCRATCH, nj.shape[0]))
    idx = np.empty(nj.shape[0], dtype=np.int64)
    pidx = np.empty(nj.shape[0], dtype=np.int64)  # (the contacts before, _reset_springs)
    oc = np.empty(nj.shape[0], dtype=np.int64)
    own = np.empty(nj.shape[0], dtype=np.int64)
    rsum = np.empty(nj.shape[0])
    cs = np.empty(sstart.shape[0], dtype=np.int64)
    owners_ready = False  # own and rsum hold the owners and radii sums of the current list
    nc = 0 if record else nstart[N]  # (the contacts of the last step: variant choice)
    radii_ready = False  # rows 6-7 of T hold the radii of the current list
    # near entries of the compacting variant (_gather_refresh): valid while no disk has moved
    # 0.49 delta since their refresh (two disks then close a gap by under delta)
    delta = NEAR_FRACTION * par[P_SKIN]
    near = np.empty(nj.shape[0], dtype=np.int64)
    nown = np.empty(nj.shape[0], dtype=np.int64)  # (near entries' owners, ... : _near_rows)
    nnj = np.empty(nj.shape[0], dtype=np.int64)
    nrs = np.empty(nj.shape[0])
    nref = np.zeros((2, N))
    near_ok = False
    mn = 0
    tnear = 0.0
    # a disk may have moved more than half the skin only if it moved more than this squared
    # distance (sqrt is correctly rounded: the exact test below then decides as before)
    thr2 = half_skin * half_skin * (1.0 - 1e-9)
    nthr2 = (0.49 * delta) ** 2
    ahead = False  # the bulk disks carry this step's predictor (correct_predict)
    for s in range(nsteps):
        t = (step0 + s + 1) * dt
        compact = not 5 * nc > 3 * nstart[N]  # (the variant, chosen below)
        if has_walls:
            set_walls(N, g, wall0, wlo, woff, vc, dt, t, par)
        wall_moved = vfac * vc * (t - tref[0]) if has_walls else 0.0
        if s == 0 and predicted:
            dmax = max(math.sqrt(dmax2_in), wall_moved)
        else:
            if not ahead:
                _predict_only(N, g)
            dmax = wall_moved
            if wall_moved <= half_skin:
                cnt, cntn = _moved(N, g, ref, thr2, nref, nthr2)
                if cntn > 0:
                    near_ok = False
                if cnt > 0:  # rare: the exact largest displacement, as the rebuild test was
                    dmax = max(math.sqrt(_displacement(N, g, ref)), wall_moved)
        if dmax > half_skin:
            lines = wall_lines(wall0, vc, t)
            nj, xi, mb, rec, sstart = rebuild(N, g, rad, inv_m, inv_i, order, accum, nstart,
                                              nj, xi, mb, rec, ref, par, lines, wlo, woff,
                                              rmax, kt_on)
            tref[0] = t
            nreb += 1
            radii_ready = False
            owners_ready = False
            near_ok = False
            compact = not 5 * nc > 3 * nstart[N]
            if cs.shape[0] < sstart.shape[0]:
                cs = np.empty(sstart.shape[0], dtype=np.int64)
        last = s == nsteps - 1
        if T.shape[1] != nj.shape[0]:
            T = np.empty((NSCRATCH, nj.shape[0]))
            idx = np.empty(nj.shape[0], dtype=np.int64)
            pidx = np.empty(nj.shape[0], dtype=np.int64)
            oc = np.empty(nj.shape[0], dtype=np.int64)
            own = np.empty(nj.shape[0], dtype=np.int64)
            rsum = np.empty(nj.shape[0])
            near = np.empty(nj.shape[0], dtype=np.int64)
            nown = np.empty(nj.shape[0], dtype=np.int64)
            nnj = np.empty(nj.shape[0], dtype=np.int64)
            nrs = np.empty(nj.shape[0])
            radii_ready = False
            near_ok = False
        if last and record:  # the scalar kernel records the contacts
            forces(N, Nt, g, frc, rad, inv_m, nstart, nj, xi, mb, rec, fn_sum, par, sstart,
                   1.0, True, True)
        else:
            # both variants give the same bits: choose by the contact fraction of the last
            # step (with its near entries the compacting one is the faster up to about 0.6
            # of the entries in contact: docs/benchmarks.md)
            if not owners_ready:
                entry_owners(N, nstart, nj, rad, own, rsum)
                owners_ready = True
            if not compact:
                nc = forces_dense(N, Nt, g, frc, rad, nstart, nj, xi, mb, fn_sum, par, sstart,
                                  T, own, accumulate, radii_ready)
                radii_ready = True
                near_ok = False  # (no displacement from nref is tracked in dense steps)
            else:
                if near_ok and has_walls and vfac * vc * (t - tnear) >= 0.49 * delta:
                    near_ok = False
                if near_ok and kt_on:
                    # the last step was a compacting one on this list (near_ok), so idx holds
                    # its nc contacts: the only entries whose springs can be nonzero
                    idx, pidx = pidx, idx
                    npc = nc
                    nc = _gather_near_rows(mn, near, nown, nnj, nrs, g, rad, xi, mb, T, idx,
                                           oc)
                    _reset_springs(npc, pidx, xi)
                elif near_ok:
                    nc = _gather_near_rows(mn, near, nown, nnj, nrs, g, rad, xi, mb, T, idx,
                                           oc)
                else:
                    nc, mn = _gather_refresh(nstart[N], g, rad, nj, xi, mb, own, rsum, T,
                                             idx, oc, near, delta, kt_on)
                    _near_rows(mn, near, own, nj, rsum, nown, nnj, nrs)
                    for i in range(N):
                        nref[0, i] = g[0, 0, i]
                        nref[1, i] = g[1, 0, i]
                    tnear = t
                    near_ok = True
                _compact_finish(nc, N, Nt, nj, xi, frc, fn_sum, par, sstart, T, idx, oc, cs,
                                accumulate)
                radii_ready = False  # the compacted rows overwrote them
        if last:
            correct(N, g, frc, inv_m, inv_i, half_dt2)
        else:  # (nothing reads the bulk disks' Gear values between the two)
            correct_predict(N, g, frc, inv_m, inv_i, half_dt2)
        ahead = not last
        if accumulate:
            for i in range(N):
                accum[i] += fn_sum[i]
    return nj, xi, mb, rec, sstart, nreb


@jit
def thread_steps(t, nthreads, nsteps, step0, accumulate, N, g, frc, rad, inv_m, inv_i, accum,
                 fn_sum, nstart, nj, xi, mb, ref, tref, sstart, par, wall0, wlo, woff, T, W,
                 own, tj, xk, xstart, bounds, sync, d2, busy):
    """Thread ``t``'s share of up to ``nsteps`` steps of the dense sweep, run by ``nthreads``
    Python threads at once (each calls this with its own ``t``) on the same arrays.

    Thread ``t`` owns the stripes ``bounds[t] .. bounds[t+1]-1`` and their disks. A step is
    (1) the pair arithmetic of the own stripes' entries (it reads the predicted positions of
    the own disks, of the stripe above, another thread's, and of the wall disks), then the
    flag ``sync[8 (t+1)]`` set to the steps done so far; (2) :func:`finish_stripe` of the own
    stripes but the lowest, which pulls the pair results of the stripe below, another
    thread's: that one after waiting for the thread below's flag, which also tells that it
    has read the positions the next predictor overwrites; the corrector and next predictor
    of the own disks (:func:`advance_range`); thread 0 also places the wall disks for the
    next step once every thread's flag says that it has read them. (3) One barrier, after
    which every thread has the next step's positions and every displacement. So one barrier
    per step (and a flag that is usually set before it is waited for), not two. Every value
    is computed as by :func:`run_steps`, so the bits are the same for any number of threads.
    The neighbour list is not rebuilt here: when a rebuild is due, every thread returns with
    the disks predicted for the next step and in ``d2[8 (2 t + s % 2)]`` (``s`` the steps
    returned, two slots so that a thread ahead never overwrites a value another still
    reads) its largest squared displacement where that exceeds the test's bound
    (:func:`advance_range`; else 0: the walls moved too far). ``stripe_links`` must have
    been called with ``bounds``; ``sync`` is an int64 zero of ``8 (nthreads + 1)`` entries,
    ``d2`` of ``16 nthreads``. ``busy[8 t]`` receives the cycles (:func:`._barrier.cycles`)
    the thread spent on its own work, its waits not counted: the engine shares the stripes
    by them (:func:`.engine._share_stripes`); they do not change any result.

    Returns the number of steps completed (the same in every thread).
    """
    c_start = cycles()
    waited = 0
    dt = par[P_DT]
    vc = par[P_VC]
    half_dt2 = 0.5 * dt * dt
    half_skin = 0.5 * par[P_SKIN]
    thr2 = half_skin * half_skin * (1.0 - 1e-9)  # (as run_steps: a count, then the exact max)
    has_walls = woff[4] > 0
    vfac = par[P_WALL_VFAC]
    a0 = bounds[t]
    a1 = bounds[t + 1]
    lo = sstart[a0]
    hi = sstart[a1]
    nb = 1
    _gather_radii(lo, hi, rad, nstart, nj, T)  # the list is fixed during the call
    d2[16 * t] = _predict_range(lo, hi, g, ref)
    if t == 0 and has_walls:
        set_walls(N, g, wall0, wlo, woff, vc, dt, (step0 + 1) * dt, par)
    c0 = cycles()
    barrier(sync, nthreads * nb)
    waited += cycles() - c0
    for s in range(nsteps):
        tnow = (step0 + s + 1) * dt
        slot = 8 * (s % 2)
        dmax2 = 0.0
        for u in range(nthreads):
            dmax2 = max(dmax2, d2[16 * u + slot])
        dmax = math.sqrt(dmax2)
        if has_walls:
            dmax = max(dmax, vfac * vc * (tnow - tref[0]))
        if dmax > half_skin:
            busy[8 * t] = cycles() - c_start - waited
            return s
        _gather_all(nstart[lo], nstart[hi], g, own, nj, T)
        _pair_math_all(lo, hi, g, nstart, nj, T, xi, mb, par)
        publish(sync, 8 * (t + 1), s + 1)
        more = s < nsteps - 1
        for a in range(a0 + 1, a1):
            finish_stripe(a, frc, nstart, nj, own, T, W, tj, xk, xstart, fn_sum, sstart,
                          accumulate)
        if t > 0:
            c0 = cycles()
            wait_for(sync, 8 * t, s + 1)
            waited += cycles() - c0
        finish_stripe(a0, frc, nstart, nj, own, T, W, tj, xk, xstart, fn_sum, sstart,
                      accumulate)
        dd = advance_range(lo, hi, g, frc, inv_m, inv_i, fn_sum, accum, ref, accumulate,
                           half_dt2, more, thr2)
        d2[16 * t + 8 - slot] = dd
        if not more:
            break
        c0 = cycles()
        if t == 0 and has_walls:
            for u in range(1, nthreads):
                wait_for(sync, 8 * (u + 1), s + 1)
            c1 = cycles()
            set_walls(N, g, wall0, wlo, woff, vc, dt, (step0 + s + 2) * dt, par)
            c0 += cycles() - c1  # (placing the walls is work, not waiting)
        nb += 1
        barrier(sync, nthreads * nb)
        waited += cycles() - c0
    busy[8 * t] = cycles() - c_start - waited
    return nsteps
