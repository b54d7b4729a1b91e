"""Container walls of a photo: straight edges found from the disks and the photo, or given.

A wall is a line segment ``(row0, col0) -> (row1, col1)`` [pixels, 0-based] with a unit
**inward normal** (pointing into the container, towards the disks); :class:`Wall` is what
the contact finder (:func:`forcetopo.photo.photo_contacts`) and an overlay draw.

Found (:func:`find_walls`), in three steps (``docs/contacts.md``):

1. **Support lines of the packing.** For each outward direction ``u`` (every
   ``step_deg``), the disks whose outer tangent lines ``c . u + r`` lie within
   ``tolerance`` mean radii of the outermost one rest against a common straight line of
   normal ``u``. Directions where at least ``min_disks`` disks do, and more than in the
   neighbouring directions, and at least three times the median over all directions (what a
   curved free surface has on a line by chance), are candidate walls. Disks that rest on a
   straight container edge line up on it whatever their sizes; a free surface does not,
   except by chance.
2. **Line fit.** The direction is refined by a RANSAC line fit
   (:func:`skimage.measure.ransac` with :class:`skimage.measure.LineModelND`) through the
   supporting disks' tangent points, and the wall put at the outermost tangent line of that
   direction (disks sitting in the grooves of a wall made of disks reach further out than
   those resting on top of them).
3. **Evidence from the photo.** A candidate is kept when the photo shows a straight edge
   along it (OpenCV's probabilistic Hough transform of the Canny edges outside the disks:
   a drawn container), or when at least two, and at least half, of its loaded disks push on
   it (two suffice on a row of ten times the median count of disks on a line) (rim evidence :meth:`forcetopo.photo.EvidenceMap.rim_evidence` of at least
   ``WALL_EVIDENCE`` within 25 degrees of its normal) and no other candidate's normal lies
   within 20 degrees of its own (support lines that close are facets of a curved free
   surface, such as the top of a pile; a container's walls meet at corners). A free pile
   surface or the unloaded side of a sample passes neither test.

Given (:func:`walls_from_pixels`, for a ``--walls`` option): ``top=R,bottom=R,left=C,
right=C`` for axis-aligned walls (rows and columns in pixels, any subset), or segments
``r0,c0,r1,c1;r0,c0,r1,c1;...``, each wall's inward side facing the centroid of all
segment end points (right for a convex container such as a box or a hopper) or a given
``inside`` point.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ... import defaults
from ...errors import InputError

__all__ = ["Wall", "find_walls", "walls_from_pixels"]

#: A wall holds at least this many times the median count of disks on a support line.
_CHANCE_FACTOR = 3.0
#: A disk pushes on a candidate wall when its rim within this angle [degrees] of the wall's
#: normal is loaded (narrower than the contact scan, so a neighbour's contact beside it does
#: not count).
_CONFIRM_DEG = 25.0
#: Support lines whose normals are this close [degrees] are facets of a curved surface (a
#: container's walls meet at corners): the rim loads alone do not make them walls.
_FACET_DEG = 20.0
#: A support line holding at least this many times the median count of disks on a line is a
#: straight row no free surface makes by chance: two disks pushing on it confirm it, however
#: many of its loaded disks carry their loads along it (a loose packing's row on its wall).
_ROW_FACTOR = 10.0


@dataclass(frozen=True)
class Wall:
    """A straight container edge.

    Attributes
    ----------
    p0, p1 : (float, float)
        End points ``(row, col)`` [pixels, 0-based].
    normal : (float, float)
        Unit normal ``(d_row, d_col)`` pointing into the container.
    source : str
        ``"given"``, ``"edge"`` (a straight edge in the photo) or ``"load"`` (the rim
        loads of the disks resting on it).
    """

    p0: tuple[float, float]
    p1: tuple[float, float]
    normal: tuple[float, float]
    source: str = "given"

    def distance(self, points: ArrayLike) -> np.ndarray:
        """Signed distance [pixels] of ``(row, col)`` points from the wall's line, positive
        inside."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        return (p - np.asarray(self.p0)) @ np.asarray(self.normal)

    def along(self, points: ArrayLike) -> np.ndarray:
        """Position of the points' projections along the segment [pixels], 0 at ``p0`` and
        :attr:`length` at ``p1``."""
        p = np.asarray(points, dtype=float).reshape(-1, 2)
        d = np.asarray(self.p1) - np.asarray(self.p0)
        return (p - np.asarray(self.p0)) @ (d / max(self.length, 1e-12))

    def as_dict(self) -> dict:
        """The wall as plain numbers, as ``solve.json`` and ``detect.json`` record it."""
        return {"p0": list(self.p0), "p1": list(self.p1), "normal": list(self.normal),
                "source": self.source}

    @property
    def length(self) -> float:
        """Segment length [pixels]."""
        return float(math.hypot(self.p1[0] - self.p0[0], self.p1[1] - self.p0[1]))

    @property
    def contact_angle(self) -> float:
        """Direction [rad] from a disk's centre to its contact point on this wall (image
        coordinates x = column, y = row, y down): the outward normal."""
        return math.atan2(-self.normal[0], -self.normal[1])


