"""Contact forces from a photoelastic photo: per-disk fits with exact balance, then one joint
fit of the whole packing.

The model of a disk's pixels is the forward model of :mod:`forcetopo.photo.render.stress`::

    I(x) = offset + gain * sin^2(pi (sigma_1 - sigma_2)(x) / fsigma)     (dark field; light: cos^2)

with the stress the sum of the Flamant fields of its contacts (forces in N, lengths in m, so
``sigma`` and ``fsigma`` in N/m), optionally blurred by a Gaussian of ``blur`` pixels. The
stress is linear in the forces, so each disk's per-contact stress basis
(:func:`~forcetopo.photo.render.stress.stress_basis`) is computed once, and the model and its exact
(analytic) Jacobian cost two matrix products per evaluation.

Per disk (:func:`~forcetopo.photo.solve.disk_fit.fit_disk`, module :mod:`.disk_fit`), ``z``
contacts at known angles:

- the unknowns are ``2z - 3`` numbers from which every balanced load follows linearly: all
  ``z`` normal forces and ``z - 3`` tangential ones; the remaining three tangential forces are
  the unique solution of ``sum F = 0`` (2 equations) and ``sum ft = 0`` (torque), on the three
  contacts whose tangent directions span the largest triangle. Force and torque balance are
  therefore exact by construction, and the compressive constraint ``fn >= 0`` is a box bound;
- ``z = 2``: the only balanced load is a pair of equal and opposite forces along the chord of
  the two contact points (diametral when they are opposite): one unknown ``f >= 0``;
- ``z = 1`` cannot be balanced: a single force (``fn``, ``ft``) is fitted and the disk is
  flagged;
- loads whose fringes would be closer than two sampling steps ``h`` (1 pixel, more on
  disks sampled to ``max_pixels``) at half a radius from the contact
  (``F > pi R fsigma m_per_px R / (16 h)``, ``R`` in pixels) cannot be told apart on the
  fitted pixels: candidates stay below that load, fits (per disk and joint) below twice it;
- the residual is the vector of per-pixel differences over the disk's interior (within
  ``mask * r`` of the centre, without the zones near contacts where fringes outgrow the
  pixels), minimised by a projected Levenberg-Marquardt with box bounds on the normal
  equations, which compiled kernels accumulate over the pixels with the analytic
  Jacobian (:mod:`._fit_kernels`, :func:`~forcetopo.photo.solve.disk_fit._box_lm`);
- the fringe order is ambiguous (``sin^2`` is not monotonic): balanced candidate loads around
  the scale at which the model's mean squared gradient ``G^2`` matches the photo's are scored
  on a coarse grid, the best few refined, the lowest residual wins;
- optional Coulomb cap ``|ft| <= mu fn`` as a stiff penalty.

Then (:func:`fit_disks`) the propagation (:mod:`.propagation`: the contacts of the disks
that fit carried to their neighbours, the one load they leave free scanned on the blurred
model; where no disk fits at the photo's noise, a seed, :func:`_seed_pass`, first), rounds of a packing scan (:mod:`.packing_scan`: each contact of the disks that fit
poorly or disagree, seen from both its disks), each followed by the propagation, refit the
disks they changed, kept where their residual drops, and consensus passes refit each disk
that disagrees with its neighbours on shared contacts, starting from their estimates.

Globally (:func:`solve_packing`): one ``(fn, ft)`` per contact, the same numbers seen from both
disks (the force on the second disk is the opposite vector, and with its own ``n`` and ``t``
reversed its ``fn`` and ``ft`` are the same), all disks' pixel residuals at once plus each
disk's three balance equations as stiff residual rows, solved by a projected
Levenberg-Marquardt on the sparse normal equations (``fn >= 0``), started from the per-disk
fits (the two estimates of each contact averaged, weighted by their uncertainties).
Boundary contacts (``j = -1``) belong to one disk only.

Units: forces [N], ``fsigma`` [N/m], ``m_per_px`` [m / pixel]; pixel coordinates as in
:mod:`forcetopo.raster` (``(row, col)``, 0-based, pixel centres at integers). Fitted forces
scale as ``fsigma * m_per_px``: only the product is determined by a photo (hence
:func:`calibrate_fsigma`). See ``docs/solve.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ... import defaults
from ...errors import InputError
from .disk_fit import (  # noqa: F401 - the one-disk API is also this module's
    _CAP_WEIGHT,
    _CONTACT_SCAN_LOAD,
    _FLAG_Z0,
    _FLAG_Z1,
    DEFAULT_CANDIDATES,
    DEFAULT_MASK,
    DEFAULT_MAX_DISK_PIXELS,
    DEFAULT_STARTS,
    MAX_GAIN,
    ContactList,
    DiskFit,
    _disk_pixels,
    background_level,
    _exclusion,
    _imbalance,
    _model,
    _check_params,
    _resolvable_load,
    _sq_residuals,
    _stride,
    balanced_basis,
    contact_list,
    fit_disk,
)

__all__ = [
    "DEFAULT_MASK",
    "DEFAULT_STARTS",
    "DEFAULT_CANDIDATES",
    "DEFAULT_CONSENSUS",
    "DEFAULT_MAX_DISK_PIXELS",
    "DEFAULT_BALANCE_WEIGHT",
    "ContactList",
    "DiskFit",
    "ForceSolution",
    "FLAG_NO_SIGNAL",
    "contact_list",
    "balanced_basis",
    "closed_by_boundary",
    "fit_disk",
    "fit_disks",
    "solve_packing",
    "model_image",
    "calibrate_fsigma",
    "calibrate_fsigma_diametral",
    "calibrate_fsigma_boundary",
]

#: Most consensus passes of :func:`fit_disks` (refits from the neighbours' estimates).
DEFAULT_CONSENSUS = 3
#: Most packing scans of :func:`fit_disks` (:mod:`forcetopo.photo.solve.packing_scan`, each
#: followed by refits of the disks it changed).
DEFAULT_PACKING_SCANS = 6
#: Disks disagree with a neighbour on a shared contact above this fraction of the mean force.
_DISAGREE = 0.05
#: Weight of the balance rows of the global fit, per unit of ``fsigma * R`` force.
DEFAULT_BALANCE_WEIGHT = defaults.SOLVE_BALANCE_WEIGHT
#: Weight of the whole packing's balance rows, per ``sqrt(N)`` disks' rows (solve_packing).
DEFAULT_PACKING_BALANCE = defaults.SOLVE_PACKING_BALANCE
#: With ``fit_gain``, the joint fit keeps each disk's gain at least this fraction of its
#: per-disk fit's: from a start whose forces misplace a disk's fringes, a flat model is the
#: quickest descent, and a disk at gain ~0 no longer constrains its forces.
JOINT_GAIN_FLOOR = 0.5
#: The joint fit trusts a disk fully up to this many times the median RMS residual of the
#: disks (:func:`_disk_trust`), and never less than ``_TRUST_FLOOR``.
_TRUST_RMS = 2.0
_TRUST_FLOOR = 1e-3
#: Where the middle half of the disks' RMS residuals lies within ``_TIGHT_SPREAD`` of each
#: other (the fits at the photo's noise, as on a synthetic or clean photo), full trust ends
#: at ``_TRUST_RMS_TIGHT`` times the median: a disk at a wrong fringe order then fits only
#: 30-50 % worse than the noise, below ``_TRUST_RMS``, and at full weight pulled its
#: neighbours' contacts in the joint fit (docs/solve.md). A real photo's residuals spread
#: wider (model errors) and keep ``_TRUST_RMS``.
_TIGHT_SPREAD = 1.15
_TRUST_RMS_TIGHT = 1.25
#: Two disks' estimates of a shared contact break Newton's third law when they differ by
#: more than this many of their combined standard errors (:func:`_third_law_outliers`).
_THIRD_LAW_SIGMAS = 5.0
#: The joint fit's weight of a disk that breaks the third law with its neighbours, where the
#: disks fit at the photo's noise (:func:`solve_packing`).
_THIRD_LAW_TRUST = 0.01
#: Where the disks fit at the photo's noise and the gains are given (not ``fit_gain``), the
#: joint fit's bound on each contact's ``|fn|`` and ``|ft|`` is this many times
#: :func:`_load_limits` (twice the resolvable load): a small disk at a mean load of 5.8
#: ``fsigma R`` carried 1.17 times that bound on its wall contact (docs/solve.md).
_JOINT_LIMIT_AT_NOISE = 2.0


# ----------------------------------------------------------------------------- all disks


def _check_disks(image, centers, radii, contacts):
    img = np.asarray(image, dtype=float)
    if img.ndim != 2:
        raise InputError(f"image must have shape (H, W), got {img.shape}")
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    if centers.shape[0] != radii.size:
        raise InputError(f"{centers.shape[0]} centres but {radii.size} radii")
    if not (np.isfinite(centers).all() and np.isfinite(radii).all() and (radii > 0).all()):
        raise InputError("disk centres must be finite and radii > 0 pixels")
    if contacts.m and (contacts.i.min() < 0 or contacts.i.max() >= radii.size
                       or contacts.j.max() >= radii.size or contacts.j.min() < -1):
        raise InputError(f"contacts must index disks 0..{radii.size - 1} (j = -1: boundary)")
    return img, centers, radii


def fit_disks(image: ArrayLike, centers: ArrayLike, radii: ArrayLike, contacts: ContactList,
              *, fsigma: float, m_per_px: float, field: str = defaults.POLARISCOPE_FIELD,
              blur: float = defaults.OPTICS_BLUR,
              progress: Callable[[int, int], None] | None = None,
              stop: Callable[[], bool] | None = None, consensus: int = DEFAULT_CONSENSUS,
              packing_scans: int = DEFAULT_PACKING_SCANS, propagation: bool = True,
              **options) -> list[DiskFit]:
    """:func:`fit_disk` for every disk with its contacts from ``contacts``, then a
    consensus pass: disks that disagree with their neighbours on shared contacts are refitted
    from the neighbours' estimates (the better fit kept).

    Parameters
    ----------
    image, fsigma, m_per_px, field, blur
        As :func:`fit_disk`; ``centers`` ``(N, 2)`` ``(row, col)`` and ``radii`` ``(N,)``
        [pixels].
    contacts : ContactList
    progress : callable, optional
        Called as ``progress(done, total)`` after each disk.
    stop : callable, optional
        Checked before each disk; when it returns True the remaining disks are not fitted
        (returned with flag ``"stopped"``).
    consensus : int
        Most consensus passes (0: none); they stop when a pass changes no disk.
    packing_scans : int
        Before the consensus passes, most rounds of a scan of the contacts of the disks
        that fit poorly or disagree with a neighbour, each contact seen from both its disks
        (:func:`forcetopo.photo.solve.packing_scan.scan_packing`), then a refit of every disk the
        scan changed, kept where it lowers the disk's residual (0: none); they stop when a
        round changes no disk. After the first round only the disks the round before
        changed (with the propagation that followed it) and their neighbours are scanned and
        refitted (:func:`_frontier`).
    propagation : bool
        After the first pass and after each packing scan: carry the forces of well-fitted
        disks to their neighbours (Newton's third law) and scan the load they leave free
        (:mod:`forcetopo.photo.solve.propagation`, :func:`_propagation_pass`), until a pass
        changes no disk.
    **options
        Passed to :func:`fit_disk` (``mask``, ``mu``, ``starts``, ``fit_gain``, ...).

    Returns
    -------
    list of DiskFit, one per disk (``angles`` seen from that disk, in the order of
    :meth:`ContactList.of_disk`).
    """
    img, centers, radii = _check_disks(image, centers, radii, contacts)
    fits = []
    for k in range(radii.size):
        _, ang = contacts.of_disk(k)
        if stop is not None and stop():
            nan = np.full(ang.size, np.nan)
            fits.append(DiskFit(ang, nan, nan.copy(), nan.copy(), nan.copy(), flag="stopped"))
            continue
        fits.append(fit_disk(img, centers[k], radii[k], ang, fsigma=fsigma,
                             m_per_px=m_per_px, field=field, blur=blur, seed=k, **options))
        if progress is not None:
            progress(k + 1, radii.size)
    common = dict(fsigma=fsigma, m_per_px=m_per_px, field=field, blur=blur, **options)
    ceiling = None  # the sources' RMS at most the photo's noise once a seed was needed
    noise, seeded, staged = math.nan, {}, {}

    def propagate():
        for _ in range(radii.size):  # each pass that changes a disk may free another
            if not propagation or (stop is not None and stop()):
                break
            if not _propagation_pass(img, centers, radii, contacts, fits, stop=stop,
                                     ceiling=ceiling, staged_tried=staged, **common):
                break

    if propagation and not (stop is not None and stop()):
        # where no disk fits at the photo's noise, a seed; once it found one, the sources
        # must fit at the noise too (the 20th percentile's rule would take the trapped
        # disks, 3-5 times the noise, as sources). Where the first pass found a disk the
        # rule stays: at the noise's ceiling random packing 61 at level 3 with blur 1.5 px
        # went from p90 1.6 % to 0.55 %, but 65 from 0.18 % to 143 % (its propagation
        # stopped at disks 20-60 % above the noise that the packing scan then puts right)
        noise = _photo_noise(img, centers, radii)
        if _seed_pass(img, centers, radii, contacts, fits, noise=noise, stop=stop,
                      tried=seeded, **common):
            ceiling = _SEED_NOISE * noise
    propagate()
    frontier = None  # the first round looks at every disk
    for _ in range(int(packing_scans)):
        if stop is not None and stop():
            break
        before = list(fits)
        if not _scan_round(img, centers, radii, contacts, fits, stop=stop, frontier=frontier,
                           **common):
            break
        propagate()
        frontier = _frontier(contacts, [fits[k] is not before[k] for k in range(radii.size)])
    # disks still off the noise where the propagation and the scans stopped (a disk found
    # by the first pass whose neighbours have five loads left free): seeds among them, each
    # followed by the propagation from its disk
    for _ in range(radii.size):
        if not propagation or (stop is not None and stop()):
            break
        if not _seed_pass(img, centers, radii, contacts, fits, noise=noise, stop=stop,
                          tried=seeded, anywhere=True, **common):
            break
        ceiling = _SEED_NOISE * noise
        propagate()
    # disks at wrong minima within the known level, put right from a neighbour's contact
    neighbours_tried = {}
    for _ in range(3):
        if not propagation or (stop is not None and stop()):
            break
        if not _staged_from_neighbours(img, centers, radii, contacts, fits, stop=stop,
                                       tried=neighbours_tried, **common):
            break
        propagate()
    tried = {}
    for _ in range(int(consensus)):
        if not _consensus_pass(img, centers, radii, contacts, fits, fsigma=fsigma,
                               m_per_px=m_per_px, field=field, blur=blur, stop=stop,
                               tried=tried, **options):
            break
    return fits


def _third_law_gaps(contacts, fits):
    """``{contact: (disk a, disk b, gap / error)}`` for each contact shared by two fitted
    disks with finite errors: the two estimates' difference ``|F_a - F_b|`` [N] over their
    combined standard error ``sqrt(sa_n^2 + sa_t^2 + sb_n^2 + sb_t^2)`` [N] (Newton's third
    law: one force, seen from both its disks)."""
    usable = _usable_fits(fits)
    seen = {}
    for k, fit in enumerate(fits):
        if not usable[k]:
            continue
        idx, _ = contacts.of_disk(k)
        for pos, c in enumerate(idx):
            if contacts.j[c] >= 0:
                seen.setdefault(int(c), []).append(
                    (k, fit.fn[pos], fit.ft[pos], fit.fn_err[pos] ** 2 + fit.ft_err[pos] ** 2))
    out = {}
    for c, sides in seen.items():
        if len(sides) != 2:
            continue
        (a, fa, ta, va), (b, fb, tb, vb) = sides
        err = math.sqrt(va + vb)
        if math.isfinite(err) and err > 0:
            out[c] = (a, b, math.hypot(fa - fb, ta - tb) / err)
    return out


def _third_law_outliers(contacts, fits, sigmas=None):
    """(N,) bool: the disks that break Newton's third law with their neighbours: each
    shared contact whose two estimates differ by more than ``sigmas`` (default
    ``_THIRD_LAW_SIGMAS``) of their combined standard error (:func:`_third_law_gaps`)
    blames the disk that disagrees with the larger share of its disk neighbours (on a tie,
    the one with the larger RMS residual). A disk at a wrong minimum disagrees with most of
    its neighbours, each of them with it alone."""
    sigmas = _THIRD_LAW_SIGMAS if sigmas is None else float(sigmas)
    gaps = _third_law_gaps(contacts, fits)
    n = len(fits)
    shared, off = np.zeros(n), np.zeros(n)
    for a, b, g in gaps.values():
        shared[a] += 1
        shared[b] += 1
        if g > sigmas:
            off[a] += 1
            off[b] += 1
    share = np.divide(off, shared, out=np.zeros(n), where=shared > 0)
    rms = np.array([f.rms for f in fits], dtype=float)
    blamed = np.zeros(n, dtype=bool)
    for a, b, g in gaps.values():
        if g > sigmas:
            if share[a] != share[b]:
                blamed[a if share[a] > share[b] else b] = True
            else:
                blamed[a if np.nan_to_num(rms[a]) >= np.nan_to_num(rms[b]) else b] = True
    return blamed


def _frontier(contacts, changed):
    """Disks changed (``changed`` (N,) of bool) and their neighbours: where the next packing
    scan can find something new. Elsewhere the per-disk fits and their merged contacts are
    those of the round before, so a refit would start from the same forces against the same
    fit and be rejected again (the scan of a contact there changes only through the
    Gauss-Seidel coupling with contacts further away)."""
    changed = np.asarray(changed, dtype=bool)
    out = changed.copy()
    inner = contacts.j >= 0
    out[contacts.i[inner & changed[np.maximum(contacts.j, 0)]]] = True
    out[contacts.j[inner & changed[contacts.i]]] = True
    return out


def _suspect_disks(contacts, fits, trust, scale):
    """Disks that fit worse than the others (``trust < 1``) or whose estimate of a shared
    contact differs from the neighbour's by more than ``_DISAGREE`` of the mean force
    ``scale`` [N]."""
    n = len(fits)
    suspect = np.asarray(trust) < 1.0
    est = {}
    for k, fit in enumerate(fits):
        if fit.flag in ("failed", "stopped", _FLAG_Z0, _FLAG_Z1):
            continue
        idx, _ = contacts.of_disk(k)
        for pos, c in enumerate(idx):
            est.setdefault(int(c), []).append((k, fit.fn[pos], fit.ft[pos]))
    for c, sides in est.items():
        if len(sides) == 2:
            (a, fa, ta), (b, fb, tb) = sides
            if math.hypot(fa - fb, ta - tb) > _DISAGREE * scale:
                suspect[a] = suspect[b] = True
    return suspect[:n]


def _merged_fits(contacts, fits):
    """``(fitted, trust, fn, ft, scale)``: which disks were fitted, their trust
    (:func:`_disk_trust`), the contacts' forces merged from the disks' fits
    (:func:`_merge_disk_fits`) [N], and their mean magnitude over the loaded contacts (0
    if none) [N]."""
    fitted = np.array([f.flag not in ("failed", "stopped", _FLAG_Z0) for f in fits])
    trust = _disk_trust([f.rms for f in fits], fitted)
    fn, ft, _, _ = _merge_disk_fits(contacts, fits, trust)
    scale = float(np.mean(np.hypot(fn, ft)[fn > 0])) if np.any(fn > 0) else 0.0
    return fitted, trust, fn, ft, scale


def _scan_round(img, centers, radii, contacts, fits, *, stop, frontier=None, **options):
    """One packing scan (:func:`forcetopo.photo.solve.packing_scan.scan_packing`) of the contacts
    of the suspect disks (:func:`_suspect_disks`) loaded above half a fringe per ``fsigma
    R`` (below it the per-disk candidates find the load), started from the per-disk fits merged
    per contact (weighted by their fit), then a refit of each disk whose contacts the scan
    moved by more than ``_DISAGREE`` of the mean force, from the scanned forces; the refit
    is kept where its residual is lower (:func:`_common_rms`). With ``frontier`` (N,) of
    bool (:func:`_frontier`), only the suspect disks there are scanned and refitted.
    Returns the number of disks changed."""
    from .packing_scan import scan_packing

    fsigma, m_per_px, blur, mask, max_pixels, polariscope = _fit_settings(options)
    fitted, trust, fn0, ft0, scale = _merged_fits(contacts, fits)
    if scale == 0.0:
        return 0
    # below half a fringe per fsigma R the candidates find the load (as the per-contact
    # start, disk_fit._CONTACT_SCAN_LOAD): only disks loaded above it by their own fit or
    # by the merged estimates of their contacts are scanned
    load = np.zeros(radii.size)
    for k, f in enumerate(fits):
        idx, _ = contacts.of_disk(k)
        if idx.size:
            own = float(np.nan_to_num(np.mean(np.hypot(f.fn, f.ft))))
            merged = float(np.mean(np.hypot(fn0[idx], ft0[idx])))
            load[k] = max(own, merged) / (fsigma * m_per_px * radii[k])
    loaded = np.nan_to_num(load) >= _CONTACT_SCAN_LOAD
    suspect = _suspect_disks(contacts, fits, trust, scale) & fitted & loaded
    if frontier is not None:
        suspect &= np.asarray(frontier, dtype=bool)
    active = suspect[contacts.i] | ((contacts.j >= 0) & suspect[np.maximum(contacts.j, 0)])
    if not active.any():
        return 0
    upper = _load_limits(contacts, radii, fsigma, m_per_px, mask, max_pixels)
    fn, ft = scan_packing(img, centers, radii, contacts, fn0, ft0, fsigma=fsigma,
                          m_per_px=m_per_px, field=polariscope, blur=blur,
                          gains=[f.gain for f in fits], offsets=[f.offset for f in fits],
                          mask=mask, max_pixels=max_pixels,
                          contact_width=options.get("contact_width", 0.0), weights=trust,
                          upper=upper, active=active, stop=stop)
    changed = 0
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        fit = fits[k]
        if idx.size < 2 or fit.flag in ("failed", "stopped") or (stop is not None and stop()):
            continue
        if frontier is not None and not (frontier[k] or active[idx].any()):
            continue
        if np.max(np.hypot(fn[idx] - fit.fn, ft[idx] - fit.ft)) <= _DISAGREE * scale:
            continue
        changed += _refit_if_better(img, centers, radii, ang, fits, k,
                                    np.vstack([fn[idx], ft[idx]]), options)
    return changed


#: A disk's forces are known (the propagation's sources) when its RMS residual is at most
#: ``_KNOWN_RMS`` times the 20th percentile of the fitted disks' (the noise level where a
#: fifth of the disks fit). Above two fringes with blur a disk at a wrong minimum near its
#: loads fits 5-60 % worse than the noise; at 1.25 such disks were sources and spread their
#: errors (docs/solve.md, *Above one fringe at level 3*).
_KNOWN_RMS = 1.1
_KNOWN_PERCENTILE = 20.0
#: The finer grid of the propagation's scan of three free loads, in units of the best point
#: of the coarse grid (one coarse step of 21 % either side, 6.6 % apart).
_FINE_GRID = np.geomspace(1.0 / 1.21, 1.21, 7)
#: Most sets of known contacts per disk of :func:`_staged_from_neighbours`.
_STAGED_SETS = 3


def _partner_load(contacts, fits, other: int, c: int):
    """The normal and tangential load [N] that disk ``other``'s fit puts on contact ``c``,
    or None where ``c`` is not among its contacts."""
    o_idx, _ = contacts.of_disk(other)
    where = np.flatnonzero(o_idx == c)
    if not where.size:
        return None
    return fits[other].fn[where[0]], fits[other].ft[where[0]]


def _usable_fits(fits) -> np.ndarray:
    """(N,) bool: the disks whose fit can serve as a source or a seed (fitted, two or more
    contacts, a finite residual)."""
    return np.array([f.flag not in ("failed", "stopped", _FLAG_Z0, _FLAG_Z1)
                     and np.isfinite(f.rms) for f in fits])


def _propagation_pass(img, centers, radii, contacts, fits, *, stop, ceiling=None,
                      staged_tried=None, **options):
    """One pass of the propagation (:mod:`forcetopo.photo.solve.propagation`) over the disks
    not known, loaded above half a fringe per ``fsigma R`` (by their own fit or their known
    contacts), with at least one contact shared with a known disk and at most one load left
    free by the known contacts, or (with blur) three: the free load scanned on the blurred
    model (three: a grid of the three unknown normal forces, then a finer one around its
    best point), the best point refitted (:func:`fit_disk` from it) and kept where the
    disk's residual drops (:func:`_common_rms`); a disk whose refit fits at the known
    disks' level is known from then on (Gauss-Seidel). Three free loads also get the staged
    search (:func:`forcetopo.photo.solve.propagation.staged_grid`), its best point refitted
    the same way; ``staged_tried`` (a dict kept across passes) skips it where the disk's fit
    and its known forces are those of its last one. Returns the number of disks changed."""
    from .propagation import (free_line, free_loads, grid_costs, grid_ratios, line_costs,
                              line_steps)

    fsigma, m_per_px, blur, mask, max_pixels, polariscope = _fit_settings(options)
    usable = _usable_fits(fits)
    if usable.sum() < 3:
        return 0
    rms = np.array([f.rms for f in fits])
    limit = _KNOWN_RMS * float(np.percentile(rms[usable], _KNOWN_PERCENTILE))
    if ceiling is not None:
        limit = min(limit, float(ceiling))
    known_disk = usable & (rms <= limit)
    changed = 0
    for k in range(radii.size):
        if known_disk[k] or not usable[k] or (stop is not None and stop()):
            continue
        idx, ang = contacts.of_disk(k)
        z = idx.size
        if z < 2:
            continue
        known = np.zeros(z, dtype=bool)
        values = np.zeros((2, z))
        for pos, c in enumerate(idx):
            other = int(contacts.j[c] if contacts.i[c] == k else contacts.i[c])
            if other < 0 or not known_disk[other]:
                continue
            load = _partner_load(contacts, fits, other, c)
            if load is not None:
                values[:, pos] = load
                known[pos] = True
        if not known.any():
            continue
        unit = fsigma * radii[k] * m_per_px
        mean = float(np.mean(values[0, known]))
        own = float(np.nan_to_num(np.mean(np.hypot(fits[k].fn, fits[k].ft))))
        if max(mean, own) / unit < _CONTACT_SCAN_LOAD or mean <= 0:
            continue
        T, _, _ = balanced_basis(ang)
        line = free_line(T, known, values)
        grid = free_loads(T, known, values) if line is None and blur > 0 else None
        if line is None and grid is None:
            continue
        staged = None
        stride = _stride(radii[k], mask, max_pixels)
        upper = 2.0 * _resolvable_load(radii[k], stride) * unit

        def scored():
            crop, px = _scan_pixels(img, centers, radii, ang, k, mean, stride, options)
            if blur > 0:
                return dict(D=crop.D, S=crop.S, sel=px.grid[1], shape=crop.shape,
                            obs=px.obs)
            # the unblurred crop's basis is on its fitted pixels: score them all
            return dict(D=px.D, S=px.S, sel=np.arange(px.obs.size), shape=(1, px.obs.size),
                        obs=px.obs)

        optics = dict(fsigma=fsigma, field=polariscope, gain=float(fits[k].gain),
                      offset=float(fits[k].offset), blur=blur / stride)
        if grid is not None:
            # three free normal forces: a grid around the known contacts' mean, then the
            # best point refined like any start
            b, M = grid
            ratios = grid_ratios() * mean
            f = np.stack(np.meshgrid(ratios, ratios, ratios, indexing="ij")).reshape(3, -1)
            loads = b[:, None] + M @ f
            ok = np.all(loads[:z] >= 0, axis=0) & np.all(
                np.hypot(loads[:z], loads[z:]) <= upper, axis=0)
            if not ok.any():
                continue
            pixels_scored = scored()
            cost = grid_costs(**pixels_scored, b=b, M=M, values=ratios, valid=ok,
                              minimum_only=True, **optics).ravel()
            cost[~ok] = np.inf
            best = int(np.argmin(cost))
            p = loads[:, best]
            # and a finer grid around it (each free force within a grid step of the point)
            fine = M * f[:, best][None, :]
            loads = b[:, None] + fine @ np.stack(np.meshgrid(
                _FINE_GRID, _FINE_GRID, _FINE_GRID, indexing="ij")).reshape(3, -1)
            ok = np.all(loads[:z] >= 0, axis=0) & np.all(
                np.hypot(loads[:z], loads[z:]) <= upper, axis=0)
            cost = grid_costs(**pixels_scored, b=b, M=fine, values=_FINE_GRID, valid=ok,
                              minimum_only=True, **optics).ravel()
            cost[~ok] = np.inf
            if np.isfinite(cost).any():
                p = loads[:, int(np.argmin(cost))]
            staged = (b, M, mean, pixels_scored, optics, upper)
        else:
            p0, v = line
            p = p0
            if np.any(v):
                steps = line_steps(mean)
                loads = p0[:, None] + v[:, None] * steps[None, :]
                ok = np.all(loads[:z] >= 0, axis=0) & np.all(
                    np.hypot(loads[:z], loads[z:]) <= upper, axis=0)
                if not ok.any():
                    continue
                cost = line_costs(**scored(), p0=p0, v=v, steps=steps[ok],
                                  minimum_only=True, **optics)
                p = loads[:, np.flatnonzero(ok)[int(np.argmin(cost))]]
        kept = _refit_if_better(img, centers, radii, ang, fits, k, np.vstack([p[:z], p[z:]]),
                                options)
        if staged is not None and staged_tried is not None:
            # the same disk's fit and the same known forces as at its last staged search:
            # the same point, whose refit was rejected then (or is the fit now)
            key = (values.tobytes(), known.tobytes())
            if staged_tried.get(k, (None, None))[0] is fits[k] and \
                    staged_tried[k][1] == key:
                staged = None
        if staged is not None:
            # and the staged search, whose last step (3 %) is finer than the truth's minimum
            # above two fringes: a wrong minimum next to it, from the grid's point, can fit
            # within the known disks' level (docs/solve.md, *Every disk loaded at a centre
            # order of 2.5*)
            kept |= _staged_refit(img, centers, radii, ang, fits, k, staged, options)
            if staged_tried is not None:
                staged_tried[k] = (fits[k], (values.tobytes(), known.tobytes()))
        if kept:
            changed += 1
            known_disk[k] = fits[k].rms <= limit
    return changed


def _staged_refit(img, centers, radii, ang, fits, k, staged, options) -> bool:
    """Refit disk ``k`` from the best point of the staged search of its three free normal
    forces (:func:`forcetopo.photo.solve.propagation.staged_grid`; ``staged``: the
    propagation's ``(b, M, mean, scored pixels, optics, upper)``), kept where better
    (:func:`_refit_if_better`)."""
    from .disk_fit import _disk_crop
    from .propagation import staged_grid

    b, M, mean, px, optics, upper = staged
    fsigma, m_per_px, blur, mask, max_pixels, _ = _fit_settings(options)
    z = ang.size
    r = float(radii[k])
    grid = np.asarray(px["sel"])
    # the scored pixels' offsets from the centre [pixels] (the crop is the cached one the
    # propagation scored) and their distance to the nearest contact point [radii]
    crop = _disk_crop(centers[k], r, ang, img.shape, m_per_px=m_per_px, mask=mask, blur=blur,
                      stride=_stride(r, mask, max_pixels),
                      contact_width=options.get("contact_width", 0.0))
    dx, dy = crop.dx[grid], crop.dy[grid]
    near = np.min(np.hypot(dx[:, None] - r * np.cos(ang)[None, :],
                           dy[:, None] - r * np.sin(ang)[None, :]), axis=1) / r
    q = staged_grid(px["D"], px["S"], px["shape"], grid, px["obs"], b, M, mean, near,
                    upper=upper, **optics)
    if q is None:
        return False
    p = b + M @ q
    return _refit_if_better(img, centers, radii, ang, fits, k, np.vstack([p[:z], p[z:]]),
                            options)


def _scan_pixels(img, centers, radii, ang, k, mean, stride, options):
    """``(crop, pixels)`` of disk ``k`` scored by the scans of its free loads: its crop on
    the fit's grid (``stride``) and its fitted pixels outside the exclusions of contacts
    loaded at twice ``mean`` [N] (:func:`~.disk_fit._disk_crop`,
    :func:`~.disk_fit._select_pixels`)."""
    from .disk_fit import _disk_crop, _select_pixels

    fsigma, m_per_px, blur, mask, _, _ = _fit_settings(options)
    crop = _disk_crop(centers[k], radii[k], ang, img.shape, m_per_px=m_per_px, mask=mask,
                      blur=blur, stride=stride, contact_width=options.get("contact_width", 0.0))
    ex = _exclusion(np.full(ang.size, 2.0 * mean / (fsigma * m_per_px)), stride, blur,
                    radii[k])
    return crop, _select_pixels(crop, img, radii[k], ang, ex)


def _held(theirs: dict, chosen, z: int):
    """``(known, values, mean)``: the contacts ``chosen`` of a disk with ``z`` held at its
    neighbours' estimates ``theirs`` (position: ``(fn, ft)`` [N]), as a mask, a ``(2, z)``
    array and their mean normal force [N]."""
    known = np.zeros(z, dtype=bool)
    known[list(chosen)] = True
    values = np.zeros((2, z))
    for pos in chosen:
        values[:, pos] = theirs[pos]
    return known, values, float(np.mean(values[0, known]))


def _staged_from_neighbours(img, centers, radii, contacts, fits, *, stop, tried, **options):
    """Each disk with three or more contacts gets the line scan of the one load left free
    by ``z - 2`` of its disk neighbours' estimates of their contacts (up to
    ``_STAGED_SETS`` such sets; :func:`forcetopo.photo.solve.propagation.line_costs`), and
    where it disagrees with a neighbour on a shared contact (by more than ``_DISAGREE`` of
    the mean force) and has four or more contacts, the staged search
    (:func:`forcetopo.photo.solve.propagation.staged_grid`) with that neighbour's estimate
    of the contact known and as many of its other disk neighbours' estimates as leave three
    loads free; each best point refitted and kept where better (:func:`_refit_if_better`).
    Above two fringes a disk at a wrong minimum next to its loads fits within the
    propagation's known level and passes its error to the disks that take it as known; a
    right neighbour's contact, held, lets the staged search find the disk. ``tried`` (a
    dict kept across calls) skips a disk whose fit and neighbours' estimates are those of
    its last try. Returns the number of disks changed."""
    from itertools import combinations

    from .propagation import free_line, free_loads, line_costs, line_steps

    fsigma, m_per_px, blur, mask, max_pixels, polariscope = _fit_settings(options)
    if blur <= 0:
        return 0
    usable = _usable_fits(fits)
    scale = _merged_fits(contacts, fits)[4]  # the merged contacts' mean force [N]
    if scale == 0.0:
        return 0
    changed = 0
    for k in range(radii.size):
        if not usable[k] or (stop is not None and stop()):
            continue
        idx, ang = contacts.of_disk(k)
        z = idx.size
        if z < 3:
            continue
        unit = fsigma * radii[k] * m_per_px
        if float(np.nan_to_num(np.mean(np.hypot(fits[k].fn, fits[k].ft)))) / unit \
                < _CONTACT_SCAN_LOAD:
            continue
        theirs = {}
        for pos, c in enumerate(idx):
            other = int(contacts.j[c] if contacts.i[c] == k else contacts.i[c])
            if other >= 0 and usable[other]:
                load = _partner_load(contacts, fits, other, c)
                if load is not None:
                    theirs[pos] = np.array(load, dtype=float)
        off = [pos for pos, v in theirs.items() if math.hypot(
            v[0] - fits[k].fn[pos], v[1] - fits[k].ft[pos]) > _DISAGREE * scale]
        key = b"".join(v.tobytes() for v in theirs.values())
        if tried.get(k, (None, None))[0] is fits[k] and tried[k][1] == key:
            continue
        T, _, _ = balanced_basis(ang)
        stride = _stride(radii[k], mask, max_pixels)
        upper = 2.0 * _resolvable_load(radii[k], stride) * unit
        kept = False
        # one load left free by z - 2 of the neighbours' estimates: the line scan, also
        # where they agree with the disk (a disk at a wrong minimum within the known level
        # whose wall contacts are off agrees with its neighbours and is never scanned)
        for chosen in list(combinations(sorted(theirs), z - 2))[:_STAGED_SETS]:
            known, values, mean = _held(theirs, chosen, z)
            line = free_line(T, known, values)
            if line is None or mean <= 0 or not np.any(line[1]):
                continue
            p0, v = line
            steps = line_steps(mean)
            loads = p0[:, None] + v[:, None] * steps[None, :]
            ok = np.all(loads[:z] >= 0, axis=0) & np.all(
                np.hypot(loads[:z], loads[z:]) <= upper, axis=0)
            if not ok.any():
                continue
            crop, px = _scan_pixels(img, centers, radii, ang, k, mean, stride, options)
            cost = line_costs(crop.D, crop.S, crop.shape, px.grid[1], px.obs, p0, v,
                              steps[ok], fsigma=fsigma, field=polariscope,
                              gain=float(fits[k].gain), offset=float(fits[k].offset),
                              blur=blur / stride, minimum_only=True)
            p = loads[:, np.flatnonzero(ok)[int(np.argmin(cost))]]
            kept |= _refit_if_better(img, centers, radii, ang, fits, k,
                                     np.vstack([p[:z], p[z:]]), options)
        sets = [c for c in combinations(sorted(theirs), z - 3) if any(p in c for p in off)]
        for chosen in sets[:_STAGED_SETS]:
            known, values, mean = _held(theirs, chosen, z)
            grid = free_loads(T, known, values)
            if grid is None or mean <= 0:
                continue
            crop, px = _scan_pixels(img, centers, radii, ang, k, mean, stride, options)
            pixels = dict(D=crop.D, S=crop.S, sel=px.grid[1], shape=crop.shape, obs=px.obs)
            optics = dict(fsigma=fsigma, field=polariscope, gain=float(fits[k].gain),
                          offset=float(fits[k].offset), blur=blur / stride)
            kept |= _staged_refit(img, centers, radii, ang, fits, k,
                                  (grid[0], grid[1], mean, pixels, optics, upper), options)
        tried[k] = (fits[k], key)
        changed += bool(kept)
    return changed


#: The seed (:func:`_seed_pass`): a disk is at the photo's noise when its RMS residual is at
#: most ``_SEED_NOISE`` times :func:`forcetopo.photo.solve.propagation.photo_noise` (right
#: disks 0.98-1.02 times it, the best wrong minima of the scan 1.5 times and more, on the
#: 3 x 3 packing of ``tests/test_solve_propagation.py`` at two fringes with blur 1.5 px).
_SEED_NOISE = 1.3
#: The seeds after the packing scans try the disks trapped in the flat minimum: RMS above
#: ``_SEED_TRAPPED`` times the noise (3.4-4.7 times on that packing).
_SEED_TRAPPED = 2.5
#: Most disks the seed tries, directions of normal forces per disk (``z = 4``; about as
#: many above), distinct minima of the scan refitted per disk, and the load [``fsigma R``]
#: of the exclusions near the contacts of the scored pixels.
_SEED_DISKS = 6
_SEED_DIRECTIONS = 72
_SEED_STARTS = 4
_SEED_EXCLUSION_LOAD = 2.0


def _photo_noise(img, centers, radii):
    from .propagation import photo_noise

    return photo_noise(img, centers, radii)


def _seed_pass(img, centers, radii, contacts, fits, *, noise, stop, tried=None,
               anywhere=False, **options) -> int:
    """Where no disk fits at the photo's noise ``noise`` (every disk loaded beyond what its
    own fit finds, and nothing for the propagation to start from; with ``anywhere``, among
    the disks above ``_SEED_TRAPPED`` times it, wherever some fit at it; ``tried``, a dict
    kept across calls, skips the disks seeded before while their fit is the one the seed
    left): scan the load scale
    along directions of balanced normal forces without tangential ones
    (:func:`forcetopo.photo.solve.propagation.normal_directions`) on the blurred model, for
    up to ``_SEED_DISKS`` disks (the fewest contacts first: the fewest directions; then the
    largest residual), refit the ``_SEED_STARTS`` best distinct points of each (kept where
    the residual drops, :func:`_refit_if_better`), until one disk fits at the noise
    (``_SEED_NOISE``). Not with a fitted background (``fit_background``: camera photos,
    whose fits stay above their pixel noise). Returns 1 when a disk does (the
    propagation's source), else 0."""
    from .disk_fit import _disk_crop, _select_pixels
    from .propagation import line_costs, normal_directions, seed_steps

    if not math.isfinite(noise) or noise <= 0 or options.get("fit_background"):
        # a fitted background (camera photos) means model errors above the pixel noise:
        # no disk would reach it, and the tries would cost their CPU for nothing
        return 0
    fsigma, m_per_px, blur, mask, max_pixels, polariscope = _fit_settings(options)
    usable = _usable_fits(fits)
    rms = np.array([f.rms for f in fits])
    limit = _SEED_NOISE * noise
    if not usable.any() or (not anywhere and np.any(rms[usable] <= limit)):
        return 0
    tried = {} if tried is None else tried
    z_of = np.array([contacts.of_disk(k)[0].size for k in range(radii.size)])
    # with ``anywhere``, only the trapped disks (a wrong minimum near the loads fits 1.2-1.6
    # times the noise, which the seed's directions would not mend)
    floor = _SEED_TRAPPED * noise if anywhere else limit
    order = [k for k in np.lexsort((-rms, z_of)) if usable[k] and z_of[k] >= 2
             and rms[k] > floor and tried.get(k) is not fits[k]]
    for k in order[:_SEED_DISKS]:
        if stop is not None and stop():
            break
        _, ang = contacts.of_disk(k)
        z = ang.size
        dirs = normal_directions(ang, _SEED_DIRECTIONS)
        if not dirs.shape[0]:
            continue
        unit = fsigma * radii[k] * m_per_px
        stride = _stride(radii[k], mask, max_pixels)
        steps = seed_steps(unit)
        steps = steps[steps <= 2.0 * _resolvable_load(radii[k], stride) * unit]
        if steps.size < 2:
            continue
        crop = _disk_crop(centers[k], radii[k], ang, img.shape, m_per_px=m_per_px,
                          mask=mask, blur=blur, stride=stride,
                          contact_width=options.get("contact_width", 0.0))
        ex = _exclusion(np.full(z, _SEED_EXCLUSION_LOAD * unit / (fsigma * m_per_px)),
                        stride, blur, radii[k])
        px = _select_pixels(crop, img, radii[k], ang, ex)
        if blur > 0:
            scored = dict(D=crop.D, S=crop.S, sel=px.grid[1], shape=crop.shape, obs=px.obs)
        else:
            scored = dict(D=px.D, S=px.S, sel=np.arange(px.obs.size),
                          shape=(1, px.obs.size), obs=px.obs)
        optics = dict(fsigma=fsigma, field=polariscope, gain=float(fits[k].gain),
                      offset=float(fits[k].offset), blur=blur / stride)
        zeros = np.zeros(2 * z)
        cost = np.array([line_costs(**scored, p0=zeros, v=np.concatenate([d, np.zeros(z)]),
                                    steps=steps, **optics) for d in dirs])
        picked = []
        for flat in np.argsort(cost, axis=None):
            i, j = divmod(int(flat), steps.size)
            if all(np.max(np.abs(dirs[i] - dirs[a])) > 0.1 or abs(j - b) > 8
                   for a, b in picked):
                picked.append((i, j))
            if len(picked) == _SEED_STARTS:
                break
        for i, j in picked:
            _refit_if_better(img, centers, radii, ang, fits, k,
                             np.vstack([dirs[i] * steps[j], np.zeros(z)]), options)
        tried[k] = fits[k]
        if fits[k].rms <= limit:
            return 1
    return 0


def _refit_if_better(img, centers, radii, ang, fits, k, start, options) -> bool:
    """Refit disk ``k`` from ``start`` (a ``(2, z)`` array of loads [N]) and keep the refit in
    ``fits`` where its residual, on the pixels both fits share, is lower (its function
    evaluations then count the ones of the fit it replaces). Returns whether it was kept."""
    fit = fits[k]
    warm = {}
    if options.get("fit_background") and options.get("background") is None:
        warm["background"] = _background_of(fits, k)  # the alternation starts from it
    refit = fit_disk(img, centers[k], radii[k], ang, start=start, seed=k,
                     **{**options, "starts": 0, **warm})
    rms_refit, rms_fit = _common_rms(img, centers[k], radii[k], refit, fit, options)
    if rms_refit < rms_fit:
        refit.nfev += fit.nfev
        fits[k] = refit
        return True
    return False


def _fit_settings(options: dict) -> tuple:
    """``(fsigma, m_per_px, blur, mask, max_pixels, field)`` of the per-disk fit options
    (:func:`fit_disk`'s keywords), with their defaults where not given: ``fsigma`` [Pa m],
    ``m_per_px`` [m/pixel], ``blur`` [pixels], ``mask`` (fraction of the radius),
    ``max_pixels`` (count) and the polariscope ``field``."""
    return (options["fsigma"], options["m_per_px"],
            options.get("blur", defaults.OPTICS_BLUR),
            options.get("mask", DEFAULT_MASK),
            options.get("max_pixels", DEFAULT_MAX_DISK_PIXELS),
            options.get("field", defaults.POLARISCOPE_FIELD))


def _common_rms(img, center, radius, fit, other, options):
    """RMS residuals of ``fit`` and of ``other`` on the pixels both would use (the
    exclusions of the larger of their loads)."""
    fsigma, m_per_px, blur, mask, max_pixels, polariscope = _fit_settings(options)
    loads = np.maximum(np.hypot(fit.fn, fit.ft), np.hypot(other.fn, other.ft))
    stride = _stride(radius, mask, max_pixels)
    px = _disk_pixels(img, center, radius, fit.angles, m_per_px=m_per_px, mask=mask,
                      blur=blur, max_pixels=max_pixels,
                      contact_width=options.get("contact_width", 0.0),
                      fringe_decay=options.get("fringe_decay", 0.0),
                      exclude=_exclusion(1.25 * loads / (fsigma * m_per_px), stride, blur,
                                         radius))
    if px.obs.size == 0:
        return math.inf, math.inf
    return tuple(math.sqrt(_sq_residuals(px, np.concatenate([f.fn, f.ft]), fsigma,
                                         polariscope, f.gain, f.offset) / px.obs.size)
                 for f in (fit, other))


def _consensus_pass(img, centers, radii, contacts, fits, *, stop, tried=None, **options):
    """Refit each disk whose forces disagree with its neighbours' estimates of the shared
    contacts (by more than 5 % of the mean force), starting from those estimates; the
    lower residual is kept. A disk caught at a wrong fringe order is usually corrected by
    neighbours that were not. Returns the number of disks changed.

    ``tried`` (a dict kept across passes) remembers each disk's last refit (its start and
    the fit it was compared with): a refit is deterministic, so one with the same start
    against the same fit is not repeated (it would be rejected again)."""
    fn, ft, _, _ = _merge_disk_fits(contacts, fits)
    scale = float(np.mean(np.abs(fn[fn > 0]))) if np.any(fn > 0) else 0.0
    changed = 0
    for k in range(radii.size):
        fit = fits[k]
        idx, ang = contacts.of_disk(k)
        if idx.size < 2 or fit.flag in ("failed", "stopped") or scale == 0:
            continue
        if stop is not None and stop():
            break
        others = np.zeros((2, idx.size))
        known = np.zeros(idx.size, dtype=bool)
        for c_pos, c in enumerate(idx):
            other = contacts.j[c] if contacts.i[c] == k else contacts.i[c]
            if other < 0 or fits[other].flag in ("failed", "stopped", _FLAG_Z1):
                continue
            load = _partner_load(contacts, fits, int(other), c)
            if load is not None:
                others[:, c_pos] = load
                known[c_pos] = True
        if not known.any():
            continue
        gap = np.hypot(others[0] - fit.fn, others[1] - fit.ft)[known]
        if gap.max() <= 0.05 * scale:
            continue
        start = np.where(known, others, np.vstack([fit.fn, fit.ft]))
        if tried is not None:
            last = tried.get(k)
            if last is not None and last[1] is fit and np.array_equal(last[0], start):
                continue
            tried[k] = (start, fit)
        changed += _refit_if_better(img, centers, radii, ang, fits, k, start, options)
    return changed


@dataclass
class ForceSolution:
    """Contact forces of a packing solved from a photo.

    Attributes
    ----------
    contacts : ContactList
    fn, ft : (M,) ndarray
        Normal (>= 0 compressive) and tangential force of each contact [N]; the force on disk
        ``i`` is ``-fn n + ft t`` (``n`` from ``i`` towards the contact), disk ``j`` feels the
        opposite.
    fn_err, ft_err : (M,) ndarray
        Standard errors [N] (NaN where undetermined).
    z : (N,) ndarray of int
        Contacts per disk.
    force_sum : (N,) ndarray
        Sum of the normal forces on each disk [N].
    imbalance : (N,) ndarray
        ``|sum F| / sum |F|`` of each disk (0: balanced; NaN without contacts).
    r2, rms : (N,) ndarray
        Fit quality of each disk's fitted pixels (``1 - SS_res/SS_tot``; RMS residual): the
        interior without the zones near contacts where fringes outgrow the pixels.
    flags : list of str
        Per disk, ``;``-separated: ``z0``, ``z1`` (one contact), ``failed``, ``nonconverged``
        (the per-disk fit), ``stopped``.
    gain, offset : (N,) ndarray
        Intensity model of each disk.
    disk_fits : list of DiskFit
        The per-disk fits the global solve started from.
    converged : bool
        The joint fit converged (True also when ``joint=False``).
    params : dict
        The parameters of the solve (recorded with every output).
    background : (N, 3) ndarray or None
        Each disk's background ``(bx, by, c)``: gradient [intensity per radius] and radial
        term [intensity] (zeros unless fitted, ``fit_background``;
        :func:`~forcetopo.photo.solve.disk_fit.background_level`), held at the per-disk
        fits' values in the joint fit.
    no_signal : (N,) ndarray of bool or None
        Disks fitted as unloaded because the photo shows no fringe signal on them
        (``solve_packing(..., unloaded=)``; flag ``nofringe``): their contacts' forces are
        0 and their ``r2`` is that of their background alone. None: no disk was.
    """

    contacts: ContactList
    fn: np.ndarray
    ft: np.ndarray
    fn_err: np.ndarray
    ft_err: np.ndarray
    z: np.ndarray
    force_sum: np.ndarray
    imbalance: np.ndarray
    r2: np.ndarray
    rms: np.ndarray
    flags: list
    gain: np.ndarray
    offset: np.ndarray
    disk_fits: list = field(default_factory=list)
    converged: bool = True
    params: dict = field(default_factory=dict)
    background: np.ndarray | None = None
    no_signal: np.ndarray | None = None


#: The flag of a disk fitted as unloaded for want of fringe signal.
FLAG_NO_SIGNAL = "nofringe"


def _background_of(disk_fits, k):
    """Disk ``k``'s fitted background ``(bx, by, c)`` (zeros without a fit)."""
    fit = disk_fits[k] if k < len(disk_fits) else None
    bg = tuple(getattr(fit, "background", ())) if fit is not None else ()
    return tuple(float(b) for b in bg) + (0.0,) * (3 - len(bg))


def _merge_disk_fits(contacts, fits, trust=None):
    """Per-contact (fn, ft, fn_err, ft_err): the estimates of its two disks averaged with
    inverse-variance weights (equal weights where errors are unknown), times each disk's
    ``trust`` (N,) if given (:func:`_disk_trust`)."""
    m = contacts.m
    num = np.zeros((2, m))
    den = np.zeros((2, m))
    err_inv = np.zeros((2, m))
    for k, fit in enumerate(fits):
        if fit.flag in ("failed", "stopped", _FLAG_Z0):
            continue
        idx, _ = contacts.of_disk(k)
        for comp, (val, err) in enumerate(((fit.fn, fit.fn_err), (fit.ft, fit.ft_err))):
            e = np.where(np.isfinite(err) & (err > 0), err, np.nan)
            w = 1.0 / np.where(np.isfinite(e), e, 1.0) ** 2
            if fit.flag == _FLAG_Z1:
                w = w * 1e-3  # an unbalanced single contact: a weak estimate
            if trust is not None:
                w = w * trust[k]
            np.add.at(num[comp], idx, w * np.nan_to_num(val))
            np.add.at(den[comp], idx, w)
            np.add.at(err_inv[comp], idx, np.where(np.isfinite(e), 1.0 / e ** 2, 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        val = np.where(den > 0, num / den, 0.0)
        err = np.where(err_inv > 0, 1.0 / np.sqrt(err_inv), np.nan)
    return val[0], val[1], err[0], err[1]


def _disk_trust(rms, fitted, tight=False):
    """Weights in ``(0, 1]`` of the disks in the joint fit from their RMS residuals (N,):
    1 up to ``_TRUST_RMS`` times the median over the ``fitted`` disks (with ``tight``, the
    joint fit's: ``_TRUST_RMS_TIGHT`` where their residuals sit at one level,
    ``_TIGHT_SPREAD``), then falling as
    ``(limit / rms)^2``. A disk left at a wrong fringe order fits far worse than its
    neighbours (its residual is fringes, theirs noise); at full weight its pixels pull the
    shared contacts, and through the balance rows its neighbours', to its wrong loads."""
    rms = np.asarray(rms, dtype=float)
    good = fitted & np.isfinite(rms) & (rms > 0)
    trust = np.ones(rms.size)
    if good.sum() < 3:
        return trust
    limit = _TRUST_RMS * float(np.median(rms[good]))
    q25, q75 = np.percentile(rms[good], [25.0, 75.0])
    if tight and q75 <= _TIGHT_SPREAD * q25:  # most disks fit to one level (the noise)
        limit = min(limit, _TRUST_RMS_TIGHT * float(np.median(rms[good])))
    over = good & (rms > limit)
    trust[over] = np.maximum((limit / rms[over]) ** 2, _TRUST_FLOOR)
    return trust


def _walls_from_balance(contacts, k, fn, ft) -> None:
    """Set disk ``k``'s boundary contacts in ``fn``, ``ft`` (M,) [N] (in place) to the
    balanced loads nearest the current ones that keep its shared contacts: the weighted
    projection of its loads on its force and torque balance, the shared contacts weighted
    ``1e6`` times its boundary contacts (normal forces kept ``>= 0``). Nothing where it has
    no boundary contact or fewer than two contacts."""
    idx, ang = contacts.of_disk(k)
    wall = contacts.j[idx] < 0
    if idx.size < 2 or not wall.any() or wall.all():
        return
    A = _disk_balance(ang)
    p = np.concatenate([fn[idx], ft[idx]])
    w_inv = np.where(np.concatenate([wall, wall]), 1.0, 1e-6)
    AW = A * w_inv[None, :]
    p = p - AW.T @ np.linalg.lstsq(AW @ A.T, A @ p, rcond=None)[0]
    z = idx.size
    fn[idx[wall]] = np.maximum(p[:z][wall], 0.0)
    ft[idx[wall]] = p[z:][wall]


def _at_one_level(rms, fitted) -> bool:
    """Whether the middle half of the ``fitted`` disks' RMS residuals lies within
    ``_TIGHT_SPREAD`` of each other (the fits at the photo's noise, as on a synthetic or
    clean photo; at least three disks)."""
    rms = np.asarray(rms, dtype=float)
    good = np.asarray(fitted, dtype=bool) & np.isfinite(rms) & (rms > 0)
    if good.sum() < 3:
        return False
    q25, q75 = np.percentile(rms[good], [25.0, 75.0])
    return bool(q75 <= _TIGHT_SPREAD * q25)


def _contrast(disk_fits, fitted, options) -> float:
    """The photo's fringe contrast, the factor on the balance weight: the median gain of the
    fitted disks (``fit_gain``; clipped to ``(0, 1]``), else the given ``gain`` (1 on a
    render). A force error moves a disk's pixels by about ``gain`` times what it does at full
    contrast, so balance rows weighed against pixel residuals at a fixed weight would hold a
    low-contrast photo (a phone photo in light field, gains ~0.05) a hundred times tighter (in
    squares) than a render: its disks' fringes then lose to the balance of their neighbours'
    disagreeing fits."""
    if not options.get("fit_gain", False):
        return float(np.clip(abs(float(options.get("gain", 1.0))), 1e-3, 1.0))
    g = np.array([f.gain for k, f in enumerate(disk_fits) if fitted[k]], dtype=float)
    g = g[np.isfinite(g) & (g > 0)]
    if g.size == 0:
        return 1.0
    return float(np.clip(np.median(g), 1e-3, 1.0))


def solve_packing(image: ArrayLike, centers: ArrayLike, radii: ArrayLike,
                  contacts: ContactList, *, fsigma: float, m_per_px: float,
                  field: str = defaults.POLARISCOPE_FIELD, blur: float = defaults.OPTICS_BLUR,
                  mask: float = DEFAULT_MASK,
                  joint: bool = True, balance_weight: float = DEFAULT_BALANCE_WEIGHT,
                  robust: bool = True,
                  max_pixels: int = DEFAULT_MAX_DISK_PIXELS, max_nfev: int = 50,
                  disk_fits: list[DiskFit] | None = None,
                  unloaded: ArrayLike | None = None,
                  packing_balance: float = DEFAULT_PACKING_BALANCE,
                  areal_weight: float = defaults.SOLVE_AREAL_WEIGHT,
                  hidden_friction: float = defaults.SOLVE_HIDDEN_FRICTION,
                  progress: Callable[[int, int], None] | None = None,
                  stop: Callable[[], bool] | None = None, **options) -> ForceSolution:
    """Solve all contact forces of a packing: per-disk fits, then one joint fit.

    Parameters
    ----------
    image : (H, W) array_like of float
        Photoelastic channel, intensity in ``[0, 1]``.
    centers : (N, 2) array_like
        ``(row, col)`` [pixels].
    radii : (N,) array_like
        [pixels]
    contacts : ContactList
        From :func:`contact_list`; ``j = -1`` are boundary contacts (free, on one disk).
    fsigma : float
        Stress-optic coefficient [N/m].
    m_per_px : float
        Image scale [m / pixel].
    field : {"dark", "light"}
    blur : float
        Gaussian blur of the optics [pixels], in the model.
    mask : float
        Fitted fraction of each radius.
    joint : bool
        Run the joint fit (else the per-disk fits merged per contact are returned).
    balance_weight : float
        Weight of each disk's balance rows ``(sum Fx, sum Fy, sum ft) / (fsigma R)``
        against its pixel residuals [intensity], finite and > 0. The default
        (:data:`forcetopo.defaults.SOLVE_BALANCE_WEIGHT`, 30) balances synthetic photos to
        about ``1e-3`` of the forces and lets a real photo's disks whose per-disk fits
        disagree keep their fringes; ``1e3`` balances to ``1e-5`` but drives such a photo's
        forces towards zero (``docs/solve.md``). Disks with one contact have no balance rows.
        The rows are weighed in units of the photo's fringe contrast: times the median
        fitted gain with ``fit_gain``, else times ``gain`` (:func:`_contrast`).
    robust : bool
        Weight each disk by its fit (:func:`_disk_trust`): the per-disk fits' RMS
        residuals weight their estimates in the start and their pixels in the joint fit,
        whose residuals then set the weights of a second joint fit (if they changed).
        Where the disks fit at one level (:func:`_at_one_level`), a disk whose estimates
        of its shared contacts its neighbours contradict beyond the error bars
        (:func:`_third_law_outliers`) is weighted ``_THIRD_LAW_TRUST`` in both, its
        boundary contacts started from its balance (:func:`_walls_from_balance`).
    max_pixels : int
        Sampled interior pixels per disk (as :func:`fit_disk`).
    max_nfev : int
        Iterations of the joint fit.
    disk_fits : list of DiskFit, optional
        Per-disk fits to start from (default: :func:`fit_disks`).
    unloaded : (N,) array_like of bool, optional
        Disks to fit as unloaded: the photo shows no fringe signal on them
        (:func:`forcetopo.photo.solve.fringe_signal.fringe_signal`). Every contact of such a
        disk (with a neighbour or a wall) is held at zero force, the rest is solved without
        them (:func:`_solve_with_unloaded`), and each of them gets its background alone
        (offset, and with ``fit_background`` its gradient and radial term, regressed on its
        pixels); flag ``nofringe``, :attr:`ForceSolution.no_signal`. Not with ``disk_fits``.
    packing_balance : float
        Weight of the whole packing's rows ``(sum Fx, sum Fy)`` (its boundary forces and the
        disks' weight held at zero) per ``sqrt(N)`` disks' balance rows, ``>= 0``; applied
        where :func:`closed_by_boundary` (0: none).
    areal_weight : float
        The disks' weight per unit face area [N/m^2], acting along ``+row`` (down the photo),
        in each disk's and the packing's balance, ``>= 0`` (0: not modelled).
    hidden_friction : float
        Weight ``w >= 0`` of a row ``w * h * ft / (fsigma R)`` for each boundary contact of
        hidden fraction ``h > 0`` (NaN or outside the photo near the contact,
        :func:`forcetopo.photo.solve.wall_friction.hidden_fraction`), against one of a
        disk's balance rows: the least friction where the photo does not show the contact
        (0: none; it biases a box whose walls carry friction, ``docs/solve.md``).
    progress, stop
        As :func:`fit_disks` (the joint fit checks ``stop`` at each iteration and then
        ends with the current forces).
    **options
        Passed to :func:`fit_disk`; ``fit_gain`` and ``gain``/``offset`` give the intensity
        model, which the joint fit holds at each disk's fitted values.

    Returns
    -------
    ForceSolution

    Notes
    -----
    The joint problem has ``2M`` unknowns and ``sum P_i + 3N`` residuals; its Jacobian has
    ``2 z_i`` non-zeros per pixel row. It is solved by a projected Levenberg-Marquardt on
    its sparse normal equations (:func:`_joint_lm`): an iteration costs ``O(sum P_i z_i^2)``
    for the disks' blocks plus a sparse LU of the ``2M`` system. Bounds: ``fn >= 0``,
    ``|fn|, |ft|`` below twice the resolvable load of the contact's disks (as
    :func:`fit_disk`; ``_JOINT_LIMIT_AT_NOISE`` times that where the gains are given and
    the disks fit at one level) and, with ``fit_gain``, gains in
    ``[JOINT_GAIN_FLOOR * g, MAX_GAIN]`` (``g`` the per-disk fit's gain). Measurements of
    ``balance_weight`` on synthetic and real photos: ``docs/solve.md``.
    """
    _check_params(fsigma, m_per_px, field, blur, mask)
    if not (math.isfinite(balance_weight) and balance_weight > 0):
        raise InputError(f"balance_weight= must be a finite number > 0, got {balance_weight}")
    for name, value in (("packing_balance", packing_balance), ("areal_weight", areal_weight),
                        ("hidden_friction", hidden_friction)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name}= must be a finite number >= 0, got {value}")
    img, centers, radii = _check_disks(image, centers, radii, contacts)
    n, m = radii.size, contacts.m
    if unloaded is not None:
        unloaded = np.asarray(unloaded, dtype=bool).ravel()
        if unloaded.size != n:
            raise InputError(f"unloaded= must have one entry per disk ({n}), got "
                             f"{unloaded.size}")
        if unloaded.any():
            if disk_fits is not None:
                raise InputError("unloaded= cannot be given with disk_fits=: give the fits "
                                 "of the loaded disks' contacts alone, without unloaded=")
            return _solve_with_unloaded(
                img, centers, radii, contacts, unloaded, fsigma=fsigma, m_per_px=m_per_px,
                field=field, blur=blur, mask=mask, joint=joint,
                balance_weight=balance_weight, robust=robust, max_pixels=max_pixels,
                max_nfev=max_nfev, packing_balance=packing_balance,
                areal_weight=areal_weight, hidden_friction=hidden_friction,
                progress=progress, stop=stop, **options)
    if disk_fits is None:
        disk_fits = fit_disks(img, centers, radii, contacts, fsigma=fsigma, m_per_px=m_per_px,
                              field=field, blur=blur, mask=mask, max_pixels=max_pixels,
                              progress=progress, stop=stop, **options)
    fitted = np.array([f.flag not in ("failed", "stopped", _FLAG_Z0) for f in disk_fits])
    trust = _disk_trust([f.rms for f in disk_fits], fitted, tight=True) if robust else None
    law = np.ones(n)
    at_noise = _at_one_level([f.rms for f in disk_fits], fitted)
    if trust is not None and at_noise:
        # where the disks fit at the photo's noise, a disk whose estimates of its shared
        # contacts its neighbours contradict (beyond the error bars) is at a wrong minimum
        # that its residual does not show: its neighbours' forces set its contacts
        law[_third_law_outliers(contacts, disk_fits)] = _THIRD_LAW_TRUST
        trust = np.minimum(trust, law)
    fn0, ft0, fn_err, ft_err = _merge_disk_fits(contacts, disk_fits, trust)
    for k in np.flatnonzero(law < 1.0):
        # its wall contacts, which no neighbour sees, from its balance with the contacts
        # its neighbours set
        _walls_from_balance(contacts, k, fn0, ft0)
    gains = np.array([f.gain for f in disk_fits])
    offsets = np.array([f.offset for f in disk_fits])
    unit = fsigma * float(np.mean(radii)) * m_per_px
    to_px = 1.0 / (fsigma * m_per_px)
    converged = True
    if joint and m and not (stop is not None and stop()):
        blocks = []
        for k in range(n):
            idx, ang = contacts.of_disk(k)
            if idx.size == 0:
                continue
            loads = np.hypot(fn0[idx], ft0[idx]) * to_px * 1.25
            stride = _stride(radii[k], mask, max_pixels)
            px = _disk_pixels(img, centers[k], radii[k], ang, m_per_px=m_per_px, mask=mask,
                              blur=blur, max_pixels=max_pixels,
                              contact_width=options.get("contact_width", 0.0),
                              fringe_decay=options.get("fringe_decay", 0.0),
                              background=_background_of(disk_fits, k),
                              exclude=_exclusion(loads, stride, blur, radii[k]))
            if px.obs.size:
                blocks.append((k, np.concatenate([idx, m + idx]), px))
        from scipy import sparse

        weight = areal_weight * math.pi * (radii * m_per_px) ** 2 / unit  # [unit] a disk
        balance, rhs = _balance_rows(contacts, n, m, weight)
        if packing_balance > 0 and closed_by_boundary(contacts):
            rows, total = _packing_rows(contacts, m, weight)
            scale = packing_balance * math.sqrt(n)
            balance = sparse.vstack([balance, rows * scale]).tocsr()
            rhs = np.concatenate([rhs, total * scale])
        if hidden_friction > 0:  # least friction at the wall contacts the photo hides
            from .wall_friction import friction_rows, hidden_fraction

            hidden = hidden_fraction(img, centers, radii, contacts, mask=mask)
            prior = friction_rows(hidden, m, hidden_friction)
            balance = sparse.vstack([balance, prior]).tocsr()
            rhs = np.concatenate([rhs, np.zeros(prior.shape[0])])
        factor = float(balance_weight) * _contrast(disk_fits, fitted, options)
        balance, rhs = balance * factor, rhs * factor
        # |fn|, |ft| below twice the resolvable load of each contact's disks (as per disk)
        limit = _load_limits(contacts, radii, fsigma, m_per_px, mask, max_pixels)
        if at_noise and not options.get("fit_gain", False):
            # the gains given and the disks fit at the photo's noise: no force can be traded
            # for a gain, and a heavy small disk's contact can carry more than twice its
            # resolvable load
            limit = limit * _JOINT_LIMIT_AT_NOISE
        x0 = np.concatenate([np.maximum(fn0, 0.0), ft0]) / unit
        fit_gain = bool(options.get("fit_gain", False))
        if fit_gain:  # each disk's gain and offset are unknowns of the joint fit too
            optics = {k: 2 * m + 2 * b for b, (k, _, _) in enumerate(blocks)}
            x0 = np.concatenate([x0, np.column_stack([[gains[k] for k, _, _ in blocks],
                                                      [offsets[k] for k, _, _ in blocks]])
                                 .ravel()])
        else:
            optics = {}
        weights = None if trust is None else np.array([trust[k] for k, _, _ in blocks])
        x, converged, JtJ, pix_cost, pix_rows = _joint_lm(
            blocks, balance, x0, m, unit, fsigma, field, gains, offsets, optics,
            options.get("mu"), max_nfev, stop, limit / unit, weights, rhs)
        if robust and not (stop is not None and stop()):
            # the disks' residuals at the joint solution decide their weights again
            rms = np.full(n, np.nan)
            for b, (k, cols_k, px) in enumerate(blocks):
                col = optics.get(k)
                g, o = (x[col], x[col + 1]) if col is not None else (gains[k], offsets[k])
                r = _model(px, x[cols_k] * unit, fsigma, field, g, o)[0] - px.obs
                rms[k] = math.sqrt(float(r @ r) / max(r.size, 1))
            again = np.minimum(_disk_trust(rms, np.isfinite(rms), tight=True), law)
            new = np.array([again[k] for k, _, _ in blocks])
            if not np.array_equal(new, weights):
                x, converged, JtJ, pix_cost, pix_rows = _joint_lm(
                    blocks, balance, x, m, unit, fsigma, field, gains, offsets, optics,
                    options.get("mu"), max_nfev, stop, limit / unit, new, rhs)
        fn0, ft0 = x[:m] * unit, x[m:2 * m] * unit
        gains, offsets = gains.copy(), offsets.copy()
        for k, col in optics.items():
            gains[k], offsets[k] = x[col], x[col + 1]
        cov = np.linalg.pinv(JtJ) * (pix_cost / max(pix_rows - x.size, 1))
        err = np.sqrt(np.clip(np.diag(cov)[:2 * m], 0, None)) * unit
        fn_err, ft_err = err[:m], err[m:]
    return _solution(img, centers, radii, contacts, fn0, ft0, fn_err, ft_err, disk_fits,
                     gains, offsets, converged, fsigma=fsigma, m_per_px=m_per_px, field=field,
                     blur=blur, mask=mask, max_pixels=max_pixels, joint=joint,
                     balance_weight=balance_weight, packing_balance=packing_balance,
                     areal_weight=areal_weight, hidden_friction=hidden_friction,
                     packing_closed=bool(closed_by_boundary(contacts)), **options)


def _solve_with_unloaded(img, centers, radii, contacts, unloaded, **kwargs) -> ForceSolution:
    """:func:`solve_packing` with the disks ``unloaded`` held at zero load: the contacts
    that touch none of them are solved as usual, the others are 0 (errors NaN), and each
    unloaded disk (and any disk left with no loaded contact) gets its background alone
    (:func:`_unloaded_fit`); the per-disk tables are those of the whole contact list."""
    j = contacts.j
    keep = ~unloaded[contacts.i] & ~((j >= 0) & unloaded[np.maximum(j, 0)])
    sub = ContactList(contacts.i[keep], j[keep], contacts.angle[keep])
    s = solve_packing(img, centers, radii, sub, **kwargs)
    m = contacts.m
    fn, ft = np.zeros(m), np.zeros(m)
    fn_err, ft_err = np.full(m, np.nan), np.full(m, np.nan)
    fn[keep], ft[keep], fn_err[keep], ft_err[keep] = s.fn, s.ft, s.fn_err, s.ft_err
    fits, gains, offsets = list(s.disk_fits), s.gain.copy(), s.offset.copy()
    options = {k: v for k, v in kwargs.items() if k not in (
        "joint", "balance_weight", "robust", "max_nfev", "progress", "stop",
        "packing_balance", "areal_weight", "hidden_friction")}
    for k in range(radii.size):
        if unloaded[k] or (k < len(fits) and fits[k].flag == _FLAG_Z0
                           and contacts.of_disk(k)[0].size):
            fits[k] = _unloaded_fit(img, centers[k], radii[k], contacts.of_disk(k)[1],
                                    **options)
            gains[k], offsets[k] = fits[k].gain, fits[k].offset
    params = dict(s.params)
    sol = _solution(img, centers, radii, contacts, fn, ft, fn_err, ft_err, fits, gains,
                    offsets, s.converged, **params)
    flags = [";".join([f for f in fl.split(";") if f] + [FLAG_NO_SIGNAL]) if unloaded[k]
             else fl for k, fl in enumerate(sol.flags)]
    sol.flags = flags
    sol.no_signal = unloaded.copy()
    sol.params["no_signal_disks"] = [int(k) for k in np.flatnonzero(unloaded)]
    return sol


def _unloaded_fit(img, center, radius, angles, *, fsigma, m_per_px, field, blur, mask,
                  max_pixels, **options) -> DiskFit:
    """The fit of a disk at zero load: its pixels (as :func:`_solution` takes them) are its
    background alone, ``offset`` (with ``fit_gain``; gain 0, so that the light field's
    ``offset + gain`` is the offset) and, with ``fit_background``, the gradient and radial
    term regressed with it (:func:`background_level`); without ``fit_gain`` the given
    ``gain`` and ``offset`` are kept."""
    px = _disk_pixels(img, center, radius, angles, m_per_px=m_per_px, mask=mask, blur=blur,
                      max_pixels=max_pixels, contact_width=options.get("contact_width", 0.0),
                      fringe_decay=options.get("fringe_decay", 0.0))
    z = int(np.size(angles))
    zeros, nans = np.zeros(z), np.full(z, np.nan)
    gain, offset = float(options.get("gain", 1.0)), float(options.get("offset", 0.0))
    background = (0.0, 0.0, 0.0)
    obs = px.obs
    if obs.size and options.get("fit_gain", False):
        u = (px.cols - float(center[1])) / float(radius)
        v = (px.rows - float(center[0])) / float(radius)
        design = (np.column_stack([np.ones(obs.size), u, v, u * u + v * v - 0.5])
                  if options.get("fit_background", False) else np.ones((obs.size, 1)))
        coef, *_ = np.linalg.lstsq(design, obs, rcond=None)
        gain, offset = 0.0, float(coef[0])
        if design.shape[1] > 1:
            background = (float(coef[1]), float(coef[2]), float(coef[3]))
    level = offset + (gain if field == "light" else 0.0)
    model = level + (background_level(px.cols - float(center[1]), px.rows - float(center[0]),
                                      radius, background) if any(background) else 0.0)
    res = model - obs
    ssr = float(res @ res)
    ss_tot = float(np.sum((obs - obs.mean()) ** 2)) if obs.size else 0.0
    return DiskFit(np.asarray(angles, dtype=float), zeros, zeros.copy(), nans, nans.copy(),
                   gain, offset, r2=1.0 - ssr / ss_tot if ss_tot else math.nan,
                   rms=math.sqrt(ssr / max(obs.size, 1)), pixels=int(obs.size),
                   converged=True, flag="", nfev=0, background=background)


def _load_limits(contacts, radii, fsigma, m_per_px, mask, max_pixels) -> np.ndarray:
    """``(M,)`` bound [N] on each contact's ``|fn|``, ``|ft|``: twice the resolvable load
    (:func:`_resolvable_load`, at the disk's pixel stride for ``mask`` and ``max_pixels``)
    of the smaller of its disks, in newtons (``fsigma`` [N/m], ``radii`` [pixels],
    ``m_per_px`` [m/pixel]); ``inf`` for a contact of no disk."""
    limit = np.full(contacts.m, np.inf)
    for k in range(radii.size):
        idx, _ = contacts.of_disk(k)
        s_max = _resolvable_load(radii[k], _stride(radii[k], mask, max_pixels))
        limit[idx] = np.minimum(limit[idx], 2.0 * s_max * fsigma * radii[k] * m_per_px)
    return limit


def _disk_balance(ang: np.ndarray) -> np.ndarray:
    """``(3, 2z)`` rows ``(sum Fx, sum Fy, sum ft)`` of one disk's balance over its loads
    ``(fn..., ft...)`` at its contacts' angles ``ang`` (z,) [rad]: the normal force pushes
    along ``-(cos a, sin a)``, the tangential one along ``(-sin a, cos a)``."""
    c, s = np.cos(ang), np.sin(ang)
    return np.vstack([np.concatenate([-c, -s]), np.concatenate([-s, c]),
                      np.concatenate([np.zeros_like(c), np.ones_like(c)])])


def _balance_rows(contacts, n, m, weight=None):
    """Sparse ``(3N', 2M)`` rows ``(sum Fx, sum Fy, sum ft)`` of every disk with two or more
    contacts, over ``x = (fn..., ft...)``, and their right-hand sides ``(3N',)``: zero, or
    with ``weight`` (N,) (each disk's weight, in the units of ``x``, acting along ``+y``,
    down the photo) ``-weight`` in each disk's ``sum Fy`` row."""
    from scipy import sparse

    rows, cols, vals, rhs = [], [], [], []
    row = 0
    for k in range(n):
        idx, ang = contacts.of_disk(k)
        if idx.size < 2:
            continue
        for coeff in _disk_balance(ang):
            rows += [np.full(idx.size, row)] * 2
            cols += [idx, m + idx]
            vals += [coeff[:idx.size], coeff[idx.size:]]
            row += 1
        rhs += [0.0, 0.0 if weight is None else -float(weight[k]), 0.0]
    if not rows:
        return sparse.csr_matrix((0, 2 * m)), np.zeros(0)
    return (sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                      np.concatenate(cols))), shape=(row, 2 * m)),
            np.asarray(rhs, dtype=float))


