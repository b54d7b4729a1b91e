"""The disks' outlines as seen off-axis: two faces and one parallax field over the photo.

A camera that does not look straight along the disks' axes sees each disk's front and back
faces as two circles of the same radius, shifted against each other by the parallax of the
disk's thickness; the outline is the union of the two, and the side wall shows as a crescent
between them. The shift varies smoothly over the photo (a tilt of the camera gives a constant
shift, the perspective of a close camera one that grows linearly from the point it looks
at), so it is modelled as one affine field ``p(row, col) = A · (1, row', col')`` of the
photo's normalised coordinates, fitted jointly with every disk's centre from all the disks'
rim points (:func:`fit_parallax`). Each disk's outline, centred on its mid-plane centre ``m``
with the faces at ``m ± p/2``, is the union of the circles of radius ``R`` about them; a rim
point's residual is its signed distance to that union (the smaller of its distances to the
two circles). The radius of each disk is the given one plus one bias common to the photo
and a per-disk change held to the given radius by a weak prior, so that a disk seen on an
arc only keeps about the given radius while one seen all round fixes its own.

The loads' fringes are those of the stress seen through the whole thickness: the pattern of
the mid-plane, smeared along the parallax. ``face="mid"`` returns the mid-plane centres;
``"front"`` and ``"back"`` the centres ``m ± p/2`` (which face is which is not told by the
outline: ``front`` is the one displaced along ``+p``, the sign of ``p`` being fixed so that
it points away from the middle of the disks (the field's origin) on average, as the front
face of a disk off the optical axis does under perspective). No parallax, a constant one
and the affine field are fitted in turn and the richer kept only where it lowers the cost
enough (:data:`PENALTY`); where none is kept,
:func:`forcetopo.photo.solve.edge_centres.edge_centres` returns its one-circle fit unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["ParallaxFit", "fit_parallax", "PARALLAX_MAX", "RADIUS_PRIOR_PX", "PENALTY"]

#: Largest parallax shift at any disk accepted from the fit, as a fraction of its radius
#: (beyond it the fit is taken to have locked on something other than the faces, and no
#: parallax is used).
PARALLAX_MAX = 0.3
#: Prior sd [pixels] of a disk's radius change from the given radius plus the common bias.
RADIUS_PRIOR_PX = 0.7
#: Cost decrease, in robust variances of the rim points' residuals, that each term of the
#: parallax field must bring to be kept (:func:`fit_parallax`'s choice among no parallax, a
#: constant one and an affine field).
PENALTY = 40.0
#: Robust scale [pixels] of the rim points' residuals (Huber weights).
_HUBER = 0.6


@dataclass(frozen=True)
class ParallaxFit:
    """The joint fit of the disks' mid-plane centres and the photo's parallax field.

    Attributes
    ----------
    centers : (N, 2) ndarray
        Mid-plane centres ``(row, col)`` [pixels] (the given ones where a disk had too few
        rim points).
    shift : (N, 2) ndarray
        The parallax ``p`` at each disk ``(row, col)`` [pixels]: the front face's centre
        minus the back face's.
    radii : (N,) ndarray
        The faces' radii [pixels].
    coef : (2, 3) ndarray
        The field ``p = coef · (1, (row - row0) / scale, (col - col0) / scale)`` [pixels].
    origin : (3,) ndarray
        ``(row0, col0, scale)`` [pixels] of the normalised coordinates.
    used : (N,) bool ndarray
        Disks whose rim points entered the fit.
    rms : float
        Rms residual of the kept rim points [pixels].
    """

    centers: np.ndarray
    shift: np.ndarray
    radii: np.ndarray
    coef: np.ndarray
    origin: np.ndarray
    used: np.ndarray
    rms: float

    def face_centres(self, face: str = "mid") -> np.ndarray:
        """The centres of the disks' ``"mid"`` plane, ``"front"`` or ``"back"`` face [pixels]."""
        from ...errors import InputError

        if face not in ("mid", "front", "back"):
            raise InputError(f"face= must be 'mid', 'front' or 'back', got {face!r}")
        s = {"mid": 0.0, "front": 0.5, "back": -0.5}[face]
        return self.centers + s * self.shift

    def as_dict(self) -> dict:
        """A JSON-ready summary: the shift's median and largest size [pixels], its mean
        direction [deg, from the +col axis toward +row], the field's coefficients."""
        size = np.hypot(*self.shift[self.used].T) if self.used.any() else np.zeros(1)
        mean = self.shift[self.used].mean(axis=0) if self.used.any() else np.zeros(2)
        return {"shift_px_median": float(np.median(size)), "shift_px_max": float(size.max()),
                "direction_deg": float(np.degrees(math.atan2(mean[0], mean[1]))),
                "coef": self.coef.round(4).tolist(), "rms_px": float(self.rms),
                "disks": int(self.used.sum())}


