"""The second pass of disk detection at the photo's own radius scale: circles judged by the
step of the image across their rim (:func:`._detect_kernels.rim_step`).

The first passes of :func:`forcetopo.photo.find_disks` find a disk from the edge points its
rays show; a dim unloaded disk, one enclosed by brighter neighbours, or one whose interior
is shaded shows too few of them, or shows them on the shading. Its rim still steps down
from inside to outside wherever it does not touch a neighbour. Here

1. the found disks are scored by that step, as a fraction of the disk-background contrast
   (nothing is done when their 5th percentile is not above zero: disks whose rims do not
   step down, as a dark refraction rim against a brighter background); a circle far below
   the found population (:data:`RIM_DROP` times its median) is doubtful: a circle across
   two disks or along a bright edge of the container, whose inside is no brighter than its
   outside, or a disk of a dense, blurred packing placed a little off. A doubtful circle
   leaves its room to the search below and goes when a circle placed there overlaps it by
   more than a contact would (``defaults.DETECT_OVERLAP``); otherwise it stays;
2. circles of the found disks' own radii (their 5th to 95th percentile, widened by 5 %) are
   proposed wherever the found disks leave room for one (centre distances at least
   :data:`RIM_ROOM` times the sums of the radii: the geometry of touching disks), each
   placed where its rim step is largest, the best first; one is kept when its step reaches
   :data:`RIM_ACCEPT` times the found disks' 5th percentile, the share of its rays that
   step down by :data:`RIM_RAY_STEP` of the contrast reaches :data:`RIM_SHARE` times
   theirs (a circle on the container's bright bars steps down only where it crosses a
   bar's edge), its whole circle lies inside the image (a rim the image cuts cannot be
   judged), and it touches at least :data:`RIM_CONTACTS` found or kept disk (centre
   distance within :data:`RIM_TOUCH` times the sum of the radii: a disk of the packing).

Pixel coordinates are ``(row, col)``, 0-based; lengths in pixels.
"""

from __future__ import annotations

import math

import numpy as np

from .. import defaults
from ._detect_kernels import rim_share, rim_step, rim_steps_on_grid, roomy_rim_circle

__all__ = ["RIM_DROP", "RIM_ACCEPT", "RIM_SHARE", "RIM_RAY_STEP", "RIM_ROOM", "RIM_CONTACTS",
           "RIM_TOUCH", "rim_steps", "rim_shares", "rim_pass"]

#: A found circle whose rim step is below this fraction of the found disks' median is
#: doubtful: replaced by a circle placed in its room, kept when none is.
RIM_DROP = 0.25
#: A proposed circle is kept when its rim step reaches this fraction of the 5th percentile of
#: the found disks' rim steps.
RIM_ACCEPT = 0.5
#: ... and the share of its rays that step down by :data:`RIM_RAY_STEP` of the contrast
#: reaches this fraction of the found disks' 5th percentile of that share.
RIM_SHARE = 0.75
#: A ray steps down as at a disk's edge when its step exceeds this fraction of the contrast.
RIM_RAY_STEP = 0.25
#: Room a proposed circle needs: centre distances at least this many times the sums of the radii.
RIM_ROOM = 0.95
#: A proposed circle is kept only when it touches at least this many disks ...
RIM_CONTACTS = 1
#: ... whose centres lie within this many times the sums of the radii of its own.
RIM_TOUCH = 1.1

_N_RAYS = 72
_ANGLES = np.linspace(0.0, 2.0 * math.pi, _N_RAYS, endpoint=False)
_DR, _DC = np.sin(_ANGLES), np.cos(_ANGLES)


def _h(r: float) -> float:
    """Half the width of the rim step [pixels] for a circle of radius ``r`` [pixels]."""
    return 1.5 + 0.02 * r