def closed_by_boundary(contacts: ContactList) -> bool:
    """Whether the boundary contacts (``j < 0``) hold the packing from every side: their
    directions (from each disk towards its wall) leave no angular gap of 180 degrees or
    more, so that no push of the packing as a whole is free of a wall (a box; not a hopper
    open at the top, a pile, or a packing with walls on two sides).

    Parameters
    ----------
    contacts : ContactList

    Returns
    -------
    bool
    """
    a = np.sort(np.mod(np.asarray(contacts.angle)[np.asarray(contacts.j) < 0], 2 * math.pi))
    if a.size < 3:
        return False
    gaps = np.diff(np.concatenate([a, [a[0] + 2 * math.pi]]))
    return bool(gaps.max() < math.pi - 1e-9)


def _packing_rows(contacts, m, weight=None):
    """Sparse ``(2, 2M)`` rows ``(sum Fx, sum Fy)`` of the forces of every boundary contact
    (``j < 0``) on the packing, over ``x = (fn..., ft...)``, and their right-hand side: the
    sum of the disks' own rows (the pair forces cancel in it), so zero, or ``(0,
    -sum(weight))`` with each disk's ``weight`` along ``+y``."""
    from scipy import sparse

    b = np.flatnonzero(contacts.j < 0)
    c, s = np.cos(contacts.angle[b]), np.sin(contacts.angle[b])
    rows = np.concatenate([np.zeros(2 * b.size, dtype=np.int64),
                           np.ones(2 * b.size, dtype=np.int64)])
    cols = np.concatenate([b, m + b, b, m + b])
    vals = np.concatenate([-c, -s, -s, c])
    total = 0.0 if weight is None else float(np.sum(weight))
    return (sparse.csr_matrix((vals, (rows, cols)), shape=(2, 2 * m)),
            np.array([0.0, -total]))