def _design(centers, origin):
    """``(N, 3)`` rows ``(1, row', col')`` of the normalised coordinates."""
    r0, c0, s = origin
    return np.column_stack([np.ones(len(centers)), (centers[:, 0] - r0) / s,
                            (centers[:, 1] - c0) / s])


def _harmonic_start(rims, centers, radii, phi):
    """A first parallax field from each disk's rim: the outline is elongated along ``p`` by
    about ``|p|/2`` (the second harmonic of its distance from the centre), which gives ``p``
    up to its sign; signs aligned to the mean direction, then the affine field fitted."""
    est, rows = [], []
    for k, (pr, pc) in enumerate(rims):
        if pr.size < 20:
            continue
        d = np.hypot(pr - centers[k, 0], pc - centers[k, 1])
        th = np.arctan2(pr - centers[k, 0], pc - centers[k, 1])
        # d ≈ a0 + a1 cos + b1 sin + a2 cos 2θ + b2 sin 2θ (the first harmonic: the centre)
        D = np.column_stack([np.ones_like(th), np.cos(th), np.sin(th), np.cos(2 * th),
                             np.sin(2 * th)])
        coef, *_ = np.linalg.lstsq(D, d, rcond=None)
        amp = math.hypot(coef[3], coef[4])
        ang = 0.5 * math.atan2(coef[4], coef[3])
        # |u·p|/2 = (|p|/2)|cos(θ-φ)|: its second harmonic (2/3π)|p| cos 2(θ-φ)
        size = amp * 3 * math.pi / 2
        est.append([size * math.sin(ang), size * math.cos(ang)])
        rows.append(k)
    if len(rows) < 3:
        return np.zeros((2, 3))
    est = np.array(est)
    # align the signs (an axis, not a vector) with the doubled-angle mean's axis
    z = np.sum((est[:, 1] + 1j * est[:, 0]) ** 2)
    axis = np.exp(0.5j * np.angle(z))
    ax = np.array([axis.imag, axis.real])
    est *= np.where(est @ ax >= 0, 1.0, -1.0)[:, None]
    sol, *_ = np.linalg.lstsq(phi[rows], est, rcond=None)
    return sol.T


def _evaluate(qr, qc, kk, m, h, R, dr):
    """Residuals (signed distance to the union of the two faces' circles), the chosen face's
    sign and outward normal per point, the Huber cost (with the radius prior) and the rms."""
    res_s, nrm_s = [], []
    for s in (1.0, -1.0):
        vr, vc = qr - (m[kk, 0] + s * h[kk, 0]), qc - (m[kk, 1] + s * h[kk, 1])
        dist = np.maximum(np.hypot(vr, vc), 1e-9)
        res_s.append(dist - R[kk])
        nrm_s.append((vr / dist, vc / dist))
    pick = res_s[0] <= res_s[1]
    res = np.where(pick, res_s[0], res_s[1])
    sgn = np.where(pick, 1.0, -1.0)
    nr = np.where(pick, nrm_s[0][0], nrm_s[1][0])
    nc = np.where(pick, nrm_s[0][1], nrm_s[1][1])
    a = np.abs(res)
    cost = float(np.sum(np.where(a <= _HUBER, 0.5 * res * res, _HUBER * (a - 0.5 * _HUBER))))
    cost += 0.5 * float(np.sum((dr / RADIUS_PRIOR_PX) ** 2))
    core = a <= 3 * _HUBER
    rms = float(np.sqrt(np.mean(res[core] ** 2))) if core.any() else math.nan
    return res, sgn, nr, nc, cost, rms


def _normal_equations(w, res, nr, nc, sgn, kk, phi, n, free):
    """``JᵀWJ`` and ``JᵀW res`` of the union-of-two-circles residuals, accumulated per point
    without forming ``J`` (each point touches its disk's three columns, the common radius
    bias and the field's six): ``(A, g)`` of size ``free``."""
    glob = free - 3 * n                        # the bias and (unless held) the field's six
    jd = np.stack([-nr, -nc, -np.ones_like(nr)])                   # (3, P) its disk's
    jg = [-np.ones_like(nr)]
    if glob > 1:
        for na in (nr, nc):
            for b in range(3):
                jg.append(-sgn * na * 0.5 * phi[kk, b])
    jg = np.stack(jg)                                              # (glob, P)
    A = np.zeros((free, free))
    g = np.zeros(free)
    for a in range(3):
        idx = 3 * np.arange(n) + a
        g[idx] = np.bincount(kk, w * jd[a] * res, minlength=n)
        for b in range(3):
            A[idx, 3 * np.arange(n) + b] = np.bincount(kk, w * jd[a] * jd[b], minlength=n)
        for b in range(glob):
            v = np.bincount(kk, w * jd[a] * jg[b], minlength=n)
            A[idx, 3 * n + b] = v
            A[3 * n + b, idx] = v
    wg = jg * w
    A[3 * n:, 3 * n:] = wg @ jg.T
    g[3 * n:] = wg @ res
    return A, g


