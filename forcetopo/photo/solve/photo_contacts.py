"""Contacts of a packing from its geometry and its photo, wall contacts included.

A contact that carries a load concentrates fringes at its point: the Flamant field of a point
load grows like ``1/r`` there, so the squared intensity gradient ``G^2`` near the contact
point is far above the disk's average; a near miss (two disks a pixel apart) or a wall that
does not push shows no such concentration. The **evidence** of a rim point of disk ``k`` is

    e = mean G^2 over the part of disk k within p R_k of the point  /  mean G^2 over disk k

at two scales ``p`` = ``patch`` (0.2 and 0.4 by default), the larger of the two counting:
the small patch sees a contact whose fringes are resolved close to its point (a real
polariscope's bright contact spot), the large one a contact whose innermost fringes a blur
has averaged to a flat grey. A band of ``1.5 + 2 * smooth`` px plus 4 % of the radius
along the rim is left out (the gradient against a neighbour or the background is smoothed
into it, and a radius measured a little too large puts the background there); the patch
reaches at least 3 px beyond that band (small disks). For two disks a gap apart the point is
the middle of the gap, and their edges are taken there. It needs no calibration of the optics
or the field: a ratio of the same photo's gradients
(``G^2`` as :func:`forcetopo.photo.gradient_squared`, after Howell, Behringer and Veje, PRL
82, 5241 (1999) and the contact ``G^2`` test of Daniels, Kollmer and Puckett, Rev. Sci.
Instrum. 88, 051808 (2017)). The evidence is 0 where the patch's mean ``G^2`` is not above
four times the median ``G^2`` of the background between the disks (the noise), and on disks
that show no load: the mean ``G^2`` of their interior (within 0.8 R, clear of the
neighbours' fringes spread over the rim) not above the noise or not above
``(LOAD_CONTRAST * range / R)^2``, an intensity change of ``LOAD_CONTRAST`` (5 %) of the
photo's range (1st to 99th percentile) across the radius.

:func:`photo_contacts`:

- **disk-disk**: pairs whose edges are closer than ``tolerance`` mean radii (the geometry),
  kept when the evidence on **both** disks at the contact point is at least ``evidence``,
  the pair's gap is not far above that of the sure contacts and both disks show a load of
  their own there (beyond one spread of the sure gaps), or when the evidence is faint but
  the gap is as small as theirs, or any evidence when the disks are closer than they are
  (:func:`_confirmed_pairs`: a blur flattens the fringes at a contact, and a near miss
  between loaded disks can show as much ``G^2``); when the sure contacts' gaps spread by
  more than a few floors (``PAIR_SPREAD_FLOOR`` mean radii; centres and radii known to a
  fraction of a pixel or worse) a pair of unsure evidence must also look alike on its two
  rims, as the one Flamant field of a contact does (:func:`_symmetric_rims`); and a pair
  whose brightness along the line between its centres dips between the two rims (free
  rims with unstressed background between them) is a near miss
  (:meth:`EvidenceMap.gap_dip`), while one whose line is bright across its point (one
  stressed region) is a contact with faint evidence a little beyond the near zone, where
  unstressed material has the background's intensity (:meth:`EvidenceMap.dark_level`);
  when the sure pairs' gap lies well above the commonest
  gap of all near pairs, they are mostly near misses and that mode is the contacts' gap
  (:func:`_gap_mode`);
  ``geometry_spreads`` keeps, on request, the pairs within that many spreads of the sure
  contacts' gap without evidence (disks that touch without a load);
- **walls**: a disk whose edge lies within ``wall_tolerance`` mean radii of a wall (and whose
  centre projects onto the segment, give or take its radius) gets one contact at the wall's
  outward normal when the largest evidence along its rim within ``WALL_SCAN_DEG`` of that
  normal reaches ``evidence`` -- more the farther its edge is from the wall's line than the
  sure wall contacts' are, and, unless it is closer to the wall than they are, a load of its
  own facing the wall: a peak of the evidence inside the scan or a rim as bright as a loaded
  contact's grey and not much brighter (:func:`_confirmed_walls`, :func:`_wall_own_load`,
  :meth:`EvidenceMap.rim_level`) -- and no near
  neighbour's contact point lies within ``2 p`` radians of it (``p`` the smallest patch);
  a candidate with neither a peak nor ``evidence`` at the normal itself is kept only where
  it closes its disk's balance, another contact pushing the disk towards the wall
  (:func:`_closes_balance`); on a wall that does not press on its packing
  (:func:`_pressing_wall`) a disk pressed along it (:func:`_pressed_along`) that does not
  close its balance needs more evidence facing the wall than on its mirrored rim facing
  away (:func:`_facing_rim_loaded`): a diametral compression along the wall is symmetric.
  The evidence profile along a loaded rim is too broad to place a contact more finely than
  that; against a flat wall the normal is the contact's direction.

The result is the solver's :class:`forcetopo.photo.solve.packing_fit.ContactList` (``j = -1`` a wall
contact at direction ``angle`` from the centre of ``i``). :func:`match_contacts` scores a
list against a known truth (``docs/contacts.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ... import defaults
from ...errors import InputError
from .disk_fit import ContactList

if TYPE_CHECKING:  # walls.py uses this module's EvidenceMap
    from .walls import Wall

__all__ = ["EvidenceMap", "ContactScore", "photo_contacts", "match_contacts"]

#: Pixels closer to a disk's rim than this plus twice the smoothing of ``G^2`` are left out of
#: its evidence (its anti-aliased edge, and the gradient against a neighbour or the background
#: smoothed into it) [pixels] ...
_RIM_MARGIN = 1.5
#: ... and a further fraction of the radius (the uncertainty of a measured radius, so that the
#: edge of a disk against the background is not taken for a load).
_EDGE_FRACTION = 0.04
#: The patch reaches at least this far [pixels] beyond the left-out rim band.
_PATCH_BEYOND_BAND = 3.0
#: A disk's own load is judged on its interior, within this fraction of its radius (clear of
#: what its neighbours' fringes spread over its rim).
_CORE = 0.8
#: A contact point's ``G^2`` must exceed this many times the background's (the noise).
_NOISE_FACTOR = 4.0
#: Pairs whose evidence is at least this on both disks are sure contacts; their gaps set the
#: gap a contact has in the photo (:func:`_confirmed_pairs`) when there are at least
#: :data:`SURE_PAIRS` of them.
SURE_EVIDENCE = 1.0
SURE_PAIRS = 10
#: Least robust spread of the sure wall contacts' gaps [pixels] (:func:`_confirmed_walls`).
GAP_SPREAD_FLOOR = 0.5
#: Evidence that confirms a pair whose half gap is as small as the sure contacts' (within
#: :data:`GAP_NEAR` spreads of their median); pairs with the full evidence must lie within
#: :data:`GAP_FAR` spreads.
FAINT_EVIDENCE = 0.1
GAP_NEAR = 1.0
GAP_FAR = 3.0
#: Least robust spread of the sure pairs' half gaps, as a fraction of the mean radius (the
#: walls keep :data:`GAP_SPREAD_FLOOR`): 0.1 px at 40 px a radius. A simulation's overlaps,
#: and the near misses beside its contacts, scale with the disks' size in pixels, so a floor
#: fixed in pixels admits twice the near misses at half the resolution; with detected
#: centres the sure pairs' own spread is larger and decides.
PAIR_SPREAD_FLOOR = 0.0025
#: When the sure pairs' half gaps spread by more than this many floors (centres and radii
#: known to a fraction of a pixel or worse), the gap cannot tell a contact from a near miss a
#: fraction of a pixel wide, and a pair of unsure evidence (below :data:`SYMMETRY_EVIDENCE`)
#: that is not closer than the sure pairs must look the same on both rims
#: (:func:`_symmetric_rims`).
SYMMETRY_SPREADS = 2.5
#: Pairs with evidence at least this on both disks need no symmetry test.
SYMMETRY_EVIDENCE = 1.2
#: The rims' levels of a pair may differ by this many times the 95th percentile of the sure
#: pairs' difference (within one spread of their median gap).
SYMMETRY_FACTOR = 1.5
#: A pair whose line between centres, within :data:`DIP_SEARCH` px of its contact point,
#: falls below this fraction of the lower of its two sides' brightness is a near miss
#: (:meth:`EvidenceMap.gap_dip`): brightness ``|I - unloaded|``, the two sides' largest
#: within :data:`DIP_REACH` px of the point.
DIP_FRACTION = 0.5
DIP_SEARCH = 2.0
DIP_REACH = 4.0
#: The photo is smoothed by a Gaussian of this sd [pixels] for the dip: a contact's own
#: fringes, resolved without blur, cross the line as dark lines a pixel apart; smoothed
#: they are a grey, as a camera's blur leaves them.
DIP_SMOOTH = 1.0
#: A pair within :data:`GAP_BRIGHT` spreads of the sure pairs' median half gap, with at
#: least :data:`FAINT_EVIDENCE` on both disks and like rims, whose line between centres
#: dips by at most this fraction (bright across its point: one stressed region, not two
#: free rims) is a contact (:func:`photo_contacts`).
DIP_BRIGHT = 0.2
GAP_BRIGHT = 2.0
#: ... only where unstressed material looks like the background, as in an ideal polariscope
#: (:meth:`EvidenceMap.dark_level` at most this): where the disks' darkest parts stay far
#: from the background's intensity (grey or textured disks), brightness along the line does
#: not measure stress.
BRIGHT_DARK_LEVEL = 0.25
#: A pair closer than the sure pairs' median half gap less this many spreads touches: any
#: evidence on both disks (above the noise, both disks loaded) confirms it. A heavily
#: loaded contact under a blur shows less ``G^2`` than a light one (its dense fringes
#: averaged to a flat grey), and its disks overlap more in a simulation's render.
PAIR_CLOSE_SPREADS = 1.0
#: Half width [degrees] of the scan across a pair's contact point for its own load (a peak
#: of the evidence inside the scan, :func:`_own_load`), 5 degrees apart.
PAIR_SCAN_DEG = 25.0
#: Wall contacts whose evidence is at least this are sure (``defaults.WALL_EVIDENCE``, a disk
#: pushing on its wall); their gaps to the wall's line set the gap a wall contact has in the
#: photo (:func:`_confirmed_walls`) when there are at least :data:`SURE_WALLS` of them.
SURE_WALL_EVIDENCE = defaults.WALL_EVIDENCE
SURE_WALLS = 5
#: A wall candidate farther from the wall's line than the sure wall contacts' median gap less
#: this many spreads must show a load of its own facing the wall (:func:`_confirmed_walls`):
#: a peak of its evidence inside the scan, or a rim as bright as a loaded contact's.
WALL_FLANK_SPREADS = 1.0
#: Least rim level (:meth:`EvidenceMap.rim_level`) of a loaded contact whose fringes a blur
#: has averaged to a flat grey: a third of the photo's range from the unloaded intensity.
LOADED_LEVEL = 0.3
#: A wall candidate's rim is a loaded contact's grey when its level is not above the sure
#: (peaked) wall contacts' median level plus this many of their robust spreads, at least
#: :data:`LEVEL_SPREAD_FLOOR` (a fiftieth of the photo's range) (:func:`_wall_own_load`).
WALL_LEVEL_SPREADS = 3.0
LEVEL_SPREAD_FLOOR = 0.02
#: A wall candidate whose rim shows no load of its own at the wall (no peak of its evidence
#: inside the scan and less than ``evidence`` at the wall's normal) is a contact only where
#: another contact of its disk lies more than 90 degrees plus this many from the wall's
#: (:func:`_closes_balance`): a contact within this angle of the wall's line pushes the
#: disk towards the wall by less than ``sin(BALANCE_DEG)`` of its force.
BALANCE_DEG = 10.0
#: A wall candidate that does not close its disk's balance (:func:`_closes_balance`) is a
#: contact only where its rim facing the wall shows at least this many times the evidence
#: of the mirrored rim, facing away from the wall (:func:`_facing_rim_loaded`): a disk
#: pressed along the wall by contacts near +-90 degrees from its normal carries a field
#: symmetric about the line of those contacts, a wall contact adds a load on one side only.
MIRROR_FACTOR = 1.4
#: The mirror test (:data:`MIRROR_FACTOR`) acts on a wall where fewer than this fraction of
#: its candidates close their disks' balance: a wall that presses on its packing (a
#: compressed packing's confining walls) balances nearly every disk against it, and a disk
#: there pressed along it with a light contact of its own is the rule; along a wall that
#: carries the loads of a few disks, a disk pressed along it is mostly a near miss.
PRESSING_FRACTION = 0.8


class EvidenceMap:
    """The photo's ``G^2`` with per-disk means, to score rim points (module docstring).

    Parameters
    ----------
    intensity : (H, W) array_like of float
    centers : (N, 2) array_like
        ``(row, col)`` [pixels, 0-based].
    radii : (N,) array_like
        [pixels]
    patch : float or sequence of float
        Radii of the neighbourhoods of a rim point, as fractions of the disk's radius; the
        evidence is the largest over them.
    smooth : float
        Gaussian smoothing of ``G^2`` [pixels].
    contrast : float
        A disk shows a load when its mean ``G^2`` is above ``(contrast * range / R)^2``
        (``range`` the photo's 1st to 99th percentile of intensity) and above the noise.

    Attributes
    ----------
    g2 : (H, W) ndarray
        The photo's ``G^2`` [intensity^2 / pixel^2].
    floor : float
        Median ``G^2`` of the background (outside the disks by 3 px): the noise.
    disk_mean, core_mean : (N,) ndarray
        Mean ``G^2`` of each disk without its rim band, and within 0.8 of its radius.
    loaded_floor : (N,) ndarray
        The least ``core_mean`` of a disk that shows a load.
    unloaded : float
        Median intensity of the background: that of unstressed light (dark in a dark field,
        bright in a light field).
    level_range : float
        The larger distance of the photo's 1st and 99th percentiles of intensity from
        ``unloaded`` (the scale of :meth:`rim_level`).
    """

    def __init__(self, intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
                 patch: float | Sequence[float] = defaults.CONTACT_PATCHES,
                 smooth: float = defaults.SMOOTH,
                 contrast: float = defaults.LOAD_CONTRAST):
        from ..._validation import image_2d
        from ..gradient import gradient_squared

        image = image_2d("intensity", intensity)
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 2)
        self.radii = np.asarray(radii, dtype=float).ravel()
        if self.radii.shape != (self.centers.shape[0],):
            raise InputError(f"{self.centers.shape[0]} centres but {self.radii.size} radii")
        if not (np.isfinite(self.centers).all() and np.isfinite(self.radii).all()
                and (self.radii > 0).all()):
            raise InputError("disk centres must be finite and radii > 0 [pixels]")
        patches = tuple(float(p) for p in np.atleast_1d(np.asarray(patch, dtype=float)))
        if not patches or not all(0 < p <= 1 for p in patches):
            raise InputError(f"patch must be in (0, 1] (a fraction of the radius), got {patch}")
        self.patches = patches
        self.patch = min(patches)
        self.g2 = gradient_squared(image, smooth=smooth)
        self.image = image
        self._dip_image: np.ndarray | None = None
        self._dark_level: float | None = None
        self.shape = image.shape
        self.margin = _RIM_MARGIN + 2.0 * float(smooth)
        self.floor, self.unloaded = self._background_floor(image)
        self.disk_mean = np.array([self._disk_mean(k, self.radii[k] - self.margin)
                                   for k in range(self.radii.size)])
        self.core_mean = np.array([self._disk_mean(k, _CORE * self.radii[k])
                                   for k in range(self.radii.size)])
        lo, hi = np.percentile(image, [1, 99])
        #: Least mean ``G^2`` of a loaded disk: above the noise, and a change of ``contrast``
        #: of the photo's range across the radius.
        self.loaded_floor = np.maximum(self.floor,
                                       (float(contrast) * float(hi - lo) / self.radii) ** 2)
        #: The photo's range of intensity away from the unloaded level (either field).
        self.level_range = max(abs(float(hi) - self.unloaded), abs(float(lo) - self.unloaded))

    def _box(self, r, c, half):
        h, w = self.shape
        r0, r1 = max(int(math.floor(r - half)), 0), min(int(math.ceil(r + half)) + 1, h)
        c0, c1 = max(int(math.floor(c - half)), 0), min(int(math.ceil(c + half)) + 1, w)
        if r0 >= r1 or c0 >= c1:
            return None
        return np.mgrid[r0:r1, c0:c1]

    def _disk_mean(self, k: int, reach: float) -> float:
        (r, c), rad = self.centers[k], self.radii[k]
        box = self._box(r, c, rad)
        if box is None:
            return 0.0
        rr, cc = box
        inside = (rr - r) ** 2 + (cc - c) ** 2 <= max(reach, 0.5) ** 2
        return float(self.g2[rr[inside], cc[inside]].mean()) if inside.any() else 0.0

    def _background_floor(self, image: np.ndarray) -> tuple[float, float]:
        """Median ``G^2`` and median intensity of the background (outside the disks by 3 px):
        the noise, and the intensity of unstressed light (dark in a dark field, bright in a
        light field)."""
        import cv2

        mask = np.zeros(self.shape, np.uint8)
        for (r, c), rad in zip(self.centers, self.radii):
            cv2.circle(mask, (int(round(c)), int(round(r))), int(math.ceil(rad + 3)), 1, -1)
        outside = mask == 0
        if not outside.any():
            return 0.0, float(np.percentile(image, 1))
        return float(np.median(self.g2[outside])), float(np.median(image[outside]))

    def rim_evidence(self, k: int, angles: ArrayLike, *, reach: float = 0.0) -> np.ndarray:
        """Evidence (module docstring) of disk ``k`` at the rim points in directions
        ``angles`` [rad] from its centre (x = column, y = row); ``reach`` [pixels] moves the
        point (and the disk's edge) outward, to a contact point in the middle of a gap."""
        angles = np.atleast_1d(np.asarray(angles, dtype=float))
        out = np.zeros(angles.size)
        mean = self.disk_mean[k]
        if not self.core_mean[k] > self.loaded_floor[k] or not mean > 0:
            return out
        (r, c), rad = self.centers[k], self.radii[k]
        band = self.margin + _EDGE_FRACTION * rad
        edge = rad + max(float(reach), 0.0)
        inner = max(edge - band, 0.5) ** 2
        for scale in self.patches:
            half = max(scale * rad, band + _PATCH_BEYOND_BAND)
            for m, a in enumerate(angles):
                pr, pc = r + edge * math.sin(a), c + edge * math.cos(a)
                box = self._box(pr, pc, half)
                if box is None:
                    continue
                rr, cc = box
                sel = ((rr - pr) ** 2 + (cc - pc) ** 2 <= half * half) \
                    & ((rr - r) ** 2 + (cc - c) ** 2 <= inner)
                if sel.any():
                    value = float(self.g2[rr[sel], cc[sel]].mean())
                    if value > _NOISE_FACTOR * self.floor:
                        out[m] = max(out[m], value / mean)
        return out

    def rim_level(self, k: int, angle: float) -> float:
        """Mean ``|I - unloaded|`` over the smallest patch of disk ``k`` at its rim point in
        direction ``angle`` [rad], as a fraction of the photo's range from the unloaded
        intensity (:attr:`unloaded`, the background's): about 0 where the disk is unstressed,
        about a half where a blur has averaged many fringes to a flat grey, in either field."""
        if not self.level_range > 0:
            return 0.0
        (r, c), rad = self.centers[k], self.radii[k]
        band = self.margin + _EDGE_FRACTION * rad
        half = max(self.patch * rad, band + _PATCH_BEYOND_BAND)
        pr, pc = r + rad * math.sin(angle), c + rad * math.cos(angle)
        box = self._box(pr, pc, half)
        if box is None:
            return 0.0
        rr, cc = box
        sel = ((rr - pr) ** 2 + (cc - pc) ** 2 <= half * half) \
            & ((rr - r) ** 2 + (cc - c) ** 2 <= max(rad - band, 0.5) ** 2)
        if not sel.any():
            return 0.0
        return float(np.abs(self.image[rr[sel], cc[sel]] - self.unloaded).mean()
                     / self.level_range)

    def loaded_rim_angle(self, k: int, centre: float, half_width: float) -> float:
        """The evidence-weighted mean rim direction within ``centre +- half_width`` [rad]:
        where along the rim the load sits (the evidence above its median over the window
        weighs each direction); ``centre`` when the rim shows no such peak."""
        angles = centre + np.linspace(-half_width, half_width, 4 * int(
            math.ceil(math.degrees(half_width) / 5.0)) + 1)
        e = self.rim_evidence(k, angles)
        w = np.clip(e - max(float(np.median(e)), 0.5 * float(e.max())), 0.0, None)
        if not w.sum() > 0:
            return float(centre)
        off = angles - centre
        return float(centre + math.atan2(float((w * np.sin(off)).sum()),
                                         float((w * np.cos(off)).sum())))

    def gap_dip(self, pairs: ArrayLike, half_gap: ArrayLike) -> np.ndarray:
        """How deep the brightness ``|I - unloaded|`` dips between each pair's two disks:
        ``1 - min / side`` along the line between their centres, ``min`` the least
        brightness within :data:`DIP_SEARCH` px of the contact point (the middle of their
        gap, ``half_gap`` [pixels] beyond each edge), ``side`` the lower of the two sides'
        largest brightness within :data:`DIP_REACH` px of it (each a mean over 5 points
        across the line, 1 px apart). A loaded contact is the most stressed point of both
        disks: bright (or a blur's grey of dense fringes) across the point, a dip near 0. A
        near miss is two free rims with unstressed background between them: the line falls
        towards the unloaded intensity between the two rims, in either field. 0 where both
        sides are unstressed."""
        from scipy.ndimage import map_coordinates

        pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
        half_gap = np.asarray(half_gap, dtype=float).ravel()
        if not pairs.size:
            return np.zeros(0)
        step = 0.25
        along = np.arange(-DIP_REACH, DIP_REACH + 0.5 * step, step)
        across = np.arange(-2.0, 2.5, 1.0)
        ci, cj = self.centers[pairs[:, 0]], self.centers[pairs[:, 1]]
        d = cj - ci
        u = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
        v = np.stack([-u[:, 1], u[:, 0]], axis=1)
        point = ci + u * (self.radii[pairs[:, 0]] + half_gap)[:, None]
        pts = (point[:, None, None, :] + along[None, :, None, None] * u[:, None, None, :]
               + across[None, None, :, None] * v[:, None, None, :])
        if self._dip_image is None:
            from scipy.ndimage import gaussian_filter

            self._dip_image = gaussian_filter(self.image, DIP_SMOOTH, mode="nearest")
        values = map_coordinates(self._dip_image, pts.reshape(-1, 2).T, order=1,
                                 mode="nearest")
        line = np.abs(values.reshape(pts.shape[:3]) - self.unloaded).mean(axis=2)
        centre = np.abs(along) <= DIP_SEARCH
        low_at = np.flatnonzero(centre)[np.argmin(line[:, centre], axis=1)]
        low = line[np.arange(line.shape[0]), low_at]
        index = np.arange(along.size)[None, :]
        left = np.where(index <= low_at[:, None], line, -np.inf).max(axis=1)
        right = np.where(index >= low_at[:, None], line, -np.inf).max(axis=1)
        side = np.minimum(left, right)
        return np.where(side > 0, 1.0 - low / np.maximum(side, 1e-12), 0.0)

    def dark_level(self) -> float:
        """How far the disks' darkest parts stay from the unloaded intensity: the median
        over the disks of the 5th percentile of ``|I - unloaded|`` within 0.8 of their
        radius, as a fraction of :attr:`level_range`. Near 0 where unstressed material has
        the background's intensity (an ideal polariscope: every disk crosses a zero-order
        or integer fringe, or is unloaded); large for grey or textured disks."""
        if self._dark_level is None:
            values = []
            for (r, c), rad in zip(self.centers, self.radii):
                box = self._box(r, c, _CORE * rad)
                if box is None:
                    continue
                rr, cc = box
                inside = (rr - r) ** 2 + (cc - c) ** 2 <= (_CORE * rad) ** 2
                if inside.any():
                    values.append(float(np.percentile(
                        np.abs(self.image[rr[inside], cc[inside]] - self.unloaded), 5)))
            self._dark_level = (float(np.median(values)) / self.level_range
                                if values and self.level_range > 0 else 0.0)
        return self._dark_level

    def best_rim_angle(self, k: int, centre: float, half_width: float) -> tuple[float, float]:
        """The rim direction of largest evidence within ``centre +- half_width`` [rad], and
        that evidence."""
        angles = centre + np.linspace(-half_width, half_width, 2 * int(
            math.ceil(math.degrees(half_width) / 5.0)) + 1)
        e = self.rim_evidence(k, angles)
        best = int(np.argmax(e))
        return float(angles[best]), float(e[best])


def photo_contacts(intensity: ArrayLike, centers: ArrayLike, radii: ArrayLike, *,
                   walls: list[Wall] | None = None,
                   tolerance: float = defaults.PHOTO_CONTACT_TOLERANCE,
                   wall_tolerance: float = defaults.WALL_TOLERANCE,
                   evidence: float = defaults.CONTACT_EVIDENCE,
                   patch: float | Sequence[float] = defaults.CONTACT_PATCHES,
                   evidence_map: EvidenceMap | None = None,
                   wall_angle: str = "normal",
                   geometry_spreads: float | None = None) -> ContactList:
    """Contacts from the geometry confirmed by the photo, and wall contacts (module
    docstring).

    Parameters
    ----------
    intensity : (H, W) array_like of float
        The photoelastic (force) channel, values in ``[0, 1]`` (light or dark field).
    centers : (N, 2) array_like
        Disk centres ``(row, col)`` [pixels, 0-based].
    radii : (N,) array_like
        [pixels]
    walls : list of Wall, optional
        Container walls (:func:`forcetopo.photo.find_walls` or
        :func:`forcetopo.photo.walls_from_pixels`); none: no wall contacts.
    tolerance : float
        Disks whose edges are closer than this fraction of the mean radius may touch.
    wall_tolerance : float
        Disks whose edges are closer than this fraction of the mean radius to a wall's line
        may touch it.
    evidence : float
        Least evidence (module docstring) on both disks (one, for a wall contact).
    patch : float or sequence of float
        Neighbourhoods of a contact point, as fractions of the radius (the largest evidence
        over them counts).
    evidence_map : EvidenceMap, optional
        A precomputed map of the same photo and disks (reused by :func:`find_walls`).
    wall_angle : {"normal", "evidence"}, optional
        Where a wall contact sits: at the wall's normal, or at the evidence-weighted rim
        direction within ``WALL_SCAN_DEG`` of it (:meth:`EvidenceMap.loaded_rim_angle`).
    geometry_spreads : float, optional
        Also keep, with or without evidence, the pairs whose half gap is within this many
        robust spreads of the sure pairs' median (and the wall candidates within as many of
        the sure wall contacts'): disks that touch without a load, invisible in the photo.
        Off by default: on dense packings most such pairs are near misses
        (``docs/contacts.md``).

    Returns
    -------
    ContactList
        Disk-disk contacts first (``i < j``), then wall contacts (``j = -1``).
    """
    from ...raster import contact_pairs

    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    for name, value in (("tolerance", tolerance), ("wall_tolerance", wall_tolerance)):
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"{name} must be >= 0 (a fraction of the mean radius), got {value}")
    if not (math.isfinite(evidence) and evidence >= 0):
        raise InputError(f"evidence must be a number >= 0, got {evidence}")
    if wall_angle not in ("normal", "evidence"):
        raise InputError(f"wall_angle must be 'normal' or 'evidence', got {wall_angle!r}")
    if geometry_spreads is not None and not (math.isfinite(geometry_spreads)
                                             and geometry_spreads >= 0):
        raise InputError(f"geometry_spreads must be a number >= 0 (robust spreads of the "
                         f"sure contacts' gaps) or None, got {geometry_spreads}")
    emap = evidence_map if evidence_map is not None else \
        EvidenceMap(intensity, centers, radii, patch=patch)
    if emap.radii.shape != radii.shape:
        raise InputError("evidence_map was built for other disks")
    r_mean = float(radii.mean()) if radii.size else 0.0
    pairs = contact_pairs(centers, radii, tolerance=float(tolerance) * r_mean) \
        if radii.size > 1 else np.zeros((0, 2), np.int64)
    n_pairs = len(pairs)
    pair_angle, half_gap, least = np.zeros(n_pairs), np.zeros(n_pairs), np.zeros(n_pairs)
    for m, (i, j) in enumerate(pairs):
        d = centers[j] - centers[i]
        pair_angle[m] = math.atan2(d[0], d[1])
        half_gap[m] = 0.5 * (math.hypot(d[0], d[1]) - radii[i] - radii[j])
        least[m] = emap.rim_evidence(int(i), [pair_angle[m]], reach=half_gap[m])[0]
        if least[m] > 0:
            least[m] = min(least[m], emap.rim_evidence(int(j), [pair_angle[m] + math.pi],
                                                       reach=half_gap[m])[0])
    floor = PAIR_SPREAD_FLOOR * r_mean
    sure_gap = _sure_gap(least, half_gap, floor)
    own_load = np.ones(n_pairs, bool)
    symmetric = np.ones(n_pairs, bool)
    if sure_gap is not None:
        g0, spread = sure_gap
        far = ((least >= evidence) & (half_gap > g0 + GAP_NEAR * spread)
               & (half_gap <= g0 + GAP_FAR * spread))
        for m in np.flatnonzero(far):
            i, j = int(pairs[m][0]), int(pairs[m][1])
            own_load[m] = (_own_load(emap, i, pair_angle[m], half_gap[m])
                           and _own_load(emap, j, pair_angle[m] + math.pi, half_gap[m]))
        if spread > SYMMETRY_SPREADS * floor:
            symmetric = _symmetric_rims(emap, pairs, pair_angle, least, half_gap, g0, spread)
    keep = _confirmed_pairs(least, half_gap, evidence, own_load, floor=floor,
                            symmetric=symmetric)
    if n_pairs and evidence > 0:  # evidence 0: the geometry's pairs, the photo not asked
        dip = emap.gap_dip(pairs, half_gap)
        if sure_gap is not None and emap.dark_level() <= BRIGHT_DARK_LEVEL:
            # bright across the point: the line between the centres confirms a contact whose
            # rims a blur or the noise has left faint, a little beyond the near zone
            keep |= ((least >= FAINT_EVIDENCE) & symmetric & (dip <= DIP_BRIGHT)
                     & (half_gap <= sure_gap[0] + GAP_BRIGHT * sure_gap[1]))
        keep &= dip <= 1.0 - DIP_FRACTION
    if geometry_spreads is not None and sure_gap is not None:
        keep |= half_gap <= sure_gap[0] + float(geometry_spreads) * sure_gap[1]
    keep_i = [int(v) for v in np.asarray(pairs)[keep, 0]] if n_pairs else []
    keep_j = [int(v) for v in np.asarray(pairs)[keep, 1]] if n_pairs else []
    keep_a = [float(v) for v in pair_angle[keep]]
    # every near neighbour, confirmed or not, owns the rim around its contact point
    own: dict[int, list[float]] = {}
    for (i, j) in pairs:
        d = centers[j] - centers[i]
        a = math.atan2(d[0], d[1])
        own.setdefault(int(i), []).append(a)
        own.setdefault(int(j), []).append(a + math.pi)
    cand_k, cand_a, cand_gap, cand_e, cand_peak, cand_level = [], [], [], [], [], []
    cand_mirror: list[float] = []  # the evidence of the rim facing away from the wall
    cand_normal: list[float] = []  # the evidence at the wall's normal itself
    cand_wall_angle: list[float] = []  # the wall's contact direction (its outward normal)
    cand_wall: list[int] = []  # the wall's index
    separation = 2.0 * emap.patch
    scan = math.radians(defaults.WALL_SCAN_DEG)
    offsets = np.linspace(-scan, scan, 2 * int(math.ceil(defaults.WALL_SCAN_DEG / 5.0)) + 1)
    for w_index, wall in enumerate(walls or []):
        dist = wall.distance(centers) - radii
        along = wall.along(centers)
        near = np.flatnonzero((dist <= float(wall_tolerance) * r_mean) & (dist > -radii)
                              & (along >= -radii) & (along <= wall.length + radii))
        a0 = wall.contact_angle
        for k in near:
            if any(abs(math.remainder(a0 - b, 2 * math.pi)) < separation
                   for b in own.get(int(k), [])):
                continue  # a neighbour sits between the disk and the wall
            profile = emap.rim_evidence(int(k), a0 + offsets)
            best = float(profile.max())
            if best >= evidence or geometry_spreads is not None:
                cand_k.append(int(k))
                cand_gap.append(float(dist[k]))
                cand_e.append(best)
                # a load of its own: a peak inside the scan (at its ends the evidence is the
                # flank of a neighbour's contact beside it), or a blur's grey of many fringes
                cand_peak.append(bool(profile[1:-1].max() > max(profile[0], profile[-1])))
                cand_level.append(emap.rim_level(int(k), a0))
                cand_normal.append(float(profile[profile.size // 2]))
                cand_mirror.append(float(emap.rim_evidence(int(k), a0 + math.pi - offsets).max()))
                cand_wall_angle.append(a0)
                cand_wall.append(w_index)
                cand_a.append(a0 if wall_angle == "normal"
                              else emap.loaded_rim_angle(int(k), a0,
                                                         math.radians(defaults.WALL_SCAN_DEG)))
    cand_e_arr, cand_gap_arr = np.array(cand_e), np.array(cand_gap)
    wall_keep = _confirmed_walls(cand_e_arr, cand_gap_arr, evidence,
                                 _wall_own_load(cand_e_arr, np.array(cand_peak, dtype=bool),
                                                np.array(cand_level)))
    if cand_k and evidence > 0:
        # a candidate whose rim shows no load of its own at the wall (no peak inside the
        # scan, less than ``evidence`` at the normal) is kept only where it closes its
        # disk's balance
        doubtful = ~np.array(cand_peak, dtype=bool) & (np.array(cand_normal) < evidence)
        pair_disk = np.array(keep_i + keep_j, dtype=np.int64)
        pair_dir = np.array(keep_a + [a + math.pi for a in keep_a], dtype=float)
        closes = _closes_balance(np.array(cand_k), np.array(cand_wall_angle),
                                 wall_keep & ~doubtful, pair_disk, pair_dir)
        # nothing pushes the disk towards the wall: on a wall that does not press on its
        # packing, its rim facing the wall must show a load the rim facing away does not
        # a near pair behind the disk with the evidence of a contact, though not confirmed
        # (its line dips across dense resolved fringes), may load the rim facing away
        loaded_near: dict[int, list[float]] = {}
        for m in np.flatnonzero((least >= evidence) & ~keep):
            i, j = int(pairs[m][0]), int(pairs[m][1])
            loaded_near.setdefault(i, []).append(float(pair_angle[m]))
            loaded_near.setdefault(j, []).append(float(pair_angle[m]) + math.pi)
        behind = np.array([any(abs(math.remainder(b - a0 - math.pi, 2 * math.pi)) <= scan
                               for b in loaded_near.get(k, []))
                           for k, a0 in zip(cand_k, cand_wall_angle)], dtype=bool)
        mirror_test = (~_pressing_wall(np.array(cand_wall), wall_keep, closes) & ~behind
                       & _pressed_along(np.array(cand_k), np.array(cand_wall_angle),
                                        pair_disk, pair_dir))
        wall_keep &= closes | (~doubtful & (~mirror_test | _facing_rim_loaded(
            cand_e_arr, np.array(cand_mirror))))
    sure_wall = _sure_wall_gap(cand_e_arr, cand_gap_arr)
    if geometry_spreads is not None:
        wall_keep &= cand_e_arr >= evidence
        if sure_wall is not None:
            wall_keep |= cand_gap_arr <= sure_wall[0] + float(geometry_spreads) * sure_wall[1]
    wall_i = [k for k, ok in zip(cand_k, wall_keep) if ok]
    wall_a = [a for a, ok in zip(cand_a, wall_keep) if ok]
    i = np.array(keep_i + wall_i, dtype=np.int64)
    j = np.array(keep_j + [-1] * len(wall_i), dtype=np.int64)
    angle = np.array(keep_a + wall_a, dtype=float)
    return ContactList(i, j, angle)


def _sure_gap(least: np.ndarray, half_gap: np.ndarray, floor: float = 0.1
              ) -> tuple[float, float] | None:
    """Median ``g0`` and robust spread ``s`` [pixels] (1.4826 x the median absolute
    deviation, at least ``floor`` [pixels]) of the half gaps of the sure pairs (lesser
    evidence ``least`` at least :data:`SURE_EVIDENCE`); ``None`` with fewer than
    :data:`SURE_PAIRS` of them. When their median lies more than a spread above the
    commonest half gap of all the near pairs (:func:`_gap_mode`), the sure pairs are
    mostly near misses and the mode and its spread are returned instead."""
    sure = least >= SURE_EVIDENCE
    if np.count_nonzero(sure) < SURE_PAIRS:
        return None
    g0 = float(np.median(half_gap[sure]))
    spread = max(float(floor), 1.4826 * float(np.median(np.abs(half_gap[sure] - g0))))
    mode, mode_spread = _gap_mode(half_gap, floor)
    if g0 > mode + max(spread, mode_spread):
        # the sure pairs are mostly near misses (a blur has flattened the contacts' own
        # fringes while their neighbours' flanks stay resolved): the commonest gap is the
        # contacts'
        return mode, mode_spread
    return g0, spread


def _half_sample_mode(values: np.ndarray) -> float:
    """The half-sample mode of ``values`` (Bickel and Fruehwirth, Comput. Stat. Data Anal.
    50, 3500 (2006)): the midpoint of the shortest interval holding half of them, halved
    again and again; robust to a heavy tail on either side."""
    x = np.sort(np.asarray(values, dtype=float).ravel())
    while x.size > 3:
        half = (x.size + 1) // 2
        widths = x[half - 1:] - x[:x.size - half + 1]
        start = int(np.argmin(widths))
        x = x[start:start + half]
    return float(np.median(x))


def _gap_mode(half_gap: np.ndarray, floor: float) -> tuple[float, float]:
    """The commonest half gap of all near pairs [pixels] (:func:`_half_sample_mode`) and
    the robust spread below it (1.4826 x the median distance of the smaller gaps from it,
    at least ``floor``). The near pairs of a packing are mostly contacts, and near misses
    lie only above the contacts' gap, so the side below the mode is the contacts' alone."""
    mode = _half_sample_mode(half_gap)
    below = mode - half_gap[half_gap < mode]
    spread = 1.4826 * float(np.median(below)) if below.size else 0.0
    return mode, max(float(floor), spread)


def _symmetric_rims(emap: EvidenceMap, pairs: np.ndarray, pair_angle: np.ndarray,
                    least: np.ndarray, half_gap: np.ndarray, g0: float, spread: float
                    ) -> np.ndarray:
    """Whether each pair's two rims at its contact point look alike (``True`` where not
    tested).

    A point load puts the same Flamant field into both disks at the same distance from its
    point, so at a loaded contact the two rims' levels (:meth:`EvidenceMap.rim_level`)
    agree; a near miss has two free rims whose stresses come from different neighbours.
    The tolerance is the photo's own: :data:`SYMMETRY_FACTOR` times the 95th percentile of
    the level difference of the sure pairs within one spread of their median half gap
    ``g0`` [pixels]. Tested: pairs with some evidence below :data:`SYMMETRY_EVIDENCE` not
    closer than ``g0 - PAIR_CLOSE_SPREADS * spread``."""
    out = np.ones(least.shape, bool)
    sure = (least >= SURE_EVIDENCE) & (np.abs(half_gap - g0) <= spread)
    test = ((least > 0) & (least < SYMMETRY_EVIDENCE)
            & (half_gap > g0 - PAIR_CLOSE_SPREADS * spread))
    diff = np.zeros(least.shape)
    for m in np.flatnonzero(sure | test):
        i, j = int(pairs[m][0]), int(pairs[m][1])
        diff[m] = abs(emap.rim_level(i, pair_angle[m])
                      - emap.rim_level(j, pair_angle[m] + math.pi))
    if np.count_nonzero(sure) < SURE_PAIRS:
        return out
    tol = SYMMETRY_FACTOR * float(np.percentile(diff[sure], 95))
    out[test] = diff[test] <= tol
    return out


def _own_load(emap: EvidenceMap, k: int, angle: float, half_gap: float) -> bool:
    """Whether disk ``k``'s rim at ``angle`` [rad] (its edge moved out by ``half_gap``
    [pixels] to the middle of a gap) shows a load of its own: a peak of the evidence inside
    a scan of +-:data:`PAIR_SCAN_DEG` (not at its ends, where the flank of a neighbour's
    contact beside the point raises it) or a rim level of at least :data:`LOADED_LEVEL`
    (a blur's grey of dense fringes), as for wall contacts (:func:`_confirmed_walls`)."""
    n = int(round(PAIR_SCAN_DEG / 5.0))
    offsets = np.radians(5.0 * np.arange(-n, n + 1))
    profile = emap.rim_evidence(k, angle + offsets, reach=half_gap)
    return bool(profile[1:-1].max() > max(profile[0], profile[-1])
                or emap.rim_level(k, angle) >= LOADED_LEVEL)


def _confirmed_pairs(least: np.ndarray, half_gap: np.ndarray, evidence: float,
                     own: np.ndarray | None = None, *, floor: float = 0.1,
                     symmetric: np.ndarray | None = None) -> np.ndarray:
    """Which near pairs are contacts, from the lesser evidence of their two disks ``least``
    and their half gaps [pixels] (negative: overlap); ``own``: both disks show a load of
    their own at the contact point (:func:`_own_load`; needed in the far zone only);
    ``symmetric``: the two rims look alike (:func:`_symmetric_rims`; needed beyond the
    close zone); ``floor`` [pixels]: the least spread of the sure pairs' half gaps.

    The pairs whose evidence is sure (at least :data:`SURE_EVIDENCE` on both disks) show
    what a contact's gap is in this photo and with these radii: their median ``g0`` and
    robust spread ``s`` (:func:`_sure_gap`). With at least :data:`SURE_PAIRS` of them a
    pair is a contact when

    - its half gap is within ``g0 - PAIR_CLOSE_SPREADS s`` and it has any evidence
      (``least > 0``): the disks are closer than the sure contacts are;
    - within ``g0 + GAP_NEAR s``, its evidence is above :data:`FAINT_EVIDENCE` (a blur
      has flattened the fringes at the contact) and its rims are ``symmetric``: the disks
      touch as the sure contacts do;
    - within ``g0 + GAP_FAR s``, its evidence reaches ``evidence``, both disks show a
      load of their own there (``own``) and its rims are ``symmetric``: a near miss
      between loaded disks, a fraction of a pixel farther apart than the contacts, shows
      on its rims the flanks of the contacts beside it, rising to the ends of the scan.

    With fewer sure pairs the evidence alone decides (``least >= evidence``)."""
    plain = least >= evidence
    sure_gap = _sure_gap(least, half_gap, floor)
    if sure_gap is None:
        return plain
    g0, spread = sure_gap
    own = np.ones(least.shape, bool) if own is None else np.asarray(own, bool)
    sym = np.ones(least.shape, bool) if symmetric is None else np.asarray(symmetric, bool)
    return (((least > 0) & (half_gap <= g0 - PAIR_CLOSE_SPREADS * spread))
            | ((least >= FAINT_EVIDENCE) & sym & (half_gap <= g0 + GAP_NEAR * spread))
            | (plain & own & sym & (half_gap <= g0 + GAP_FAR * spread)))


def _closes_balance(disk: np.ndarray, angle: np.ndarray, others_kept: np.ndarray,
                    pair_disk: np.ndarray, pair_angle: np.ndarray) -> np.ndarray:
    """Whether a wall contact at direction ``angle`` [rad] (from the centre of ``disk``)
    is needed for its disk's balance: a contact pushes its disk away from its point, so a
    wall can carry a load only when another contact pushes the disk towards it -- one of
    the disk's confirmed pair contacts (``pair_disk``, ``pair_angle`` [rad] from that
    disk's centre) or its other wall contacts (the candidates ``others_kept``) lies more
    than 90 + :data:`BALANCE_DEG` degrees from ``angle``. A disk pressed along a wall by
    two neighbours (contacts at +-90 degrees from the wall's normal) balances without it."""
    limit = -math.sin(math.radians(BALANCE_DEG))
    out = np.zeros(disk.shape, bool)
    for m in range(disk.size):
        others = list(pair_angle[pair_disk == disk[m]])
        others += [float(angle[x]) for x in np.flatnonzero(others_kept & (disk == disk[m]))
                   if x != m]
        out[m] = any(math.cos(o - angle[m]) < limit for o in others)
    return out


def _facing_rim_loaded(best: np.ndarray, mirror: np.ndarray) -> np.ndarray:
    """Whether a wall candidate's rim facing the wall (largest evidence ``best`` of its scan)
    shows a load its mirrored rim (``mirror``: the same scan reflected across the line
    through the centre along the wall, facing away from it) does not: ``best`` at least
    :data:`MIRROR_FACTOR` times ``mirror``.

    For a disk whose contacts all lie within 90 + :data:`BALANCE_DEG` degrees of the wall's
    direction (nothing pushes it towards the wall): a disk pressed along the wall by two
    neighbours is a diametral compression, its stress field symmetric about the line of
    the two contacts, so both rims show the same flanks; a wall contact is a third load,
    on the wall's side alone."""
    return np.asarray(best, float) >= MIRROR_FACTOR * np.asarray(mirror, float)


def _pressed_along(disk: np.ndarray, angle: np.ndarray, pair_disk: np.ndarray,
                   pair_angle: np.ndarray) -> np.ndarray:
    """Whether each wall candidate's disk is pressed along the wall: among its confirmed
    pair contacts (``pair_disk``, ``pair_angle`` [rad] from that disk's centre) one lies
    within :data:`BALANCE_DEG` of each of the two directions along the wall, +-90 degrees
    from the wall's direction ``angle`` [rad] -- the diametral compression whose symmetric
    field the mirror test (:func:`_facing_rim_loaded`) reads."""
    out = np.zeros(disk.shape, bool)
    tol = math.radians(BALANCE_DEG)
    for m in range(disk.size):
        rel = np.remainder(pair_angle[pair_disk == disk[m]] - angle[m] + math.pi,
                           2 * math.pi) - math.pi
        out[m] = bool(np.any(np.abs(rel - 0.5 * math.pi) <= tol)
                      and np.any(np.abs(rel + 0.5 * math.pi) <= tol))
    return out


def _pressing_wall(wall: np.ndarray, kept: np.ndarray, closes: np.ndarray) -> np.ndarray:
    """Whether each wall candidate's wall (index ``wall``) presses on its packing: of the
    candidates ``kept`` so far on it, at least :data:`PRESSING_FRACTION` close their disks'
    balance (``closes``, :func:`_closes_balance`)."""
    out = np.zeros(wall.shape, bool)
    for w in np.unique(wall):
        on = (wall == w) & kept
        if on.any():
            out[wall == w] = float(closes[on].mean()) >= PRESSING_FRACTION
    return out


def _sure_wall_gap(best: np.ndarray, gap: np.ndarray) -> tuple[float, float] | None:
    """Median ``g0`` and robust spread ``s`` [pixels] (at least :data:`GAP_SPREAD_FLOOR`)
    of the gaps of the sure wall contacts (evidence ``best`` at least
    :data:`SURE_WALL_EVIDENCE`); ``None`` with fewer than :data:`SURE_WALLS` of them."""
    sure = best >= SURE_WALL_EVIDENCE
    if np.count_nonzero(sure) < SURE_WALLS:
        return None
    g0 = float(np.median(gap[sure]))
    return g0, max(GAP_SPREAD_FLOOR, 1.4826 * float(np.median(np.abs(gap[sure] - g0))))


def _wall_own_load(best: np.ndarray, peak: np.ndarray, level: np.ndarray) -> np.ndarray:
    """Whether each wall candidate shows a load of its own facing the wall: a ``peak`` of
    its evidence inside the scan, or a rim ``level`` (:meth:`EvidenceMap.rim_level`) of at
    least :data:`LOADED_LEVEL` -- the grey of dense fringes a blur has averaged -- and, with
    at least :data:`SURE_WALLS` sure candidates that peak (evidence ``best`` at least
    :data:`SURE_WALL_EVIDENCE`), not brighter than their levels' median plus
    :data:`WALL_LEVEL_SPREADS` robust spreads (at least :data:`LEVEL_SPREAD_FLOOR`): a rim
    far brighter than the loaded contacts' grey is a resolved fringe, the flank of a
    neighbour's contact beside the disk (small disks, whose patches reach the neighbours)."""
    bright = level >= LOADED_LEVEL
    ref = (best >= SURE_WALL_EVIDENCE) & peak
    if np.count_nonzero(ref) >= SURE_WALLS:
        med = float(np.median(level[ref]))
        spread = max(LEVEL_SPREAD_FLOOR, 1.4826 * float(np.median(np.abs(level[ref] - med))))
        bright &= level <= med + WALL_LEVEL_SPREADS * spread
    return peak | bright


def _confirmed_walls(best: np.ndarray, gap: np.ndarray, evidence: float,
                     own: np.ndarray | None = None) -> np.ndarray:
    """Which wall candidates (rim evidence ``best`` facing the wall; gap ``gap`` [pixels]
    from the disk's edge to the wall's line; ``own``: the rim facing the wall shows a load
    of its own) are contacts.

    As for pairs (:func:`_confirmed_pairs`), the sure wall contacts (evidence at least
    :data:`SURE_WALL_EVIDENCE`, the load :func:`~forcetopo.photo.find_walls` counts as a
    disk pushing on its wall) show the gap a touching disk has in this photo and with these
    radii and wall lines: their median ``g0`` and robust spread ``s`` (at least
    :data:`GAP_SPREAD_FLOOR` px). With at least :data:`SURE_WALLS` of them, a candidate
    needs ``evidence * max(1, (gap - g0) / s)``: ``evidence`` within one spread of the sure
    contacts' gap, the sure evidence at two spreads, and ever more the farther it is (a disk
    a few pixels off a flat wall, pressed along it by its neighbours, shows their fringes on
    its rim facing the wall; a disk that does touch, with a gap misjudged by its radius or
    the wall's line, shows far more). A candidate farther than ``g0 -``
    :data:`WALL_FLANK_SPREADS` ``s`` must also show a load of its own (``own``: a peak of
    its evidence inside the scan rather than at its ends, where a neighbour's contact beside
    it raises it, or a rim level of at least :data:`LOADED_LEVEL`, the grey of a loaded
    contact's fringes averaged by a blur). With fewer sure ones ``evidence`` alone decides."""
    need = np.full(best.shape, float(evidence))
    keep_far = np.ones(best.shape, bool) if own is None else np.asarray(own, bool)
    sure_gap = _sure_wall_gap(best, gap)
    if sure_gap is not None:
        g0, spread = sure_gap
        need = need * np.maximum(1.0, (gap - g0) / spread)
        return (best >= need) & (keep_far | (gap <= g0 - WALL_FLANK_SPREADS * spread))
    return best >= need


# ----------------------------------------------------------------------------- scoring


@dataclass(frozen=True)
class ContactScore:
    """Found contacts against a truth.

    Attributes
    ----------
    found, true, visible : int
        Contacts found; true contacts; true contacts whose load is visible.
    matched : int
        Found contacts matched one-to-one to true ones (visible or not).
    matched_visible : int
        Of those, matched to visible ones.
    precision, recall : float
        ``matched / found`` and ``matched_visible / visible`` (1 when the denominator is 0).
    """

    found: int
    true: int
    visible: int
    matched: int
    matched_visible: int

    @property
    def precision(self) -> float:
        return self.matched / self.found if self.found else 1.0

    @property
    def recall(self) -> float:
        return self.matched_visible / self.visible if self.visible else 1.0


def match_contacts(found: ContactList, true_i: ArrayLike, true_j: ArrayLike,
                   true_angle: ArrayLike, *, visible: ArrayLike | None = None,
                   walls: list[Wall] | None = None,
                   angle_tolerance: float = math.radians(defaults.WALL_MATCH_DEG)
                   ) -> tuple[ContactScore, ContactScore]:
    """Score found contacts against true ones, disk-disk and wall contacts apart.

    A found disk-disk contact matches the true contact of the same pair. True wall contacts
    of one disk with one wall count as one (a disk in the groove between two wall disks of a
    simulation touches both; a flat wall gives it one contact), at their circular mean: with
    ``walls``, a true wall contact belongs to the wall whose normal is closest to it (within
    ``2 * angle_tolerance``); otherwise, or when none is, contacts of one disk closer than
    ``2 * angle_tolerance`` [rad] to each other are one. A found wall contact of disk ``i``
    matches such a true one of ``i`` within ``angle_tolerance`` (one-to-one, closest
    first). A true contact not ``visible`` (its load too small
    to show in the photo; all visible by default) is not missed when absent, and a found
    contact that matches it is not spurious.

    Returns
    -------
    (ContactScore, ContactScore)
        Disk-disk, wall.
    """
    ti = np.asarray(true_i, dtype=np.int64).ravel()
    tj = np.asarray(true_j, dtype=np.int64).ravel()
    ta = np.asarray(true_angle, dtype=float).ravel()
    vis = np.ones(ti.size, bool) if visible is None else np.asarray(visible, bool).ravel()
    if not (tj.shape == ti.shape == ta.shape == vis.shape):
        raise InputError("true contacts: i, j, angle (and visible) must have equal lengths")
    # disk-disk
    true_pairs = {}
    for k in np.flatnonzero(tj >= 0):
        true_pairs[(min(ti[k], tj[k]), max(ti[k], tj[k]))] = bool(vis[k])
    fp = found.j >= 0
    found_pairs = {(min(a, b), max(a, b)) for a, b in zip(found.i[fp], found.j[fp])}
    hits = [true_pairs[p] for p in found_pairs if p in true_pairs]
    pair_score = ContactScore(len(found_pairs), len(true_pairs), sum(true_pairs.values()),
                              len(hits), int(sum(hits)))
    # walls: a disk's true wall contacts closer than 2 * angle_tolerance are one item (at
    # their circular mean); then greedy one-to-one by angle within a disk
    items: list[tuple[int, float, bool]] = []
    tw = np.flatnonzero(tj < 0)
    normals = [w.contact_angle for w in walls or []]
    for disk in np.unique(ti[tw]):
        mine = tw[ti[tw] == disk]
        mine = mine[np.argsort(ta[mine])]
        groups: list[list[int]] = []
        by_wall: dict[int, list[int]] = {}
        rest = []
        for t in mine:
            off = [abs(math.remainder(ta[t] - n, 2 * math.pi)) for n in normals]
            if off and min(off) <= 2 * angle_tolerance:
                by_wall.setdefault(int(np.argmin(off)), []).append(int(t))
            else:
                rest.append(int(t))
        groups.extend(by_wall.values())
        first = len(groups)
        for t in rest:
            if len(groups) > first and abs(math.remainder(
                    ta[t] - ta[groups[-1][0]], 2 * math.pi)) <= 2 * angle_tolerance:
                groups[-1].append(int(t))
            else:
                groups.append([int(t)])
        if len(groups) > first + 1 and abs(math.remainder(
                ta[groups[-1][0]] - ta[groups[first][0]], 2 * math.pi)) <= 2 * angle_tolerance:
            groups[first] = groups.pop() + groups[first]
        for g in groups:
            mean = math.atan2(np.sin(ta[g]).sum(), np.cos(ta[g]).sum())
            items.append((int(disk), mean, bool(vis[g].any())))
    fw = np.flatnonzero(found.j < 0)
    cand = []
    for f in fw:
        for m, (disk, mean, _) in enumerate(items):
            if disk == found.i[f]:
                d = abs(math.remainder(found.angle[f] - mean, 2 * math.pi))
                if d <= angle_tolerance:
                    cand.append((d, int(f), m))
    used_f, used_t, hit_vis = set(), set(), 0
    for d, f, m in sorted(cand):
        if f in used_f or m in used_t:
            continue
        used_f.add(f)
        used_t.add(m)
        hit_vis += items[m][2]
    wall_score = ContactScore(int(fw.size), len(items), sum(v for _, _, v in items),
                              len(used_f), hit_vis)
    return pair_score, wall_score