def _joint_lm(blocks, balance, x0, m, unit, fsigma, field, gains, offsets, optics, mu,
              max_iter, stop, limit=None, weights=None, rhs=None):
    """Projected Levenberg-Marquardt on the normal equations of the joint problem.

    Each disk adds ``J_i^T J_i`` (``2 z_i`` square) and ``J_i^T r_i`` to the ``2M`` normal
    equations, the balance and Coulomb rows theirs; the damped system is solved by sparse LU
    (SuperLU) each iteration, normal forces projected on ``fn >= 0`` with the bound ones
    held. (``scipy.optimize.least_squares`` with ``tr_solver="lsmr"`` on the same sparse
    Jacobian needed 240 s for 119 disks without converging; this takes seconds.)

    ``optics`` maps a disk to the column of its gain (its offset is the next one) when those
    are unknowns too (``x`` then continues after the ``2M`` forces); gains are held in
    ``[JOINT_GAIN_FLOOR * gains, MAX_GAIN]`` (``gains``: the per-disk fits').
    ``limit`` (M,), in units of ``unit``: bounds ``fn <= limit``, ``|ft| <= limit``.
    ``weights`` (one per block): each disk's pixel residuals count with this weight.
    ``rhs`` (one per balance row): the balance residuals are ``balance @ x - rhs``.

    Returns ``(x, converged, JtJ (dense, pixels only), pixel SSR, pixel rows)``.
    """
    from scipy import sparse
    from scipy.sparse.linalg import spsolve

    from ._fit_kernels import pixel_cost, pixel_normal_equations

    size = x0.size
    balance = sparse.hstack([balance, sparse.csr_matrix((balance.shape[0], size - 2 * m))]
                            ).tocsr()
    BtB = (balance.T @ balance).tocsr()
    lower = np.full(size, -np.inf)
    upper = np.full(size, np.inf)
    lower[:m] = 0.0
    lower[list(optics.values())] = 0.0
    upper[list(optics.values())] = MAX_GAIN
    for k, col in optics.items():
        lower[col] = min(JOINT_GAIN_FLOOR * gains[k], MAX_GAIN)
    if limit is not None:
        upper[:2 * m] = np.concatenate([limit, limit])
        lower[m:2 * m] = -limit
    cap_w = _CAP_WEIGHT * math.sqrt(max(sum(b[2].obs.size for b in blocks), 1)
                                    / max(len(blocks), 1))

    # unblurred disks: the compiled kernels on the basis per unit of x
    scaled = [(np.ascontiguousarray(px.D * unit), np.ascontiguousarray(px.S * unit))
              if px.grid is None else None for _, _, px in blocks]
    phase, dark = math.pi / fsigma, field == "dark"

    def block(b, x, with_jac):
        """(sum r^2, J^T J, J^T r, columns) of disk block ``b``, weighted."""
        c, JtJ, Jtr, cols_k = raw_block(b, x, with_jac)
        if weights is None or weights[b] == 1.0:
            return c, JtJ, Jtr, cols_k
        w = float(weights[b])
        return (c * w, None if JtJ is None else JtJ * w, None if Jtr is None else Jtr * w,
                cols_k)

    def raw_block(b, x, with_jac):
        """(sum r^2, J^T J, J^T r, columns) of disk block ``b``."""
        k, cols_k, px = blocks[b]
        col = optics.get(k)
        g, o = (x[col], x[col + 1]) if col is not None else (gains[k], offsets[k])
        if col is not None:
            cols_k = np.concatenate([cols_k, [col, col + 1]])
        q = np.ascontiguousarray(x[blocks[b][1]])
        if scaled[b] is not None:
            DU, SU = scaled[b]
            if not with_jac:
                return pixel_cost(DU, SU, px.obs, q, float(g), float(o), phase, dark,
                                  px.decay), \
                    None, None, cols_k
            JtJ, Jtr = np.empty((cols_k.size, cols_k.size)), np.empty(cols_k.size)
            c = pixel_normal_equations(DU, SU, px.obs, q, float(g), float(o), phase, dark,
                                       col is not None, JtJ, Jtr, px.decay)
            return c, JtJ, Jtr, cols_k
        model, dp, base = _model(px, q * unit, fsigma, field, g, o, jac=with_jac)
        r = model - px.obs
        if not with_jac:
            return float(r @ r), None, None, cols_k
        Jk = dp * unit
        if col is not None:
            Jk = np.column_stack([Jk, base, np.ones(base.size)])
        return float(r @ r), Jk.T @ Jk, Jk.T @ r, cols_k

    def evaluate(x, with_jac):
        cost = 0.0
        rows, cols, vals = [], [], []
        grad = np.zeros(size)
        for b in range(len(blocks)):
            c, JtJ, Jtr, cols_k = block(b, x, with_jac)
            cost += float(c)
            if with_jac:
                grad[cols_k] += Jtr
                rows.append(np.repeat(cols_k, cols_k.size))
                cols.append(np.tile(cols_k, cols_k.size))
                vals.append(JtJ.ravel())
        pix_cost = cost
        rb = balance @ x if rhs is None else balance @ x - rhs
        cost += float(rb @ rb)
        cap_r = cap_j = None
        if mu is not None:
            over = np.abs(x[m:2 * m]) - mu * x[:m]
            act = over > 0
            cap_r = np.where(act, over, 0.0) * cap_w
            cost += float(cap_r @ cap_r)
            cap_j = (np.where(act, -mu * cap_w, 0.0),
                     np.where(act, np.sign(x[m:2 * m]) * cap_w, 0))
        if not with_jac:
            return cost, pix_cost, None, None
        pix = sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))),
                                shape=(size, size)) if vals else sparse.csr_matrix((size, size))
        A = pix + BtB
        grad += balance.T @ rb
        if cap_r is not None:
            a_, b_ = cap_j
            idx = np.arange(m)
            A = A + sparse.csr_matrix(
                (np.concatenate([a_ * a_, a_ * b_, a_ * b_, b_ * b_]),
                 (np.concatenate([idx, idx, m + idx, m + idx]),
                  np.concatenate([idx, m + idx, idx, m + idx]))), shape=(size, size))
            grad[:m] += a_ * cap_r
            grad[m:2 * m] += b_ * cap_r
        return cost, pix_cost, A.tocsc(), (grad, pix)

    x = np.clip(np.array(x0, dtype=float), lower, upper)
    lam = 1e-3
    cost, _, A, (grad, pix) = evaluate(x, True)
    converged = False
    for _ in range(max(int(max_iter), 1)):
        if stop is not None and stop():
            break
        held = ((x <= lower) & (grad > 0)) | ((x >= upper) & (grad < 0))
        free = np.flatnonzero(~held)
        Af = A[free][:, free]
        diag = Af.diagonal()
        step = np.zeros(size)
        accepted = False
        for _ in range(10):
            damped = Af + sparse.diags(lam * np.maximum(diag, 1e-12 * max(diag.max(), 1)))
            step[free] = -spsolve(damped.tocsc(), grad[free])
            trial = np.clip(x + step, lower, upper)
            new_cost = evaluate(trial, False)[0]
            if new_cost < cost:
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            converged = True  # no descent left at any damping: a minimum (to rounding)
            break
        change = (cost - new_cost) / max(cost, 1e-300)
        x, lam = trial, max(lam / 3.0, 1e-9)
        cost, _, A, (grad, pix) = evaluate(x, True)
        if change < 1e-9 or np.max(np.abs(step)) < 1e-9 * max(np.max(np.abs(x)), 1e-12):
            converged = True
            break
    _, pix_cost, _, _ = evaluate(x, False)
    pix_rows = sum(b[2].obs.size for b in blocks)
    return x, converged, pix.toarray(), pix_cost, pix_rows