def _block_solve(A, b, n):
    """``A⁻¹ b`` for normal equations whose first ``3 n`` unknowns form 3×3 blocks per disk
    (coupled only through the last few, common ones): the disks' blocks eliminated (a Schur
    complement), so that the cost grows with the disks, not their cube."""
    m = 3 * n
    D = np.empty((n, 3, 3))
    for a in range(3):
        for c in range(3):
            D[:, a, c] = A[3 * np.arange(n) + a, 3 * np.arange(n) + c]
    Dinv = np.linalg.inv(D)
    B = A[:m, m:].reshape(n, 3, -1)                         # (n, 3, k)
    DB = Dinv @ B                                           # (n, 3, k)
    bd = b[:m].reshape(n, 3, 1)
    Db = (Dinv @ bd)[..., 0]                                # (n, 3)
    S = A[m:, m:] - np.einsum("nak,nal->kl", B, DB)
    rhs = b[m:] - np.einsum("nak,na->k", B, Db)
    xg = np.linalg.solve(S, rhs)
    xd = Db - np.einsum("nak,k->na", DB, xg)
    return np.concatenate([xd.ravel(), xg])


def _solve(rims, centers, radii, phi, coef0, iters, fix_parallax=False, terms=3):
    """Levenberg–Marquardt with Huber weights on the union-of-two-circles residuals: returns
    ``(centres, dr, bias, coef, rms, cost)``."""
    n = len(rims)
    kk = np.concatenate([np.full(pr.size, k) for k, (pr, _) in enumerate(rims)])
    qr = np.concatenate([pr for pr, _ in rims])
    qc = np.concatenate([pc for _, pc in rims])
    x = np.concatenate([np.column_stack([centers, np.zeros(n)]).ravel(), [0.0],
                        coef0.ravel()])
    free = x.size if not fix_parallax else 3 * n + 1
    # the field's terms fitted: 1 (a constant shift) or 3 (affine); the others held
    cols = np.array([3 * n + 1 + 3 * a + b for a in range(2) for b in range(3)
                     if b < terms], int) if not fix_parallax else np.zeros(0, int)
    fit_idx = np.concatenate([np.arange(3 * n + 1), cols])

    def unpack(v):
        m = v[:3 * n].reshape(n, 3)
        return m[:, :2], m[:, 2], v[3 * n], v[3 * n + 1:].reshape(2, 3)

    def state(v):
        m, dr, bias, coef = unpack(v)
        return _evaluate(qr, qc, kk, m, 0.5 * (phi @ coef.T), radii + bias + dr, dr)

    cur = state(x)
    lam = 1e-3
    for _ in range(iters):
        res, sgn, nr, nc, cost, _ = cur
        a = np.abs(res)
        w = np.where(a <= _HUBER, 1.0, _HUBER / np.maximum(a, 1e-12))
        A, g = _normal_equations(w, res, nr, nc, sgn, kk, phi, n, free)
        dr = x[2:3 * n:3]
        A[3 * np.arange(n) + 2, 3 * np.arange(n) + 2] += 1.0 / RADIUS_PRIOR_PX ** 2
        g[3 * np.arange(n) + 2] += dr / RADIUS_PRIOR_PX ** 2
        sel = fit_idx if not fix_parallax else np.arange(free)
        A, g = A[np.ix_(sel, sel)], g[sel]
        diag = np.diag(A).copy() + 1e-9
        done = False
        for _try in range(8):
            step = _block_solve(A + lam * np.diag(diag), -g, n)
            trial = x.copy()
            trial[sel] += step
            got = state(trial)
            if got[4] < cost:
                x, cur = trial, got
                lam = max(lam / 3, 1e-7)
                done = float(np.max(np.abs(step))) < 1e-4
                break
            lam *= 4
        else:
            break
        if done:
            break
    m, dr, bias, coef = unpack(x)
    return m.copy(), dr.copy(), float(bias), coef.copy(), cur[5], cur[4]


