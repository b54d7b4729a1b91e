"""Disks found in a detection image: candidates, then each one measured at its outer edge.

1. **Polarity and foreground.** Disks are made the bright side (``polarity="dark"`` inverts:
   light-field photos, where the disks are darker than the background); the foreground is
   the pixels above Otsu's threshold of the blurred image (``skimage.filters.threshold_otsu``).
2. **Candidates** from two sources, so that neither a weak edge nor a crowded packing hides a
   disk: OpenCV's Hough gradient transform (``cv2.HoughCircles``) and the local maxima of the
   foreground's distance transform (``scipy.ndimage.distance_transform_edt``,
   ``skimage.feature.peak_local_max``). The (polarity, threshold) pair is chosen on an image
   of at most 1500 pixels a side; the disks are then found on the image reduced by an
   integer factor (``cv2.INTER_AREA``) so that the smallest radius is about 16 px, and each
   is measured once more at full resolution from its coarse circle.
3. **Outer edge.** From each candidate centre, rays sample the blurred full-resolution image
   (bilinear; compiled kernels in :mod:`._detect_kernels`). A dim disk (interior below the
   threshold but :data:`DIM_CONTRAST` noise sd above the background beyond its edge) is
   measured with a threshold halfway between the two. A ray that leaves the disk into the
   background (its profile crosses the threshold) gives one edge point: the steepest
   descent of the profile there, moved out past a dark rim if the disk has one (a particle
   image's refraction ring; the disk's edge is the rim's outer side). Rays that run into a
   touching neighbour give none. A circle is fitted to the points with RANSAC (three-point
   circles, refitted to the inliers by algebraic least squares), sub-pixel.
4. **Score and suppression.** A disk's score is the fraction of its rays whose edge point
   lies on the fitted circle; candidates below the score the sensitivity sets are dropped,
   and of two disks overlapping by more than a contact would (centre distance below
   :data:`OVERLAP` times the sum of radii) the higher score stays (non-maximum suppression).
5. **Disks enclosed by neighbours** (:func:`_completed`): where the blur closes the pores of
   a dense packing, a disk's rays run into its neighbours and show no edge; the found
   neighbours give it (a ray's edge is where it enters the neighbour it runs into), and the
   holes the found disks leave in the material are searched for such disks.
6. **Placed on the rim** (:func:`_polished`; photos whose smallest radius is below 32 px):
   each disk moved, within 0.4 r, to where the mean step of the image across its circle
   is largest among the places that leave room for its neighbours.
7. **A second pass judged by the rim step** (:func:`_rim_checked`, :mod:`._rim_pass`): circles
   of the found disks' radii added where the found disks leave room and the image steps
   down across the circle's rim as across theirs (a dim unloaded disk, a shaded one), in
   place of found circles whose rim steps are far below the found population.

Pixel coordinates are ``(row, col)``, 0-based, pixel centres at integers; radii in pixels, at
the disk's edge (where a pixel centre stops being inside the disk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError
from ._detect_kernels import (best_rim_circle, ransac_circle, ray_edges, ray_profiles,
                              rim_step)
from .._validation import check_choice, image_2d

__all__ = [
    "POLARITIES",
    "OVERLAP",
    "FoundDisks",
    "estimate_radius_range",
    "find_disks",
]

#: Which side of the detection image the disks are: ``bright`` (dark background, e.g. the red
#: channel of a PeGS photo), ``dark`` (bright background: light field), ``auto`` (both are
#: tried; the one whose disks score more wins).
POLARITIES = defaults.DETECT_POLARITIES

#: Two found disks whose centres are closer than this times the sum of their radii overlap
#: more than touching disks do: only the higher-scoring one is kept.
OVERLAP = defaults.DETECT_OVERLAP

_N_RAYS = 72
_STEP = 0.5  # sampling step along rays [pixels]
_WORK_RADIUS = 16.0  # candidates are searched on an image where the smallest radius is about this
#: A disk whose interior is below the foreground threshold (an unloaded disk in a dark field)
#: is measured against the background seen beyond its edge when its level exceeds that
#: background by this many noise sd; it must then show its edge on at least
#: :data:`DIM_MIN_SCORE` of its rays (a pore's corner between brighter regions does not).
DIM_CONTRAST = 6.0
DIM_MIN_SCORE = 1.0 / 3.0
#: ... and by at least this fraction of the way from that background to the foreground
#: threshold: a photo's black background, quantized to a few grey levels, shows almost no
#: noise, and a faint glow beside a container's bright edge would pass the noise test
#: (test.jpg: its dim disks lie 0.2-1 of the way, circles in that glow 0-0.02).
DIM_FRACTION = 0.05
#: The material's dimmest level is a level of its own (:func:`_material_floor`) when it lies
#: at least this many times farther above the background than the foreground threshold.
FLOOR_GAP = 1.5
#: Disks seen on fewer than this fraction of their rays and smaller than :data:`RETRY_SMALL`
#: times the typical radius are measured again from the typical radius (:func:`_retried`).
RETRY_SCORE = 0.5
RETRY_SMALL = 0.85
RETRY_START = 0.8
RETRY_KEEP = 0.8
# A disk still seen on fewer than RETRY_SCORE of its rays after the retry and smaller than
# RETRY_SMALL times the smallest of the disks seen on more (their 5th percentile) is not a
# disk of this packing: a circle fitted inside a disk to a fringe, in the pore between
# disks, or along a bright edge of the container (_plausible).
#: Rounds of :func:`_completed` at most (each can add the disks next to those the previous
#: one added, into a crystalline patch whose pores the blur closed; it stops when a round
#: changes nothing).
COMPLETION_ROUNDS = 6
#: A completed disk's interior (within 0.8 r) must be at least this fraction material.
COMPLETE_MATERIAL = 0.8
#: A disk measured again with its neighbours' edges keeps its own circle when the new one
#: lies within this fraction of its radius (centre and radius).
COMPLETE_SAME = 0.1
#: Each disk's centre is placed last where its circle shows the largest step of the image
#: across its rim (:func:`_polished`), within this fraction of its radius of where the rays
#: put it ...
POLISH_SHIFT = 0.4
#: ... and leaving room for its neighbours: centre distances at least this times the sums
#: of the radii (touching disks, the found radii a little small, or a little overlap).
POLISH_ROOM = 0.95
#: ... and only when its step across the rim beats that of the rays' circle by this
#: fraction of the disk-background contrast (a disk the rays placed right keeps its circle).
POLISH_GAIN = 0.1
#: ... and when, measured by the rays from its new centre, at most this fraction fewer of
#: them show their edge on it than on the rays' circle (on a real photo's large disks the
#: step can lock onto a fringe's edge; the rays then disagree).
POLISH_SUPPORT_DROP = 0.1
_COARSE_RADIUS = 16.0  # disks are found on an image where the smallest radius is about this
_ANGLES = np.linspace(0.0, 2.0 * math.pi, _N_RAYS, endpoint=False)
_DR, _DC = np.sin(_ANGLES), np.cos(_ANGLES)


@dataclass(frozen=True)
class FoundDisks:
    """Disks found in a photo by :func:`find_disks`.

    Attributes
    ----------
    centers : (N, 2) ndarray of float64
        ``(row, col)``, 0-based [pixels].
    radii : (N,) ndarray of float64
        At the disk's edge [pixels].
    scores : (N,) ndarray of float64
        Fraction of the rays from the centre whose edge point lies on the fitted circle, in
        ``[0, 1]``: low for disks mostly hidden by neighbours.
    radius_range : (float, float)
        Radii searched [pixels] (given or estimated).
    polarity : {"bright", "dark"}
        Side of the image the disks were found on.
    threshold : float
        Foreground threshold of the (polarity-normalised) detection image [intensity].
    missed_regions : int
        Disk-sized regions of foreground that no found disk covers (see :attr:`warning`).
    candidates : int
        Candidates measured before suppression.
    floor : float
        The material's dimmest level in the polarity-normalised image [intensity]
        (:func:`_material_floor`, or :func:`_dim_level` when the threshold lies above the
        dim material; NaN when not measured).
    floor_background : float
        The background proper below that dim level [intensity] when the floor is the one
        of :func:`_dim_level` (the edges are measured against it), else NaN.
    """

    centers: np.ndarray
    radii: np.ndarray
    scores: np.ndarray
    radius_range: tuple[float, float]
    polarity: str
    threshold: float
    missed_regions: int = 0
    candidates: int = 0
    foreground_fraction: float = field(default=float("nan"))
    covered_fraction: float = field(default=float("nan"))
    floor: float = field(default=float("nan"))
    floor_background: float = field(default=float("nan"))

    @property
    def n(self) -> int:
        """Number of disks found."""
        return int(self.radii.shape[0])

    @property
    def warning(self) -> str | None:
        """One line when the photo plainly holds more disks than were found, else None."""
        if self.missed_regions == 0:
            return None
        return (f"the photo seems to hold more disks than the {self.n} found: "
                f"{self.missed_regions} disk-sized region(s) of foreground are not covered; "
                "try a higher --sensitivity or a wider --radius-range")


def _check_range(radius_range):
    try:
        rmin, rmax = (float(v) for v in radius_range)
    except (TypeError, ValueError):
        raise InputError(f"radius_range must be (min, max) [pixels], got {radius_range!r}"
                         ) from None
    if not (0 < rmin <= rmax and math.isfinite(rmax)):
        raise InputError(f"radius_range must satisfy 0 < min <= max, got {radius_range!r}")
    return rmin, rmax


def _normalised(image: np.ndarray, polarity: str) -> np.ndarray:
    """The image stretched to ``[0, 1]`` between its 0.5 and 99.5 percentiles, disks bright."""
    lo, hi = np.percentile(image, [0.5, 99.5])
    if hi <= lo:
        hi = lo + 1e-9
    out = np.subtract(image, lo, dtype=np.float64)    # in place: no whole-photo temporaries
    out /= hi - lo
    np.clip(out, 0.0, 1.0, out=out)
    if polarity == "dark":
        np.subtract(1.0, out, out=out)
    return out


def _blurred(image: np.ndarray, sigma: float) -> np.ndarray:
    import cv2

    if sigma <= 0:
        return image.astype(np.float32)
    return cv2.GaussianBlur(image.astype(np.float32), (0, 0), sigma)


def _otsu(image: np.ndarray) -> float:
    from skimage.filters import threshold_otsu

    sample = np.ravel(image)[::max(1, int(image.size // 4_000_000))]
    if np.ptp(sample) == 0:
        return float(sample.flat[0])
    return float(threshold_otsu(sample))


def _reduced(image: np.ndarray, factor: int) -> np.ndarray:
    import cv2

    if factor <= 1:
        return image
    height, width = image.shape
    return cv2.resize(image, (max(1, width // factor), max(1, height // factor)),
                      interpolation=cv2.INTER_AREA)


def estimate_radius_range(image: ArrayLike, *, polarity: str = "bright",
                          spread: float = defaults.DETECT_RANGE_SPREAD) -> tuple[float, float]:
    """A radius range for :func:`find_disks` from the photo alone.

    The foreground (Otsu threshold) is reduced to the local maxima of its distance
    transform; in a packing of disks each disk holds one, at about its radius from the
    nearest background (a little more where neighbours crowd it). Their upper quartile ``s``
    (dark fringes make smaller holes and maxima in loaded disks, never larger ones) gives
    ``(s / spread, s * spread)``.

    Parameters
    ----------
    image : (H, W) array_like of float
        Detection image [intensity].
    polarity : {"bright", "dark"}
        Side the disks are on.
    spread : float, optional
        Ratio of the range's ends to the typical radius (> 1).

    Returns
    -------
    (float, float)
        [pixels]

    Raises
    ------
    InputError
        When no disk-like foreground is found.
    """
    image = image_2d("image", image)
    check_choice("polarity", polarity, ("bright", "dark"))
    norm = _normalised(image, polarity)
    factor, work = _estimation_image(norm)
    for threshold in _thresholds(work):
        scale = _typical_radius(work > threshold)
        if scale is not None:
            return _range_around(scale * factor, spread)
    raise InputError("cannot estimate the disks' radius from the photo (no disk-like "
                     "foreground); give --radius-range MIN:MAX [pixels]")


def _estimation_image(norm):
    """``(factor, image)``: the normalised image reduced to at most 1500 pixels a side, blurred."""
    factor = max(1, int(max(norm.shape) // 1500))
    return factor, _blurred(_reduced(norm, factor), 1.0)


def _range_around(scale, spread):
    return (max(2.0, scale / spread), scale * spread)


def _typical_radius(fg):
    """Median of the distance-transform maxima of a foreground mask [its pixels], or None."""
    from scipy import ndimage
    from skimage.feature import peak_local_max

    fg = ndimage.binary_opening(fg, iterations=1)
    dt = ndimage.distance_transform_edt(fg)
    scale = None
    for min_distance in (2, 4, 8, 16, 32, 64):
        peaks = peak_local_max(dt, min_distance=min_distance, threshold_abs=3.0,
                               exclude_border=False)
        if len(peaks) < 3:
            break
        # the upper quartile: dark fringes and shading leave small holes and peaks in the
        # foreground of loaded disks, never larger ones
        scale = float(np.percentile(dt[peaks[:, 0], peaks[:, 1]], 75))
        if min_distance >= 0.8 * scale:
            break
    return scale


def _hough_candidates(work, rmin, rmax, sensitivity):
    """(row, col, r) of OpenCV Hough circles on the reduced, normalised image."""
    import cv2

    gray = np.clip(np.rint(work * 255.0), 0, 255).astype(np.uint8)
    votes = max(5.0, 100.0 * (1.0 - sensitivity) * 0.5)
    found = cv2.HoughCircles(gray, cv2.HOUGH_GRADIENT, 1, max(2.0, 0.5 * rmin),
                             param1=defaults.EDGE_THRESHOLD, param2=votes,
                             minRadius=max(1, int(math.floor(rmin))),
                             maxRadius=int(math.ceil(rmax)))
    if found is None:
        return np.zeros((0, 3))
    found = found.reshape(-1, 3).astype(np.float64)
    return found[:, [1, 0, 2]]


def _distance_candidates(fg, rmin, rmax):
    """(row, col, r) at the local maxima of the foreground's distance transform."""
    from scipy import ndimage
    from skimage.feature import peak_local_max

    dt = ndimage.distance_transform_edt(fg)
    peaks = peak_local_max(dt, min_distance=max(1, int(0.4 * rmin)),
                           threshold_abs=0.5 * rmin, exclude_border=False)
    if len(peaks) == 0:
        return np.zeros((0, 3))
    r = np.clip(dt[peaks[:, 0], peaks[:, 1]], rmin, rmax)
    return np.column_stack([peaks.astype(np.float64), r])