def _solution(img, centers, radii, contacts, fn, ft, fn_err, ft_err, disk_fits, gains,
              offsets, converged, **params):
    """Per-disk tables of a set of contact forces (fit quality on every interior pixel)."""
    n = radii.size
    z = np.zeros(n, dtype=np.int64)
    force_sum = np.zeros(n)
    imbalance = np.full(n, np.nan)
    r2 = np.full(n, np.nan)
    rms = np.full(n, np.nan)
    flags = []
    fsigma, m_per_px, field = params["fsigma"], params["m_per_px"], params["field"]
    for k in range(n):
        idx, ang = contacts.of_disk(k)
        z[k] = idx.size
        force_sum[k] = float(np.sum(fn[idx]))
        fl = []
        fit = disk_fits[k] if k < len(disk_fits) else None
        if idx.size == 0:
            fl.append(_FLAG_Z0)
        elif idx.size == 1:
            fl.append(_FLAG_Z1)
        if fit is not None and fit.flag in ("failed", "stopped"):
            fl.append(fit.flag)
        elif fit is not None and idx.size and not fit.converged:
            fl.append("nonconverged")
        flags.append(";".join(fl))
        if idx.size:
            net, _ = _imbalance(ang, fn[idx], ft[idx])
            imbalance[k] = net / max(float(np.sum(np.hypot(fn[idx], ft[idx]))), 1e-300)
        stride = _stride(radii[k], params["mask"], params["max_pixels"])
        loads = 1.25 * np.hypot(fn[idx], ft[idx]) / (fsigma * m_per_px)
        px = _disk_pixels(img, centers[k], radii[k], ang, m_per_px=m_per_px,
                          mask=params["mask"], blur=params["blur"],
                          max_pixels=params["max_pixels"],
                          contact_width=params.get("contact_width", 0.0),
                          fringe_decay=params.get("fringe_decay", 0.0),
                          background=_background_of(disk_fits, k),
                          exclude=_exclusion(loads, stride, params["blur"], radii[k]))
        if px.obs.size:
            ssr = _sq_residuals(px, np.concatenate([fn[idx], ft[idx]]), fsigma, field,
                                gains[k], offsets[k])
            raw = img[px.rows, px.cols]  # the photo itself (px.obs is less any background)
            ss_tot = float(np.sum((raw - raw.mean()) ** 2)) or 1.0
            r2[k] = 1.0 - ssr / ss_tot
            rms[k] = math.sqrt(ssr / px.obs.size)
    return ForceSolution(contacts, np.asarray(fn, float), np.asarray(ft, float),
                         np.asarray(fn_err, float), np.asarray(ft_err, float), z, force_sum,
                         imbalance, r2, rms, flags, gains, offsets, list(disk_fits),
                         bool(converged), dict(params),
                         background=np.array([_background_of(disk_fits, k) for k in range(n)],
                                             dtype=float).reshape(n, 3))