def _wall(p0, p1, inside, source) -> Wall:
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    d = p1 - p0
    length = float(np.hypot(*d))
    if not length > 0:
        raise InputError(f"a wall needs two distinct end points, got {tuple(p0)} twice")
    n = np.array([-d[1], d[0]]) / length
    if (np.asarray(inside, dtype=float) - p0) @ n < 0:
        n = -n
    return Wall((float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                (float(n[0]), float(n[1])), source)


_SIDES = ("top", "bottom", "left", "right")
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"


def walls_from_pixels(spec: str, *, shape: tuple[int, int] | None = None,
                      inside: ArrayLike | None = None) -> list[Wall]:
    """Walls from a text spec in pixels (``--walls``).

    Parameters
    ----------
    spec : str
        Either axis-aligned walls ``"top=R,bottom=R,left=C,right=C"`` (any subset; ``top``
        and ``bottom`` are rows, ``left`` and ``right`` columns, 0-based pixels) or segments
        ``"r0,c0,r1,c1;r0,c0,r1,c1;..."`` (rows and columns of the end points).
    shape : (H, W), optional
        Image size: axis-aligned walls span it (or, without it, the span between the other
        given walls, else 0 to 10^6 pixels).
    inside : (row, col), optional
        A point inside the container, which the inward normals face; default the centroid of
        the segments' end points (axis-aligned walls always face the inside of the box).

    Returns
    -------
    list of Wall
    """
    text = str(spec).strip()
    if not text:
        raise InputError("walls spec is empty; give e.g. 'top=12,bottom=790,left=8,"
                         "right=890' or 'r0,c0,r1,c1;...' in pixels")
    if "=" in text:
        return _axis_walls(text, shape)
    return _segment_walls(text, inside)


def _axis_walls(text: str, shape) -> list[Wall]:
    given: dict[str, float] = {}
    for item in text.split(","):
        key, _, value = item.partition("=")
        key = key.strip().lower()
        if key not in _SIDES or not re.fullmatch(_NUMBER, value.strip()):
            raise InputError(f"bad wall {item.strip()!r}: use top=ROW, bottom=ROW, left=COL, "
                             "right=COL in pixels, e.g. 'top=12,bottom=790,left=8,right=890'")
        if key in given:
            raise InputError(f"wall {key!r} given twice in the walls spec")
        given[key] = float(value)
    if "top" in given and "bottom" in given and given["top"] >= given["bottom"]:
        raise InputError(f"top wall (row {given['top']:g}) must be above the bottom wall "
                         f"(row {given['bottom']:g})")
    if "left" in given and "right" in given and given["left"] >= given["right"]:
        raise InputError(f"left wall (column {given['left']:g}) must be left of the right "
                         f"wall (column {given['right']:g})")
    height, width = (float(shape[0] - 1), float(shape[1] - 1)) if shape is not None \
        else (1e6, 1e6)
    r_lo, r_hi = given.get("top", 0.0), given.get("bottom", height)
    c_lo, c_hi = given.get("left", 0.0), given.get("right", width)
    centre = ((r_lo + r_hi) / 2, (c_lo + c_hi) / 2)
    walls = []
    for side in _SIDES:
        if side not in given:
            continue
        v = given[side]
        if side in ("top", "bottom"):
            p0, p1 = (v, c_lo), (v, c_hi)
            inside = (v + (1.0 if side == "top" else -1.0), centre[1])
        else:
            p0, p1 = (r_lo, v), (r_hi, v)
            inside = (centre[0], v + (1.0 if side == "left" else -1.0))
        walls.append(_wall(p0, p1, inside, "given"))
    return walls


def _segment_walls(text: str, inside) -> list[Wall]:
    ends = []
    for item in text.split(";"):
        if not item.strip():
            continue
        parts = [p.strip() for p in item.split(",")]
        if len(parts) != 4 or not all(re.fullmatch(_NUMBER, p) for p in parts):
            raise InputError(f"bad wall segment {item.strip()!r}: use r0,c0,r1,c1 (pixels), "
                             "segments separated by ';'")
        v = [float(p) for p in parts]
        ends.append(((v[0], v[1]), (v[2], v[3])))
    if not ends:
        raise InputError("walls spec holds no segment; use r0,c0,r1,c1;... in pixels")
    if inside is None:
        inside = np.mean(np.asarray(ends, dtype=float).reshape(-1, 2), axis=0)
    inside = np.asarray(inside, dtype=float).ravel()
    if inside.shape != (2,) or not np.isfinite(inside).all():
        raise InputError("inside must be one finite (row, col) point [pixels]")
    walls = [_wall(p0, p1, inside, "given") for p0, p1 in ends]
    for w in walls:
        if abs(w.distance(inside)[0]) < 1e-9:
            raise InputError(f"the inside point {tuple(inside)} lies on the wall "
                             f"{w.p0}-{w.p1}; give an inside point off every wall")
    return walls


# ----------------------------------------------------------------------------- found


def _support_counts(centers, radii, angles, tol):
    """For each outward direction: the outermost tangent-line offset and which disks reach
    within ``tol`` of it."""
    u = np.column_stack([np.sin(angles), np.cos(angles)])  # (row, col) of x = cos, y = sin
    reach = centers @ u.T + radii[:, None]  # (N, A)
    top = reach.max(axis=0)
    near = reach >= top[None, :] - tol
    return top, near


def _edge_segments(intensity, centers, radii, min_length):
    """Straight edges of the photo outside the disks: OpenCV probabilistic Hough lines of
    Canny edges; rows ``(r0, c0, r1, c1)``."""
    import cv2

    img = np.clip(intensity, 0.0, 1.0)
    lo, hi = np.percentile(img, [1, 99])
    img8 = np.clip((img - lo) / max(hi - lo, 1e-9) * 255, 0, 255).astype(np.uint8)
    img8 = cv2.GaussianBlur(img8, (0, 0), 1.5)
    edges = cv2.Canny(img8, 30, 90)
    mask = np.zeros(edges.shape, np.uint8)
    for (r, c), rad in zip(centers, radii):
        cv2.circle(mask, (int(round(c)), int(round(r))), int(math.ceil(rad + 3)), 1, -1)
    edges[mask > 0] = 0
    lines = cv2.HoughLinesP(edges, 1, math.pi / 360, threshold=int(max(20, min_length / 2)),
                            minLineLength=int(min_length), maxLineGap=int(max(3, min_length / 8)))
    if lines is None:
        return np.zeros((0, 4))
    seg = lines.reshape(-1, 4).astype(float)  # x0, y0, x1, y1
    return seg[:, [1, 0, 3, 2]]


def _edge_support(segments, normal, offset, lo, hi, r_mean, angle_tol):
    """Length [pixels] of photo edges parallel to the line ``p . normal = offset`` (outward
    ``normal``), lying from ``0.5 r`` inside to ``1.5 r`` outside it, within ``lo..hi``
    along it."""
    if not segments.size:
        return 0.0
    n = np.asarray(normal)
    t = np.array([-n[1], n[0]])
    a, b = segments[:, :2], segments[:, 2:]
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    cos = np.abs(d @ t) / np.maximum(length, 1e-9)
    off_a, off_b = a @ n - offset, b @ n - offset
    ok = (cos >= math.cos(angle_tol)) & (np.minimum(off_a, off_b) > -0.5 * r_mean) \
        & (np.maximum(off_a, off_b) < 1.5 * r_mean)
    s0, s1 = np.minimum(a @ t, b @ t), np.maximum(a @ t, b @ t)
    overlap = np.clip(np.minimum(s1, hi) - np.maximum(s0, lo), 0, None)
    return float(np.sum(overlap[ok]))


def _fit_direction(points, angle):
    """Outward direction of the RANSAC line through the tangent points (the sign of
    ``angle`` kept); ``angle`` itself when there are too few points."""
    from skimage.measure import LineModelND, ransac

    if points.shape[0] < 3:
        return angle
    spread = float(np.ptp(points @ np.array([-math.cos(angle), math.sin(angle)])))
    threshold = max(1.0, 0.02 * spread)
    try:
        model, inliers = ransac(points, LineModelND, min_samples=2,
                                residual_threshold=threshold, max_trials=200, rng=0)
    except Exception:  # degenerate sets: keep the scanned direction
        return angle
    if model is None or inliers is None or inliers.sum() < 3:
        return angle
    # ransac refits the model to all its inliers
    direction = np.asarray(getattr(model, "direction", None) if hasattr(model, "direction")
                           else model.params[1], dtype=float)  # (d_row, d_col)
    fitted = math.atan2(direction[1], -direction[0])  # normal of (d_row, d_col)
    # the normal of the fitted line closest to the scanned outward direction
    best = min((fitted, fitted + math.pi),
               key=lambda a: abs(math.remainder(a - angle, 2 * math.pi)))
    if abs(math.remainder(best - angle, 2 * math.pi)) > math.radians(10):
        return angle
    return math.remainder(best, 2 * math.pi)


def find_walls(intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
               tolerance: float = defaults.WALL_TOLERANCE,
               min_disks: int = defaults.WALL_MIN_DISKS,
               step_deg: float = 0.5, evidence: float = defaults.WALL_EVIDENCE,
               use_edges: bool = True, use_loads: bool = True,
               evidence_map=None) -> list[Wall]:
    """The container's straight edges (module docstring).

    Parameters
    ----------
    intensity : (H, W) array_like of float
        The photoelastic (force) channel, values in ``[0, 1]``.
    centers : (N, 2) array_like
        Disk centres ``(row, col)`` [pixels, 0-based].
    radii : (N,) array_like
        [pixels]
    tolerance : float
        Disks whose outer tangent lines lie within this fraction of the mean radius of the
        outermost one rest on the same line.
    min_disks : int
        Fewest disks on a wall.
    step_deg : float
        Step of the scanned directions [degrees].
    evidence : float
        A disk pushes on the candidate wall when the largest evidence
        (:meth:`forcetopo.photo.EvidenceMap.rim_evidence`) along its rim within 25 degrees
        of the wall's normal reaches this.
    use_edges, use_loads : bool
        Which of the photo's evidence may confirm a wall (straight edges, rim loads).
    evidence_map : EvidenceMap, optional
        The rim evidence of these disks on ``intensity``, if already built (as
        :func:`forcetopo.photo.photo_contacts` takes it); default: built here.

    Returns
    -------
    list of Wall
        Sorted by the direction of their outward normals.
    """
    from ..._validation import image_2d
    from .photo_contacts import EvidenceMap

    image = image_2d("intensity", intensity)
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    if radii.shape != (centers.shape[0],):
        raise InputError(f"{centers.shape[0]} centres but {radii.size} radii")
    if not (math.isfinite(tolerance) and tolerance > 0):
        raise InputError(f"wall tolerance must be > 0 (a fraction of the mean radius), "
                         f"got {tolerance}")
    if int(min_disks) < 2:
        raise InputError(f"min_disks must be >= 2, got {min_disks}")
    if not (0 < step_deg <= 10):
        raise InputError(f"step_deg must be in (0, 10] degrees, got {step_deg}")
    if centers.shape[0] < min_disks or not (use_edges or use_loads):
        return []
    r_mean = float(radii.mean())
    tol = float(tolerance) * r_mean
    angles = np.radians(np.arange(-180.0, 180.0, float(step_deg)))
    _, near = _support_counts(centers, radii, angles, tol)
    count = near.sum(axis=0)
    # local maxima of the count over +-10 degrees (circular), at least min_disks
    half = max(1, int(round(10.0 / step_deg)))
    padded = np.concatenate([count[-half:], count, count[:half]])
    window = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1).max(axis=1)
    # a wall holds far more disks than a free surface has on a line by chance
    least = max(int(min_disks), int(math.ceil(_CHANCE_FACTOR * float(np.median(count)))))
    peaks = np.flatnonzero((count >= least) & (count == window))
    # plateaus: keep the middle of each run of equal maxima
    runs: list[list[int]] = []
    for p in peaks:
        if runs and p - runs[-1][-1] <= 1:
            runs[-1].append(int(p))
        else:
            runs.append([int(p)])
    if len(runs) > 1 and runs[0][0] == 0 and runs[-1][-1] == angles.size - 1:
        runs[0] = runs.pop() + runs[0]
    segments = _edge_segments(image, centers, radii, 2.0 * r_mean) if use_edges \
        else np.zeros((0, 4))
    emap = None
    if use_loads:
        emap = evidence_map if evidence_map is not None else \
            EvidenceMap(image, centers, radii)
        if emap.radii.shape != radii.shape:
            raise InputError("evidence_map was built for other disks")
    walls: list[tuple[float, Wall]] = []
    candidates = [float(angles[run[len(run) // 2]]) for run in runs]
    for run in runs:
        a0 = float(angles[run[len(run) // 2]])
        members = np.flatnonzero(near[:, run[len(run) // 2]])
        u0 = np.array([math.sin(a0), math.cos(a0)])
        tangent_pts = centers[members] + radii[members, None] * u0
        a = _fit_direction(tangent_pts, a0)
        u = np.array([math.sin(a), math.cos(a)])
        reach = centers @ u + radii
        offset = float(reach.max())
        members = np.flatnonzero(reach >= offset - tol)
        if members.size < min_disks:
            continue
        t = np.array([-u[1], u[0]])
        along = centers[members] @ t
        lo, hi = float(along.min() - r_mean), float(along.max() + r_mean)
        source = ""
        if use_edges and _edge_support(segments, u, offset, lo, hi, r_mean,
                                       math.radians(3.0)) >= 0.25 * (hi - lo):
            source = "edge"
        facet = any(0 < abs(math.remainder(a0 - b, 2 * math.pi)) <= math.radians(_FACET_DEG)
                    for b in candidates)
        if not source and use_loads and not facet:
            loaded = [int(k) for k in members if emap.core_mean[k] > emap.loaded_floor[k]]
            pushing = sum(emap.best_rim_angle(k, a, math.radians(_CONFIRM_DEG))[1] >= evidence
                          for k in loaded)
            row = members.size >= _ROW_FACTOR * max(float(np.median(count)), 1.0)
            if pushing >= 2 and (row or pushing >= 0.5 * len(loaded)):
                source = "load"
        if not source:
            continue
        p0 = offset * u + lo * t
        p1 = offset * u + hi * t
        walls.append((a, Wall((float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])),
                              (float(-u[0]), float(-u[1])), source)))
    walls.sort(key=lambda w: w[0])
    return [_clip(w, image.shape, 2.0 * r_mean)
            for w in _join_corners([w for _, w in walls], r_mean)]


def _clip(wall: Wall, shape, margin: float) -> Wall:
    """The part of the segment within ``margin`` pixels of the image (the whole segment if
    none is)."""
    p0, p1 = np.asarray(wall.p0), np.asarray(wall.p1)
    d = p1 - p0
    lo, hi = 0.0, 1.0
    for axis, size in enumerate(shape):
        if abs(d[axis]) < 1e-12:
            continue
        a = (-margin - p0[axis]) / d[axis]
        b = (size - 1.0 + margin - p0[axis]) / d[axis]
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    if hi <= lo:
        return wall
    q0, q1 = p0 + lo * d, p0 + hi * d
    return Wall((float(q0[0]), float(q0[1])), (float(q1[0]), float(q1[1])), wall.normal,
                wall.source)


def _join_corners(walls: list[Wall], r_mean: float) -> list[Wall]:
    """Extend or trim each segment to its neighbours' lines where they meet within a few
    radii of its ends (so the corners of a box or a hopper close)."""
    out = []
    for k, w in enumerate(walls):
        p0, p1 = np.asarray(w.p0), np.asarray(w.p1)
        d = (p1 - p0) / w.length
        ends = [0.0, w.length]
        for m, other in enumerate(walls):
            if m == k:
                continue
            n_o = np.asarray(other.normal)
            denom = d @ n_o
            if abs(denom) < 0.2:  # near parallel
                continue
            s = ((np.asarray(other.p0) - p0) @ n_o) / denom
            if -3 * r_mean <= s <= 0.5 * w.length:
                ends[0] = max(ends[0], s) if s > 0 else min(ends[0], s)
            elif 0.5 * w.length < s <= w.length + 3 * r_mean:
                ends[1] = min(ends[1], s) if s < w.length else max(ends[1], s)
        q0, q1 = p0 + ends[0] * d, p0 + ends[1] * d
        out.append(Wall((float(q0[0]), float(q0[1])), (float(q1[0]), float(q1[1])),
                        w.normal, w.source))
    return out