def fit_parallax(rims: Sequence[tuple[np.ndarray, np.ndarray]], centers: np.ndarray,
                 radii: np.ndarray, *, iters: int = 30,
                 origin: tuple[float, float, float] | None = None) -> ParallaxFit:
    """Every disk's mid-plane centre and the photo's parallax field, fitted jointly to the
    disks' rim points.

    Parameters
    ----------
    rims : sequence of (rows, cols)
        Each disk's rim points [pixels] (as :func:`forcetopo.photo.solve.edge_centres`
        finds them: where the rim meets the background, away from walls and neighbours);
        a disk with fewer than 20 points keeps its given centre.
    centers : (N, 2) ndarray
        Given ``(row, col)`` [pixels]: the start, and the points where the field is evaluated.
    radii : (N,) ndarray
        Given radii [pixels].
    iters : int
        Levenberg–Marquardt iterations at most, of each of the fits tried.
    origin : (row0, col0, scale), optional
        The field's normalised coordinates [pixels]; default the middle of the disks'
        bounding box and half its larger side (at least 1).

    Returns
    -------
    ParallaxFit
        With fewer than three disks of rim points, the parallax is zero and the centres the
        given ones.

    Raises
    ------
    InputError
        If ``rims``, ``centers`` and ``radii`` are not of one length.
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    n = radii.size
    if centers.shape[0] != n or len(rims) != n:
        from ...errors import InputError

        raise InputError(f"fit_parallax needs one rim and one centre per radius, got "
                         f"{len(rims)} rims, {centers.shape[0]} centres and {n} radii")
    if origin is None:
        lo, hi = (centers.min(axis=0), centers.max(axis=0)) if n else (np.zeros(2),) * 2
        mid = 0.5 * (lo + hi)
        origin = (mid[0], mid[1], max(0.5 * float(np.max(hi - lo)), 1.0))
    origin = np.asarray(origin, dtype=float)
    phi = _design(centers, origin) if n else np.zeros((0, 3))
    used = np.array([np.asarray(r[0]).size >= 20 for r in rims], bool) if n else \
        np.zeros(0, bool)
    if used.sum() < 3:
        return ParallaxFit(centers.copy(), np.zeros((n, 2)), radii.copy(), np.zeros((2, 3)),
                           origin, used, math.nan)
    sub = np.flatnonzero(used)
    rs = [(np.asarray(rims[k][0], float), np.asarray(rims[k][1], float)) for k in sub]
    best = None
    h0 = _harmonic_start(rs, centers[sub], radii[sub], phi[sub])
    for c0 in (h0, 0.5 * h0, np.zeros((2, 3))):
        got = _solve(rs, centers[sub], radii[sub], phi[sub], c0, iters)
        if best is None or got[5] < best[5]:
            best = got
    # the points of a fringe or a neighbour's shadow trimmed (beyond 2.5 robust sds of the
    # first fit's residuals), and the fit repeated from it
    m, dr, bias, coef, rms, _ = best
    h = 0.5 * (phi[sub] @ coef.T)
    trimmed = []
    for j, (pr, pc) in enumerate(rs):
        d = np.minimum(*(np.hypot(pr - m[j, 0] - s * h[j, 0], pc - m[j, 1] - s * h[j, 1])
                         for s in (1.0, -1.0))) - (radii[sub][j] + bias + dr[j])
        sd = max(1.4826 * float(np.median(np.abs(d))), 0.25)
        keep = np.abs(d) <= 2.5 * sd
        trimmed.append((pr[keep], pc[keep]))
    # nested models on the trimmed points: no parallax, a constant one, an affine field;
    # a richer one kept where it lowers the cost by more than PENALTY robust variances per
    # term it adds (an information criterion: the rim points are many, their errors not
    # independent)
    const = coef.copy()
    const[:, 1:] = 0.0
    fits = [_solve(trimmed, centers[sub], radii[sub], phi[sub], np.zeros((2, 3)), iters,
                   fix_parallax=True),
            _solve(trimmed, centers[sub], radii[sub], phi[sub], const, iters, terms=1),
            _solve(trimmed, centers[sub], radii[sub], phi[sub], coef, iters)]
    var = max(fits[2][4], 0.1) ** 2
    terms = (0, 2, 6)
    pick = 0
    for j in (1, 2):
        if fits[pick][5] - fits[j][5] > PENALTY * (terms[j] - terms[pick]) * var:
            pick = j
    m, dr, bias, coef, rms, _ = fits[pick]
    shift = phi @ coef.T
    too_far = np.any(np.hypot(*shift[sub].T) > PARALLAX_MAX * radii[sub])
    if not np.all(np.isfinite(shift)) or too_far:
        m, dr, bias, coef, rms, _ = fits[0]
        shift = phi @ coef.T
    # the sign: p points away from the field's origin on average (the front face's side)
    away = centers[sub] - origin[:2]
    if float(np.sum(shift[sub] * away)) < 0:
        coef, shift = -coef, -shift
    out_c = centers.copy()
    out_c[sub] = m
    out_r = radii.copy()
    out_r[sub] = radii[sub] + bias + dr
    return ParallaxFit(out_c, shift, out_r, coef, origin, used, float(rms))