def model_image(shape: tuple[int, int], centers: ArrayLike, radii: ArrayLike,
                contacts: ContactList, fn: ArrayLike, ft: ArrayLike, *, fsigma: float,
                m_per_px: float, field: str = defaults.POLARISCOPE_FIELD,
                blur: float = defaults.OPTICS_BLUR,
                gain: ArrayLike = 1.0, offset: ArrayLike = 0.0,
                contact_width: float = 0.0, fringe_decay: float = 0.0,
                background: ArrayLike | None = None) -> np.ndarray:
    """The solver's model of a photo: each disk's fringe intensity, NaN outside the disks.

    Parameters
    ----------
    shape : (H, W)
    centers, radii, contacts, fn, ft, fsigma, m_per_px, field
        As :func:`solve_packing` and :class:`ForceSolution`.
    blur : float
        Gaussian blur [pixels] of each disk's intensity (the disk's surroundings taken as
        unloaded), as the fit models it.
    gain, offset : float or (N,) array_like
        Intensity model per disk.
    contact_width : float
        Half-width of every contact as a fraction of the radius (as :func:`fit_disk`).
    fringe_decay : float
        White-light fading of the fringe contrast (as :func:`fit_disk`).
    background : (N, 2) or (N, 3) array_like, optional
        Each disk's background (``ForceSolution.background``,
        :func:`~forcetopo.photo.solve.disk_fit.background_level`).

    Returns
    -------
    (H, W) ndarray of float64
    """
    from scipy import ndimage

    from ..render.stress import fringe_intensity, principal_difference, stress_basis

    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    fn, ft = np.asarray(fn, dtype=float), np.asarray(ft, dtype=float)
    gain = np.broadcast_to(np.asarray(gain, dtype=float), radii.shape)
    offset = np.broadcast_to(np.asarray(offset, dtype=float), radii.shape)
    height, width = shape
    out = np.full(shape, np.nan)
    pad = int(math.ceil(3 * blur))
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        (cr, cc), r = centers[k], radii[k]
        r0, r1 = int(math.floor(cr - r)) - pad, int(math.ceil(cr + r)) + pad + 1
        c0, c1 = int(math.floor(cc - r)) - pad, int(math.ceil(cc + r)) + pad + 1
        R, C = np.mgrid[r0:r1, c0:c1]
        dy, dx = R - cr, C - cc
        inside = dx * dx + dy * dy <= r * r
        ds = np.zeros(R.shape)
        if idx.size:            # the stress inside the disk only: outside it is 0
            basis = stress_basis(dx[inside] * m_per_px, dy[inside] * m_per_px,
                                 r * m_per_px, ang, contact_width=contact_width)
            sxx, syy, sxy = np.tensordot(np.stack([fn[idx], ft[idx]], axis=1), basis,
                                         axes=([0, 1], [0, 1]))
            ds[inside] = principal_difference(sxx, syy, sxy)
        base = fringe_intensity(ds, fsigma, field, decay=fringe_decay)
        if blur > 0:
            base = ndimage.gaussian_filter(base, blur, mode="nearest")
        val = offset[k] + gain[k] * base
        if background is not None:
            val = val + background_level(dx, dy, r, np.asarray(background, float)[k])
        keep = inside & (R >= 0) & (R < height) & (C >= 0) & (C < width)
        out[R[keep], C[keep]] = val[keep]
    return out