def rim_steps(full: np.ndarray, centers: np.ndarray, radii: np.ndarray,
              contrast: float) -> np.ndarray:
    """The rim step of each circle as a fraction of ``contrast``.

    Parameters
    ----------
    full : (H, W) ndarray of float64
        The normalised, blurred detection image [intensity].
    centers : (N, 2) ndarray
        ``(row, col)`` [pixels].
    radii : (N,) ndarray
        [pixels].
    contrast : float
        Disk minus background level [intensity]; each ray's step is clipped to it.

    Returns
    -------
    (N,) ndarray of float64
        Mean over 72 rays of the level at ``r - h`` minus the level at ``r + h``
        (``h = 1.5 + 0.02 r`` px), over ``contrast``: about 1 for a disk standing free on
        the background, lower where it touches neighbours, near 0 or negative for a circle
        whose inside is no brighter than its outside.
    """
    clip = max(float(contrast), 1e-6)
    return np.array([rim_step(full, float(c[0]), float(c[1]), float(r), _h(float(r)), _DR,
                              _DC, clip) / clip for c, r in zip(centers, radii)],
                    dtype=np.float64)


def rim_shares(full: np.ndarray, centers: np.ndarray, radii: np.ndarray,
               contrast: float) -> np.ndarray:
    """The share of each circle's 72 rays that step down from inside to outside by more
    than :data:`RIM_RAY_STEP` of ``contrast`` (arguments as :func:`rim_steps`): about 1 for
    a disk standing free on the background, the share of its rim that touches no
    neighbour in a packing, small for a circle that crosses a bright bar, whose inside is
    brighter than its outside only where it crosses the bar's edge.

    Returns
    -------
    (N,) ndarray of float64
        In ``[0, 1]``.
    """
    level = RIM_RAY_STEP * max(float(contrast), 1e-6)
    return np.array([rim_share(full, float(c[0]), float(c[1]), float(r), _h(float(r)), _DR,
                               _DC, level) for c, r in zip(centers, radii)], dtype=np.float64)


def _allowance(tree, disks, points):
    """For each point [pixels], the largest radius a circle about it can have and leave
    :data:`RIM_ROOM` room for ``disks`` ((M, 3) ``row, col, r``) [pixels]."""
    k = min(12, disks.shape[0])
    d, j = tree.query(points, k=k)
    d, j = d.reshape(len(points), -1), j.reshape(len(points), -1)
    return np.min(d / RIM_ROOM - disks[j, 2], axis=1)