def _ray_edges(image, center, r0, threshold, contrast, rmax, blur, noise=0.0,
               background=-np.inf, floor=np.nan, start_fraction=0.6):
    """Edge points along rays from ``center``, one per ray that leaves the disk into the
    background within ``[0.6 r0, 1.35 r0]`` (:func:`._detect_kernels.ray_edges`): distances
    [pixels] with NaN for rays that do not, the rays' angles, and whether the disk is dim
    (measured against the background beyond its edge, :data:`DIM_CONTRAST`);
    ``(None, angles, False)`` when the centre is not inside a disk."""
    angles = _ANGLES
    s = np.arange(0.45 * r0, min(1.4 * r0, 1.1 * rmax + 3.0 + 3.0 * blur), _STEP)
    row, col = float(center[0]), float(center[1])
    prof = ray_profiles(image, row, col, _DR, _DC, s)
    inner = _median(prof[:, s < 0.65 * r0]) if np.any(s < 0.65 * r0) else prof[:, 0].mean()
    core = _median(ray_profiles(image, row, col, _DR, _DC, np.array([0.25 * r0])))
    local = False
    if inner < threshold and core < threshold:
        # a dim disk (unloaded, in a dark field): its own level against the background
        # seen beyond its edge decides, halfway between them
        outside = prof[:, s > 1.15 * r0]
        if outside.size == 0:
            return None, angles, False
        back = float(np.percentile(outside, 10))
        if min(inner, core) - back < max(DIM_CONTRAST * noise,
                                         DIM_FRACTION * (threshold - back)):
            return None, angles, False
        threshold = 0.5 * (back + min(inner, core))
        background = back
        floor = np.nan
        local = True
    if inner < threshold or core < threshold:  # a disk, not a pore among disks
        return None, angles, False
    start = int(np.searchsorted(s, start_fraction * r0))
    reach = max(2, int(round((2.0 + 2.0 * blur) / _STEP)))
    rim = max(3, int(round(max(3.0 + blur, 0.15 * r0) / _STEP)))
    edges = ray_edges(prof, s, _STEP, start, float(threshold), float(contrast),
                      float(background), reach, rim, float(floor))
    return edges, angles, local