def calibrate_fsigma(*, fitted: float, known: float, fsigma: float) -> float:
    """The stress-optic coefficient that makes a fitted force equal a known one [N/m].

    Fitted forces scale as ``fsigma`` (the photo fixes only ``F / (fsigma * m_per_px)``), so
    a force ``fitted`` [N] solved with ``fsigma`` becomes ``known`` [N] with
    ``fsigma * known / fitted``. Use it with the chord load of a disk under a known diametral
    load (:func:`fit_disk` with two opposite contacts) or with the sum of the boundary
    normal forces of a :class:`ForceSolution` and the known total boundary force.
    """
    values = (fitted, known, fsigma)
    if not all(math.isfinite(v) and v > 0 for v in values):
        raise InputError(f"fitted, known and fsigma must be positive numbers, got {values}")
    return float(fsigma) * float(known) / float(fitted)


def calibrate_fsigma_diametral(image: ArrayLike, center: Sequence[float], radius: float,
                               angle: float, load: float, *, m_per_px: float,
                               fsigma: float = 1.0, **options) -> float:
    """``fsigma`` [N/m] from one disk under a known diametral load ``load`` [N] applied at
    ``angle`` and ``angle + pi`` [rad]: fit it (:func:`fit_disk`, ``options``) and rescale
    (:func:`calibrate_fsigma`)."""
    fit = fit_disk(image, center, radius, [angle, angle + math.pi], fsigma=fsigma,
                   m_per_px=m_per_px, **options)
    return calibrate_fsigma(fitted=float(np.mean(fit.fn)), known=load, fsigma=fsigma)


def calibrate_fsigma_boundary(solution: ForceSolution, total: float) -> float:
    """``fsigma`` [N/m] that makes the summed normal force of the boundary contacts
    (``j = -1``) of ``solution`` equal ``total`` [N]."""
    boundary = solution.contacts.j < 0
    if not boundary.any():
        raise InputError("the solution has no boundary contacts (j = -1) to calibrate with")
    return calibrate_fsigma(fitted=float(np.sum(solution.fn[boundary])), known=total,
                            fsigma=float(solution.params["fsigma"]))