def rim_pass(full: np.ndarray, centers: np.ndarray, radii: np.ndarray,
             contrast: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Add circles where the found disks leave room and the rim steps down as a disk's
    does, in place of the found circles whose rim steps are far below the found population
    too (see the module's notes).

    Parameters
    ----------
    full : (H, W) ndarray of float64
        The normalised, blurred detection image [intensity].
    centers : (N, 2) ndarray
        The found disks' ``(row, col)`` [pixels].
    radii : (N,) ndarray
        Their radii [pixels].
    contrast : float
        Disk minus background level [intensity].

    Returns
    -------
    keep : (N,) ndarray of bool
        The found disks kept (all of them when nothing was added in a doubtful one's room).
    added : (K, 3) ndarray of float64
        The circles added, ``row, col, r`` [pixels], in the order they were placed.
    added_steps : (K,) ndarray of float64
        Their rim steps over ``contrast``.
    """
    from scipy.spatial import cKDTree

    n = centers.shape[0]
    none = (np.ones(n, dtype=bool), np.zeros((0, 3)), np.zeros(0))
    if n < 5:
        return none
    clip = max(float(contrast), 1e-6)
    steps = rim_steps(full, centers, radii, contrast)
    if not np.percentile(steps, 5) > 0.0:
        return none  # the found disks' rims do not step down (a dark refraction rim)
    sure = steps >= RIM_DROP * float(np.median(steps))
    if np.count_nonzero(sure) < 5:
        return none
    accept = RIM_ACCEPT * float(np.percentile(steps[sure], 5))
    shares = rim_shares(full, centers[sure], radii[sure], contrast)
    share = RIM_SHARE * float(np.percentile(shares, 5))
    p5, p95 = np.percentile(radii[sure], [5, 95])
    lo, hi = 0.95 * float(p5), 1.05 * float(p95)
    disks = np.column_stack([centers, radii])[sure]
    height, width = full.shape
    # proposals: a grid of 0.2 times the smallest radius over the places that leave room
    # for a circle of at least 0.6 of it (the search below then finds room for a whole one)
    spacing = max(1.0, 0.2 * lo)
    rows, cols = np.meshgrid(np.arange(0.0, height, spacing), np.arange(0.0, width, spacing),
                             indexing="ij")
    points = np.column_stack([rows.ravel(), cols.ravel()])
    points = points[_allowance(cKDTree(disks[:, :2]), disks, points) >= 0.6 * lo]
    if points.shape[0] == 0:
        return none
    trial_radii = np.arange(lo, hi + 1e-9, max(0.03 * lo, 0.5))
    best, best_r = rim_steps_on_grid(full, np.ascontiguousarray(points[:, 0]),
                                     np.ascontiguousarray(points[:, 1]), trial_radii, _DR,
                                     _DC, clip)
    best = best / clip
    added, added_steps = [], []
    while True:
        i = int(np.argmax(best))
        # a grid point's step is that of its best circle without the room test; the search
        # around it can gain a little, never much (0.8)
        if not best[i] >= 0.8 * accept:
            break
        best[i] = -np.inf
        start = (float(points[i, 0]), float(points[i, 1]), float(best_r[i]))
        tree = cKDTree(disks[:, :2])
        near = tree.query_ball_point(start[:2], start[2] + 2.0 * hi + 2.0)
        neighbours = np.ascontiguousarray(disks[near]).reshape(-1, 3)
        fit, step = start, -np.inf
        for grid, span in ((0.05 * start[2], 0.3 * start[2]), (0.02 * start[2],
                                                                0.05 * start[2])):
            offsets = grid * np.arange(-math.ceil(span / grid), math.ceil(span / grid) + 1)
            y, x, r, v = roomy_rim_circle(full, fit[0], fit[1], fit[2], offsets,
                                          grid * np.arange(-2, 3), _DR, _DC, clip,
                                          neighbours, RIM_ROOM, span, lo, hi)
            if not math.isfinite(v):
                break
            fit, step = (y, x, r), v / clip
        if not step >= accept:
            continue
        row, col, r = fit
        if rim_share(full, row, col, r, _h(r), _DR, _DC, RIM_RAY_STEP * clip) < share:
            continue
        margin = r + _h(r)
        if not (margin <= row <= height - 1 - margin and margin <= col <= width - 1 - margin):
            continue
        d = np.hypot(neighbours[:, 0] - row, neighbours[:, 1] - col)
        if np.count_nonzero(d <= RIM_TOUCH * (neighbours[:, 2] + r)) < RIM_CONTACTS:
            continue
        added.append(fit)
        added_steps.append(step)
        disks = np.vstack([disks, [fit]])
        # the grid points this circle leaves no room about are done
        best[np.hypot(points[:, 0] - row, points[:, 1] - col)
             < RIM_ROOM * (r + 0.6 * lo)] = -np.inf
    added = np.array(added, dtype=np.float64).reshape(-1, 3)
    # a doubtful circle goes when a circle added in its place overlaps it by more than a
    # contact would (defaults.DETECT_OVERLAP); otherwise it stays
    keep = np.ones(n, dtype=bool)
    for k in np.flatnonzero(~sure):
        d = np.hypot(added[:, 0] - centers[k, 0], added[:, 1] - centers[k, 1])
        keep[k] = not np.any(d < defaults.DETECT_OVERLAP * (added[:, 2] + radii[k]))
    return keep, added, np.array(added_steps)