def _median(values: np.ndarray) -> np.floating:
    """``np.median`` of all of ``values`` (the same value, NaN if any is NaN) without its
    general machinery: :func:`_ray_edges` takes two per candidate and pass."""
    a = np.ravel(values)
    half = a.size // 2
    if a.size % 2:
        v = np.partition(a, half)[half]
    else:
        p = np.partition(a, (half - 1, half))
        v = (p[half - 1] + p[half]) / 2.0
    return np.float64(np.nan) if np.isnan(v) or np.isnan(a).any() else v


def _noise(image: np.ndarray) -> float:
    """Robust sd of the pixel noise [intensity]: the median absolute difference of
    horizontal neighbours (on a subsample of rows), scaled to a Gaussian's sd."""
    rows = image[::max(1, image.shape[0] // 400)]
    diff = np.abs(np.diff(rows, axis=1)).ravel()
    return float(1.4826 * np.median(diff) / math.sqrt(2.0)) if diff.size else 0.0


def _fit_circle(center, edges, angles, r0, seed):
    """RANSAC circle through the edge points: ``(row, col, r, inliers)`` or None."""
    ok = np.isfinite(edges)
    if ok.sum() < 6:
        return None
    pts_r = center[0] + np.sin(angles[ok]) * edges[ok]
    pts_c = center[1] + np.cos(angles[ok]) * edges[ok]
    tol = max(1.0, 0.03 * r0)
    row, col, r, inliers = ransac_circle(pts_r, pts_c, tol, 60, seed)
    if not np.all(np.isfinite([row, col, r])) or inliers.sum() < 6:
        return None
    # the inliers must surround the centre, not be one arc of a neighbour
    inl_angles = np.sort(np.arctan2(pts_r[inliers] - row, pts_c[inliers] - col))
    gaps = np.diff(np.concatenate([inl_angles, inl_angles[:1] + 2 * math.pi]))
    if gaps.size and gaps.max() > 1.5 * math.pi:
        return None
    return row, col, r, int(inliers.sum())


def _suppress(disks, scores, overlap):
    """Indices kept by greedy non-maximum suppression (highest score first)."""
    from scipy.spatial import cKDTree

    order = np.argsort(-scores, kind="stable")
    if order.size == 0:
        return order
    tree = cKDTree(disks[:, :2])
    kept = np.zeros(disks.shape[0], dtype=bool)
    rmax = disks[:, 2].max()
    for i in order:
        near = tree.query_ball_point(disks[i, :2], overlap * (disks[i, 2] + rmax))
        clash = False
        for j in near:
            if kept[j]:
                d = math.hypot(disks[i, 0] - disks[j, 0], disks[i, 1] - disks[j, 1])
                if d < overlap * (disks[i, 2] + disks[j, 2]):
                    clash = True
                    break
        if not clash:
            kept[i] = True
    return np.flatnonzero(kept)


def _missed_regions(fg, centers, radii, rmin, factor):
    """Foreground regions left after the found disks are removed that could hold a disk."""
    from scipy import ndimage

    from .g2 import _fill_disks

    rest = fg.copy()
    _fill_disks(rest, centers / factor, radii / factor * 1.1 + 1.0, False)
    # the image's border counts as background: a disk cut by it to less than 0.7 of the
    # smallest radius is not one the photo plainly holds
    dt = ndimage.distance_transform_edt(np.pad(rest, 1))[1:-1, 1:-1]
    big = dt >= 0.7 * rmin / factor
    if not big.any():
        return 0, rest
    labels, n = ndimage.label(big)
    return int(n), rest


def _thresholds(work):
    """Foreground thresholds to try: Otsu's on the whole image, and Otsu's again on the
    pixels below it (when the disks' own dark fringes or shading hold the larger split,
    the background is the lower class of the lower part)."""
    t1 = _otsu(work)
    lower = work[work < t1]
    out = [t1]
    if lower.size > 100 and np.ptp(lower) > 0:
        t0 = _otsu(lower)
        if t0 < t1:
            out.append(t0)
    return out


def _unique_candidates(cands, spacing):
    """One candidate per cell of a grid of ``spacing`` pixels (the first given wins)."""
    if cands.shape[0] == 0:
        return cands
    keys = np.floor(cands[:, :2] / spacing).astype(np.int64)
    _, first = np.unique(keys[:, 0] * 10_000_019 + keys[:, 1], return_index=True)
    return cands[np.sort(first)]


def _agreement(lowest_fg, factor, found):
    """Intersection over union of the found disks and the foreground at the lowest threshold
    tried (on the estimation image, reduced by ``factor``): the disks should cover all the
    material that is not background, and nothing else."""
    from .g2 import _fill_disks

    if found.n == 0:
        return 0.0
    disks = _fill_disks(np.zeros(lowest_fg.shape, bool), (found.centers + 0.5) / factor - 0.5,
                        found.radii / factor, True)
    union = np.count_nonzero(disks | lowest_fg)
    return np.count_nonzero(disks & lowest_fg) / union if union else 0.0


def _material_floor(work, fg, r_work, threshold):
    """The material's dimmest level [intensity]: the 5th percentile of the foreground
    eroded by 0.15 of the smallest radius (the disks' blurred edges left out), NaN when too
    little foreground is left. A disk's interior brighter than this falls to a dim rim band
    before its edge (a detection image in which unloaded material is dim and fringes are
    bright; see :func:`._detect_kernels.ray_edges`). Only a level that stands clear of the
    threshold counts (:data:`FLOOR_GAP`): in a plain dark-field photo the material fades
    into the background and the foreground's dimmest pixels are just the threshold's."""
    from scipy import ndimage

    inner = ndimage.binary_erosion(fg, iterations=max(1, int(round(0.15 * r_work))))
    if np.count_nonzero(inner) < 50 or fg.all():
        return float("nan")
    floor = float(np.percentile(work[inner], 5))
    background = float(np.median(work[~fg]))
    if floor - background < FLOOR_GAP * (threshold - background):
        return float("nan")
    return floor


def _dim_level(work, threshold):
    """``(floor, background)`` [intensity] when the threshold lies above a lower one
    (:func:`_thresholds`) and the pixels between the two form a level of their own, the
    material's dim unloaded parts (the rim band of a disk whose fringes are bright): their
    median, and the median of the pixels below the lower threshold (the background proper);
    ``(nan, nan)`` otherwise. The level counts when it stands :data:`FLOOR_GAP` times as
    far above that background as the lower threshold does."""
    thresholds = _thresholds(work)
    lower = min(thresholds)
    if not 0.5 * (lower + max(thresholds)) < threshold:
        return float("nan"), float("nan")
    between = work[(work > lower) & (work <= threshold)]
    below = work[work <= lower]
    if between.size < 50 or below.size < 50:
        return float("nan"), float("nan")
    floor, background = float(np.median(between)), float(np.median(below))
    if floor - background < FLOOR_GAP * (lower - background):
        return float("nan"), float("nan")
    return floor, background


def _find_at(full, work, factor, threshold, rmin, rmax, sensitivity, polarity, blur, seed):
    from scipy import ndimage

    fg = ndimage.binary_opening(work > threshold, iterations=1)
    floor = _material_floor(work, fg, rmin / factor, threshold)
    wr = (rmin / factor, rmax / factor)
    cands = np.vstack([_distance_candidates(fg, *wr),
                       _hough_candidates(work, *wr, sensitivity)])
    cands = _unique_candidates(cands, max(1.0, 0.3 * wr[0]))
    cands[:, :2] = (cands[:, :2] + 0.5) * factor - 0.5
    cands[:, 2] *= factor
    fgv, bgv = work[fg], work[~fg]
    contrast = (float(np.median(fgv)) - float(np.median(bgv))) if fgv.size and bgv.size else 1.0
    background = float(np.median(bgv)) if bgv.size else 0.0
    floor_background = float("nan")
    if not math.isfinite(floor):
        dim, below = _dim_level(work, threshold)
        if math.isfinite(dim):
            # the disks' rims at a dim level between the two thresholds: edges where the
            # profile falls from it to the background proper
            floor, background, floor_background = dim, below, below
    noise = _noise(full)
    measured, scores = [], []
    min_score = max(0.05, 0.5 * (1.0 - sensitivity))
    from .g2 import _fill_disks

    claimed = np.zeros(work.shape, dtype=bool)  # centres of disks already measured well
    for row, col, r0 in cands:
        wrow, wcol = int(round((row + 0.5) / factor - 0.5)), int(round((col + 0.5) / factor - 0.5))
        if (0 <= wrow < claimed.shape[0] and 0 <= wcol < claimed.shape[1]
                and claimed[wrow, wcol]):
            continue
        center = (row, col)
        fit = None
        for _ in range(2):  # a second pass from the refined centre
            edges, angles, dim = _ray_edges(full, center, r0, threshold, contrast, rmax, blur,
                                            noise, background, floor)
            if edges is None:
                break
            fit = _fit_circle(center, edges, angles, r0, seed)
            if fit is None:
                break
            center, r0 = (fit[0], fit[1]), fit[2]
        if fit is None:
            continue
        row, col, r, n_in = fit
        if not (0.85 * rmin <= r <= 1.15 * rmax):
            continue
        score = n_in / _N_RAYS
        if score < (max(min_score, DIM_MIN_SCORE) if dim else min_score):
            continue
        measured.append((row, col, r))
        scores.append(score)
        if score >= 0.4:
            _fill_disks(claimed, [[(row + 0.5) / factor - 0.5, (col + 0.5) / factor - 0.5]],
                        [0.4 * r / factor], True)
    disks = np.array(measured, dtype=np.float64).reshape(-1, 3)
    scores = np.array(scores, dtype=np.float64)
    keep = _suppress(disks, scores, OVERLAP)
    disks, scores = disks[keep], scores[keep]
    order = np.lexsort((disks[:, 1], disks[:, 0]))
    disks, scores = disks[order], scores[order]
    missed, rest = _missed_regions(fg, disks[:, :2], disks[:, 2], rmin, factor)
    covered = 1.0 - rest.sum() / max(1, fg.sum())
    return FoundDisks(np.ascontiguousarray(disks[:, :2]), np.ascontiguousarray(disks[:, 2]),
                      scores, (float(rmin), float(rmax)), polarity, float(threshold),
                      missed, int(cands.shape[0]), float(fg.mean()), float(covered), floor,
                      floor_background)


def _run(norm, cf, threshold, rmin, rmax, sensitivity, side, blur, seed):
    """:func:`_find_at` on the normalised image reduced by ``cf``, in full-image pixels."""
    small = _reduced(norm, cf)
    full = _blurred(small, blur / cf).astype(np.float64)
    factor = max(1, int((rmin / cf) // _WORK_RADIUS))
    work = _blurred(_reduced(small, factor), max(1.0, blur / (cf * factor)))
    return _scaled(_find_at(full, work, factor, threshold, rmin / cf, rmax / cf, sensitivity,
                            side, blur / cf, seed), cf)


def _scaled(found: FoundDisks, cf: int) -> FoundDisks:
    """Disks found on an image reduced by ``cf`` (``cv2.INTER_AREA``) in full-image pixels."""
    if cf == 1:
        return found
    return replace(found, centers=(found.centers + 0.5) * cf - 0.5, radii=found.radii * cf,
                   radius_range=(found.radius_range[0] * cf, found.radius_range[1] * cf))


def _refined(found: FoundDisks, full: np.ndarray, contrast: float, background: float,
             blur: float, seed: int) -> FoundDisks:
    """Each disk measured again on the full-resolution image from its coarse circle; the
    coarse one is kept when the fine fit fails or lands farther than ``0.1 r`` from it."""
    centers, radii = found.centers.copy(), found.radii.copy()
    rmax = found.radius_range[1]
    noise = _noise(full)
    for k in range(found.n):
        edges, angles, _ = _ray_edges(full, centers[k], radii[k], found.threshold, contrast,
                                      rmax, blur, noise, background, found.floor)
        if edges is None:
            continue
        fit = _fit_circle(centers[k], edges, angles, radii[k], seed)
        if fit is None:
            continue
        row, col, r, _ = fit
        if (math.hypot(row - centers[k, 0], col - centers[k, 1]) <= 0.1 * radii[k]
                and abs(r - radii[k]) <= 0.1 * radii[k]):
            centers[k], radii[k] = (row, col), r
    return replace(found, centers=centers, radii=radii)


def _measured(full, center, r0, found, contrast, background, blur, seed):
    """``(row, col, r, score)`` of the circle measured from ``center`` with the starting
    radius ``r0`` (two passes, as the candidates are), or None."""
    noise = _noise(full)
    fit = None
    for _ in range(2):
        edges, angles, _ = _ray_edges(full, center, r0, found.threshold, contrast,
                                      found.radius_range[1], blur, noise, background,
                                      found.floor, RETRY_START)
        if edges is None:
            return None
        fit = _fit_circle(center, edges, angles, r0, seed)
        if fit is None:
            return None
        center, r0 = (fit[0], fit[1]), fit[2]
    return fit[0], fit[1], fit[2], fit[3] / _N_RAYS


def _retried(found: FoundDisks, full: np.ndarray, contrast: float, background: float,
             blur: float, seed: int) -> FoundDisks:
    """Disks that came out small and weakly seen measured again from their centres with the
    typical radius as the start: a circle fitted to the brighter part of a disk (its rays
    stopped at a dark fringe or a dim half) is replaced by the larger circle found with the
    rays' edges looked for beyond :data:`RETRY_START` of the typical radius (past a dark
    fringe ring inside the disk) when it lies on at least :data:`RETRY_KEEP` as many rays
    and its centre within half the typical radius. Small is below :data:`RETRY_SMALL` of the median radius of the disks seen on
    at least :data:`RETRY_SCORE` of their rays (at least five of them); weakly seen is a score
    below that. Overlaps are then suppressed again."""
    sure = found.scores >= RETRY_SCORE
    if np.count_nonzero(sure) < 5:
        return found
    typical = float(np.median(found.radii[sure]))
    rmin, rmax = found.radius_range
    redo = np.flatnonzero(~sure & (found.radii < RETRY_SMALL * typical))
    if redo.size == 0:
        return found
    centers, radii, scores = found.centers.copy(), found.radii.copy(), found.scores.copy()
    for k in redo:
        fit = _measured(full, centers[k], typical, found, contrast, background, blur, seed)
        if fit is None or not (0.85 * rmin <= fit[2] <= 1.15 * rmax):
            continue
        row, col, r, score = fit
        if (score >= RETRY_KEEP * scores[k] and r > radii[k]
                and math.hypot(row - centers[k, 0], col - centers[k, 1]) <= 0.5 * typical):
            centers[k], radii[k], scores[k] = (row, col), r, score
    disks = np.column_stack([centers, radii])
    keep = _suppress(disks, scores, OVERLAP)
    keep = keep[np.lexsort((disks[keep, 1], disks[keep, 0]))]
    return replace(found, centers=np.ascontiguousarray(centers[keep]),
                   radii=np.ascontiguousarray(radii[keep]), scores=scores[keep])


def find_disks(image: ArrayLike, radius_range: tuple[float, float] | None = None, *,
               sensitivity: float = defaults.DETECT_SENSITIVITY,
               polarity: str = defaults.DETECT_POLARITY,
               blur: float = defaults.DETECT_EDGE_BLUR,
               seed: int = 0) -> FoundDisks:
    """Find the disks of a detection image, each measured at its outer edge.

    Parameters
    ----------
    image : (H, W) array_like of float
        Detection image [intensity]: a channel where the disks stand out from the background
        (:func:`forcetopo.photo.select_channel`; the red channel of a PeGS photo).
    radius_range : (float, float), optional
        Smallest and largest radius [pixels]; default :func:`estimate_radius_range`.
    sensitivity : float, optional
        In ``(0, 1)``: higher accepts disks less of whose edge is seen (the minimum score is
        ``max(0.05, (1 - sensitivity) / 2)``) and weaker Hough circles as candidates.
    polarity : {"auto", "bright", "dark"}, optional
        Side of the image the disks are on (:data:`POLARITIES`).
    blur : float, optional
        Gaussian blur of the image the edges are measured on [pixels].
    seed : int, optional
        Seed of RANSAC's random samples (results are reproducible).

    Returns
    -------
    FoundDisks
        Centres, radii at the edge and scores, sorted by row then column.

    Raises
    ------
    InputError
        Bad ``radius_range``, ``sensitivity``, ``polarity`` or image.
    """
    image = image_2d("image", image)
    check_choice("polarity", polarity, POLARITIES)
    if not (0 < sensitivity < 1):
        raise InputError(f"sensitivity must be in (0, 1), got {sensitivity}")
    if not (math.isfinite(blur) and blur >= 0):
        raise InputError(f"blur must be a finite number >= 0 [pixels], got {blur}")
    if not np.all(np.isfinite(image)):
        raise InputError("image has NaN or infinite pixels")
    given = None if radius_range is None else _check_range(radius_range)
    sides = ("bright", "dark") if polarity == "auto" else (polarity,)
    # every (polarity, threshold) is tried on the estimation image (at most 1500 pixels a
    # side); the one whose disks agree best with the foreground is measured at the scale
    # where the smallest radius is about _COARSE_RADIUS, then refined at full resolution
    best, best_agreement = None, -1.0
    for side in sides:
        norm = _normalised(image, side)
        est_factor, est = _estimation_image(norm)
        thresholds = _thresholds(est)
        lowest_fg = est > min(thresholds)
        for threshold in thresholds:
            if given is None:
                scale = _typical_radius(est > threshold)
                if scale is None:
                    continue
                rmin, rmax = _range_around(scale * est_factor, defaults.DETECT_RANGE_SPREAD)
            else:
                rmin, rmax = given
            cf = max(1, int(rmin // _COARSE_RADIUS))
            trial = est_factor if est_factor > 1 else cf
            found = _run(norm, trial, threshold, rmin, rmax, sensitivity, side, blur, seed)
            agreement = _agreement(lowest_fg, est_factor, found)
            if agreement > best_agreement:
                fg = est > threshold
                levels = ((float(np.median(est[fg])) - float(np.median(est[~fg])),
                           float(np.median(est[~fg])))
                          if fg.any() and not fg.all() else (1.0, 0.0))
                best, best_agreement = (found, trial, cf, norm, levels), agreement
    if best is None:
        raise InputError("cannot estimate the disks' radius from the photo (no disk-like "
                         "foreground); give --radius-range MIN:MAX [pixels]")
    found, trial, cf, norm, (contrast, background) = best
    if cf != trial:
        found = _run(norm, cf, found.threshold, *found.radius_range, sensitivity,
                     found.polarity, blur, seed)
    if math.isfinite(found.floor_background):
        background = found.floor_background
    full = _blurred(norm, blur).astype(np.float64)
    if cf > 1:
        found = _refined(found, full, contrast, background, blur, seed)
    found = _plausible(_retried(found, full, contrast, background, blur, seed), image.shape)
    found = _completed(found, full, contrast, background, blur, seed)
    found = _polished(found, full, contrast, background, blur)
    return _rim_checked(found, full, contrast, background, blur)


def _neighbour_edges(center, disks, reach):
    """Distance along each ray from ``center`` to the first circle of ``disks`` it enters
    ((M, 3) ``row, col, r``) [pixels], NaN where none lies within ``reach``."""
    out = np.full(_N_RAYS, np.nan)
    if disks.shape[0] == 0:
        return out
    rel = disks[:, :2] - np.asarray(center, dtype=np.float64)
    along = _DR[:, None] * rel[None, :, 0] + _DC[:, None] * rel[None, :, 1]
    perp2 = np.sum(rel * rel, axis=1)[None, :] - along * along
    disc = disks[None, :, 2] ** 2 - perp2
    t = along - np.sqrt(np.maximum(disc, 0.0))
    t = np.where((disc > 0) & (t > 0) & (t <= reach), t, np.inf)
    first = t.min(axis=1)
    out[np.isfinite(first)] = first[np.isfinite(first)]
    return out


def _completed(found: FoundDisks, full: np.ndarray, contrast: float, background: float,
               blur: float, seed: int) -> FoundDisks:
    """Disks enclosed by neighbours, found with the neighbours' help.

    In a dense packing a disk touches its neighbours at the sum of the radii, so where the
    blur closes the pores around a disk its rays run into neighbours and give no edge (or
    one on a fringe inside it). Its neighbours, once found, give the edge instead: on each
    ray that shows none, or one beyond the neighbour it runs into, the point where it
    enters that neighbour (:func:`_completion_fit`). Each round measures so

    - the holes the found disks leave in the material (the pixels above the lower of the
      two thresholds, :func:`_thresholds`): the maxima of their distance transform and the
      sites that touch two found disks and overlap none (:func:`_contact_sites`);
    - the weakly seen disks (score below :data:`RETRY_SCORE`) from their own radius, and
      those smaller than :data:`RETRY_SMALL` times the typical radius from the typical one
      with the edges looked for past :data:`RETRY_START` of it (a bright fringe ring inside
      a disk whose rim is dim); the larger circle wins when it lies on
      :data:`RETRY_KEEP` as many rays. A disk keeps its own circle when the new one lies
      within :data:`COMPLETE_SAME` of its radius.

    A circle is kept when its radius lies within 0.85 times the 5th and 1.15 times the 95th
    percentile of the well-seen disks' radii and at least :data:`COMPLETE_MATERIAL` of its
    interior (0.8 r) is material; overlaps are then suppressed (well-seen disks first, then
    by score). Up to :data:`COMPLETION_ROUNDS` rounds (a round can complete the disks next
    to those the last one added). The warning's count of uncovered foreground is made
    again when disks were added or moved.

    Parameters
    ----------
    found : FoundDisks
    full : (H, W) ndarray of float64
        The normalised, blurred detection image at full resolution [intensity].
    contrast, background : float
        Foreground minus background level and the background level [intensity].
    blur : float
        Blur of ``full`` [pixels].
    seed : int
        RANSAC seed.

    Returns
    -------
    FoundDisks
    """
    if found.n < 5:
        return found
    sure = found.scores >= RETRY_SCORE
    seen = found.radii[sure] if np.count_nonzero(sure) >= 5 else found.radii
    typical = float(np.median(seen))
    lo = 0.85 * float(np.percentile(seen, 5))
    hi = 1.15 * float(np.percentile(seen, 95))
    material = full > min(_thresholds(full[::2, ::2]))
    disks, scores = np.column_stack([found.centers, found.radii]), found.scores
    for _ in range(COMPLETION_ROUNDS):
        before = disks
        disks, scores, sure = _completion_round(disks, scores, sure, found, full, material,
                                                (typical, lo, hi), contrast, background,
                                                blur, seed)
        if disks.shape == before.shape and np.array_equal(
                disks[np.lexsort((disks[:, 1], disks[:, 0]))],
                before[np.lexsort((before[:, 1], before[:, 0]))]):
            break
    # a circle added or moved here is held to the image as the found ones are (_plausible):
    # its centre inside the image; the foreground it covers is still seen (a disk the
    # image's border cuts), not counted as missed
    seen = disks
    height, width = full.shape
    inside = ((disks[:, 0] >= -0.5) & (disks[:, 0] <= height - 0.5)
              & (disks[:, 1] >= -0.5) & (disks[:, 1] <= width - 0.5))
    disks, scores = disks[inside], scores[inside]
    order = np.lexsort((disks[:, 1], disks[:, 0]))
    disks, scores = disks[order], scores[order]
    missed = found.missed_regions
    if disks.shape[0] != found.n or not np.array_equal(disks[:, :2], found.centers):
        # the foreground left uncovered counted again with the disks completed
        missed = _uncovered(full, found, seen[:, :2], seen[:, 2])
    return replace(found, centers=np.ascontiguousarray(disks[:, :2]),
                   radii=np.ascontiguousarray(disks[:, 2]), scores=scores,
                   missed_regions=missed)


def _polished(found: FoundDisks, full: np.ndarray, contrast: float, background: float,
              blur: float) -> FoundDisks:
    """Each disk's centre placed where its circle runs along the disk's outer edge.

    The rays' RANSAC circle of a disk in a dense, blurred packing rests on the few rays
    that reach a pore; a fringe's or a neighbour's edge among them moves it by a fifth of
    a radius. Here every disk, the best seen first, is moved to the centre (on a grid of
    0.08 r, then 0.04 r, within :data:`POLISH_SHIFT` of a radius; radii within 0.08 r of its
    own) where the mean step of the image across its circle (inside minus outside, 1.5 +
    0.02 r px either side, each ray's step clipped to the disk-background ``contrast``;
    :func:`._detect_kernels.rim_step`) is largest, among the places that leave room for
    its neighbours as they stand (:data:`POLISH_ROOM`: the geometry of touching disks,
    not a brightness threshold). Along a touching neighbour the step is zero wherever the
    circle lies, so only the pores place it. The radius is then measured again from the
    new centre, the median of the rays' edge points (:func:`_ray_edges`), when at least six
    rays show one within 0.15 r of the circle's; the best step's own radius is smaller
    than the edge (the step across a contact is cut short on the neighbour's side).
    A disk moves only when the step beats that of the rays' circle by
    :data:`POLISH_GAIN` of the contrast and the rays from the new centre still see its edge
    (:data:`POLISH_SUPPORT_DROP`). Only photos whose smallest radius is below
    ``2 * _COARSE_RADIUS`` (32 px, measured at full resolution throughout) are treated:
    there a blur of 1-2 px is a tenth of a radius and closes the pores; on test.jpg's
    125 px disks the step moved 8 of 179 disks (5 nearer PeGS2's centres, 2 farther, one
    spurious circle) and the solver's median R^2 fell (0.912 to 0.897), so larger disks
    keep the rays' circles.

    Parameters
    ----------
    found : FoundDisks
    full : (H, W) ndarray of float64
        The normalised, blurred detection image at full resolution [intensity].
    contrast, background : float
        Foreground minus background level and the background level [intensity].
    blur : float
        Blur of ``full`` [pixels].

    Returns
    -------
    FoundDisks
        The same disks, centres and radii moved, sorted by row then column.
    """
    from scipy.spatial import cKDTree

    if found.n == 0 or found.radius_range[0] >= 2.0 * _COARSE_RADIUS:
        return found
    centers, radii = found.centers.copy(), found.radii.copy()
    tree = cKDTree(found.centers)
    rmax = float(radii.max())
    noise = _noise(full)
    clip = max(float(contrast), 1e-6)
    for k in np.argsort(-found.scores, kind="stable"):
        r = float(radii[k])
        near = [j for j in tree.query_ball_point(found.centers[k], 2.0 * (r + rmax) + 2.0)
                if j != k]
        neighbours = np.ascontiguousarray(np.column_stack([centers[near], radii[near]]))
        h = 1.5 + 0.02 * r
        row, col = float(centers[k, 0]), float(centers[k, 1])
        fit = (row, col, r)
        base = rim_step(full, row, col, r, h, _DR, _DC, clip)
        best = base
        for step, span in ((0.08 * r, POLISH_SHIFT * r), (0.04 * r, 0.08 * r)):
            offsets = step * np.arange(-math.ceil(span / step), math.ceil(span / step) + 1)
            dradii = 0.5 * step * np.arange(-2, 3)
            y, x, rr, v = best_rim_circle(full, fit[0], fit[1], fit[2], offsets, dradii, h,
                                          _DR, _DC, clip, neighbours.reshape(-1, 3),
                                          POLISH_ROOM, span)
            if math.hypot(y - row, x - col) <= POLISH_SHIFT * r:
                fit, best = (y, x, rr), v
        if best - base < POLISH_GAIN * clip:
            continue  # the rays' circle is as good as any: kept as it is
        new_r, support = _ray_support(full, fit[:2], fit[2], found, contrast, background,
                                      blur, noise)
        before = _ray_support(full, (row, col), r, found, contrast, background, blur, noise)[1]
        if support < before - POLISH_SUPPORT_DROP:
            continue  # far fewer of the rays' own edge points on it: the rays' circle stays
        centers[k], radii[k] = fit[:2], new_r
    order = np.lexsort((centers[:, 1], centers[:, 0]))
    return replace(found, centers=np.ascontiguousarray(centers[order]),
                   radii=np.ascontiguousarray(radii[order]), scores=found.scores[order])


def _rim_checked(found: FoundDisks, full: np.ndarray, contrast: float, background: float,
                 blur: float) -> FoundDisks:
    """The found disks judged by the step of the image across their rims, and disks added
    where the found ones leave room for a circle whose rim steps down as theirs do
    (:func:`._rim_pass.rim_pass`). A circle added is scored as the found ones are (the
    fraction of its rays whose edge point lies on it); the warning's count of uncovered
    foreground is lowered by the regions the added circles cover.

    Parameters
    ----------
    found : FoundDisks
    full : (H, W) ndarray of float64
        The normalised, blurred detection image at full resolution [intensity].
    contrast, background : float
        Foreground minus background level and the background level [intensity].
    blur : float
        Blur of ``full`` [pixels].

    Returns
    -------
    FoundDisks
        Sorted by row then column.
    """
    from ._rim_pass import rim_pass

    keep, added, _ = rim_pass(full, found.centers, found.radii, contrast)
    if keep.all() and added.shape[0] == 0:
        return found
    noise = _noise(full)
    new_scores = np.array([_ray_support(full, (a[0], a[1]), a[2], found, contrast,
                                        background, blur, noise)[1] for a in added])
    centers = np.vstack([found.centers[keep], added[:, :2]])
    radii = np.concatenate([found.radii[keep], added[:, 2]])
    scores = np.concatenate([found.scores[keep], new_scores])
    order = np.lexsort((centers[:, 1], centers[:, 0]))
    centers, radii, scores = centers[order], radii[order], scores[order]
    missed = found.missed_regions
    if missed and added.shape[0]:
        # the regions the added circles cover are no longer missed (counted with the found
        # circles all kept, as the count before was: it also knew the circles centred
        # outside the image that `_plausible` dropped)
        before = _uncovered(full, found, found.centers, found.radii)
        after = _uncovered(full, found, np.vstack([found.centers, added[:, :2]]),
                           np.concatenate([found.radii, added[:, 2]]))
        missed = max(0, missed - max(0, before - after))
    return replace(found, centers=np.ascontiguousarray(centers),
                   radii=np.ascontiguousarray(radii), scores=scores, missed_regions=missed)


def _ray_support(full, center, r, found, contrast, background, blur, noise):
    """``(radius, support)`` of the circle about ``center`` measured by the rays
    (:func:`_ray_edges`, started at ``r``): the median of their edge points when at least
    six rays show one within 0.15 r of ``r`` (else ``r``), and the fraction of the rays
    whose edge lies within ``max(1, 0.03 r)`` px of that radius."""
    edges, _, _ = _ray_edges(full, center, r, found.threshold, contrast,
                             found.radius_range[1], blur, noise, background, found.floor)
    if edges is None:
        return r, 0.0
    seen = edges[np.isfinite(edges)]
    if seen.size >= 6 and abs(float(np.median(seen)) - r) <= 0.15 * r:
        r = float(np.median(seen))
    return r, float(np.count_nonzero(np.abs(seen - r) <= max(1.0, 0.03 * r))) / _N_RAYS


def _uncovered(full, found, centers, radii):
    """Disk-sized regions of the foreground of ``full`` (the normalised, blurred image at
    full resolution; the threshold and radius range of ``found``) that the disks
    ``centers``, ``radii`` [pixels] leave uncovered (:func:`_missed_regions`)."""
    from scipy import ndimage

    rmin = found.radius_range[0]
    factor = max(1, int(rmin // _WORK_RADIUS))
    fg = ndimage.binary_opening(_reduced(full.astype(np.float32), factor)
                                > found.threshold, iterations=1)
    return _missed_regions(fg, np.asarray(centers, float), np.asarray(radii, float),
                           rmin, factor)[0]


def _material_fraction(material, center, r):
    """Fraction of the pixels within ``r`` of ``center`` that are material (0 if none)."""
    height, width = material.shape
    r0, r1 = max(int(math.ceil(center[0] - r)), 0), min(int(math.floor(center[0] + r)), height - 1)
    c0, c1 = max(int(math.ceil(center[1] - r)), 0), min(int(math.floor(center[1] + r)), width - 1)
    if r0 > r1 or c0 > c1:
        return 0.0
    rows = np.arange(r0, r1 + 1)[:, None] - center[0]
    cols = np.arange(c0, c1 + 1)[None, :] - center[1]
    inside = rows * rows + cols * cols <= r * r
    return float(material[r0:r1 + 1, c0:c1 + 1][inside].mean()) if inside.any() else 0.0


def _contact_sites(disks, radius, material):
    """Centres ``(row, col)`` of the circles of ``radius`` that touch two of ``disks`` (at the
    sums of the radii) and overlap none of them, over material (:data:`COMPLETE_MATERIAL`
    of the pixels within 0.8 of the radius): where a disk of a dense packing that was not
    found would sit among found neighbours."""
    from scipy.spatial import cKDTree

    if disks.shape[0] < 2:
        return np.zeros((0, 2))
    tree = cKDTree(disks[:, :2])
    rmax = float(disks[:, 2].max())
    pairs = tree.query_pairs(2.0 * rmax + 2.0 * radius, output_type="ndarray")
    if pairs.size == 0:
        return np.zeros((0, 2))
    ci, cj = disks[pairs[:, 0], :2], disks[pairs[:, 1], :2]
    a, b = disks[pairs[:, 0], 2] + radius, disks[pairs[:, 1], 2] + radius
    d = np.linalg.norm(cj - ci, axis=1)
    ok = (d > 1e-9) & (d < a + b) & (d > np.abs(a - b))
    ci, cj, a, b, d = ci[ok], cj[ok], a[ok], b[ok], d[ok]
    along = (a * a - b * b + d * d) / (2.0 * d)
    h = np.sqrt(np.maximum(a * a - along * along, 0.0))
    u = (cj - ci) / d[:, None]
    normal = np.column_stack([-u[:, 1], u[:, 0]])
    base = ci + along[:, None] * u
    sites = np.vstack([base + h[:, None] * normal, base - h[:, None] * normal])
    height, width = material.shape
    sites = sites[(sites[:, 0] >= 0) & (sites[:, 0] <= height - 1)
                  & (sites[:, 1] >= 0) & (sites[:, 1] <= width - 1)]
    if sites.shape[0] == 0:
        return sites
    sites = _unique_candidates(sites, max(1.0, 0.3 * radius))
    # overlapping no disk by more than a tenth of the contact distance
    nearest = tree.query_ball_point(sites, rmax + radius)
    free = [all(math.hypot(p[0] - disks[j, 0], p[1] - disks[j, 1])
                >= 0.9 * (radius + disks[j, 2]) for j in near)
            for p, near in zip(sites, nearest)]
    sites = sites[np.array(free, dtype=bool)]
    keep = [_material_fraction(material, p, 0.8 * radius) >= COMPLETE_MATERIAL for p in sites]
    return sites[np.array(keep, dtype=bool)].reshape(-1, 2)


def _completion_fit(full, center, r0, start, disks, tree, rmax, levels):
    """``(row, col, r, score)`` of the circle through the edge points of the rays from
    ``center`` and, on the rays that show none, the points where they enter a neighbour
    (one of ``disks`` that overlaps the circle less than a contact would); two passes (the
    second from the refined centre), or None."""
    threshold, contrast, background, floor, blur, noise, seed = levels
    fit = None
    for _ in range(2):
        near = [j for j in tree.query_ball_point(center, 1.5 * r0 + rmax)
                if math.hypot(disks[j, 0] - center[0], disks[j, 1] - center[1])
                >= OVERLAP * (r0 + disks[j, 2])]
        edges, _, _ = _ray_edges(full, center, r0, threshold, contrast, rmax, blur, noise,
                                 background, floor, start)
        virtual = _neighbour_edges(center, disks[near], 1.4 * r0)
        if edges is None:
            edges = np.full(_N_RAYS, np.nan)
        # a ray's own edge unless it lies beyond the neighbour it runs into
        edges = np.where(np.isfinite(virtual) & ~(edges <= virtual + 1.0), virtual, edges)
        fit = _fit_circle(center, edges, _ANGLES, r0, seed)
        if fit is None:
            return None
        center, r0 = (fit[0], fit[1]), fit[2]
    return fit[0], fit[1], fit[2], fit[3] / _N_RAYS


def _completion_round(disks, scores, sure, found, full, material, radii, contrast,
                      background, blur, seed):
    """One round of :func:`_completed`: ``(disks, scores, sure)`` after it."""
    from scipy import ndimage
    from scipy.spatial import cKDTree
    from skimage.feature import peak_local_max

    from .g2 import _fill_disks

    typical, lo, hi = radii
    free = _fill_disks(material.copy(), disks[:, :2], disks[:, 2] + 0.5, False)
    dt = ndimage.distance_transform_edt(np.pad(free, 1))[1:-1, 1:-1]
    peaks = peak_local_max(dt, min_distance=max(1, int(0.5 * typical)),
                           threshold_abs=0.6 * lo, exclude_border=False)
    tree = cKDTree(disks[:, :2])
    noise = _noise(full)
    levels = (found.threshold, contrast, background, found.floor, blur, noise, seed)

    def measure(center, r0, start=0.6):
        fit = _completion_fit(full, center, r0, start, disks, tree, hi, levels)
        if fit is None or not (lo <= fit[2] <= hi):
            return None
        if _material_fraction(material, fit[:2], 0.8 * fit[2]) < COMPLETE_MATERIAL:
            return None
        return fit

    out, replaced = [], set()
    holes = np.vstack([peaks.reshape(-1, 2).astype(np.float64),
                       _contact_sites(disks, typical, material)])
    for row, col in holes:
        fit = measure((row, col), typical)
        if fit is not None:
            out.append(fit)
    small = disks[:, 2] < RETRY_SMALL * typical
    for k in np.flatnonzero(~sure | small):
        center = (float(disks[k, 0]), float(disks[k, 1]))
        own = measure(center, float(disks[k, 2])) if not sure[k] else None
        # a small disk measured again from the typical radius, its edges looked for past a
        # dark fringe ring inside (as _retried): the larger circle wins when it lies on
        # nearly as many rays
        big = measure(center, typical, RETRY_START) if small[k] else None
        base = own[3] if own is not None else (scores[k] if sure[k] else 0.0)
        if big is not None and big[2] > disks[k, 2] and big[3] >= RETRY_KEEP * base:
            own = big
        if own is None or (math.hypot(own[0] - center[0], own[1] - center[1])
                           <= COMPLETE_SAME * disks[k, 2]
                           and abs(own[2] - disks[k, 2]) <= COMPLETE_SAME * disks[k, 2]):
            continue  # the disk as measured from its own rays stays
        replaced.add(k)
        out.append(own)
    kept = np.array([k for k in range(disks.shape[0]) if k not in replaced], dtype=np.int64)
    out = np.array(out, dtype=np.float64).reshape(-1, 4)
    all_disks = np.vstack([disks[kept], out[:, :3]])
    all_scores = np.concatenate([scores[kept], out[:, 3]])
    all_sure = np.concatenate([sure[kept], np.zeros(len(out), bool)])
    # the well-seen disks first, then the others by their score
    keep = _suppress(all_disks, all_scores + all_sure, OVERLAP)
    return all_disks[keep], all_scores[keep], all_sure[keep]


def _plausible(found: FoundDisks, shape: tuple[int, int]) -> FoundDisks:
    """The found disks without those that are not disks of the photo's packing: a centre
    outside the image (a circle fitted to an arc along its border), and a disk seen on fewer
    than :data:`RETRY_SCORE` of its rays and smaller than :data:`RETRY_SMALL` times the 5th
    percentile of the radii of the disks seen on more (at least five of them)."""
    keep = ((found.centers[:, 0] >= -0.5) & (found.centers[:, 0] <= shape[0] - 0.5)
            & (found.centers[:, 1] >= -0.5) & (found.centers[:, 1] <= shape[1] - 0.5))
    sure = found.scores >= RETRY_SCORE
    if np.count_nonzero(sure) >= 5:
        smallest = float(np.percentile(found.radii[sure], 5))
        keep &= sure | (found.radii >= RETRY_SMALL * smallest)
    if keep.all():
        return found
    return replace(found, centers=np.ascontiguousarray(found.centers[keep]),
                   radii=np.ascontiguousarray(found.radii[keep]), scores=found.scores[keep])



def find_photo_disks(path, image: ArrayLike, radius_range: tuple[float, float] | None,
                     sensitivity: float, channel: str) -> FoundDisks:
    """:func:`find_disks` on ``channel`` of the photo ``path``, its failures (bad options, no
    disk found) as one-line :class:`InputError` naming the photo and the fix; the commands
    that find disks in a photo (``analyze``, ``solve``) share these messages."""
    try:
        found = find_disks(image, radius_range, sensitivity=sensitivity)
    except InputError as exc:
        raise InputError(f"{path}: {exc}, or give the disks as centers= (a CSV x,y,r "
                         "[pixels])") from None
    if found.n == 0:
        raise InputError(f"{path}: no disks found in the {channel} channel; give "
                         "detect_channel= (the channel where the disks stand out; PeGS "
                         "photos: red), radius_range= MIN:MAX [pixels], a higher "
                         "sensitivity= or centers=")
    return found
