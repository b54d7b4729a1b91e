"""Synthetic photoelastic photos: disks under contact forces seen through a polariscope.

Each disk's stress is the Flamant sum of :mod:`.stress` (forces in N, the disk radius in metres
through the ``m_per_px`` scale, so stress in N/m and no thickness); each pixel of a disk shows
``offset + gain * I``, ``I = sin^2(pi (sigma_1 - sigma_2) / fsigma)`` (dark field) or ``cos^2``
(light field), the background shows ``background`` (by default what unloaded material shows:
black in a dark field, ``offset + gain`` in a light field). Then, in the order a camera applies
them: Gaussian blur (optics), additive Gaussian noise (sensor, seeded), clipping to ``[0, 1]``
and the gamma encoding ``v ** (1 / gamma)``. One ``fsigma`` per channel makes a colour photo
(a white-light polariscope seen through R, G, B filters, each with its own fringe constant).

Pixels: pixel ``(row, col)`` has its centre at those integer coordinates. A pixel belongs to a
disk when its centre is within ``r`` of the disk centre and shows the intensity at its centre;
with ``supersample = s`` each pixel is the mean of ``s x s`` samples at the centres of its
sub-pixels (disk edges and fringes finer than a pixel are then averaged, as on a sensor).
Where disks overlap (simulated packings), a sample goes to the disk of smallest power distance
``|x - c|^2 - r^2``: the boundary is the radical line through the two circles' intersection
points, i.e. the contact plane (ties go to the lower index).

Cost: ``O(P K)`` for ``P`` disk samples (pixels times ``s^2``) and ``K`` contacts per disk, one
serial Numba loop; a 1000-disk photo at 80 px per disk diameter takes about a second
(``docs/benchmarks.md``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field

import numpy as np

from ... import defaults
from ..._numba import jit
from ...errors import InputError
from .scene import Scene, disk_loads
from .stress import DEFAULT_CORE, FIELDS, _flamant_sum, contact_forces

__all__ = ["Optics", "RenderedPhoto", "render_photo", "MAX_PIXELS"]

#: Largest photo :func:`render_photo` makes (pixels times channels), about 1.6 GB of float64.
MAX_PIXELS = 200_000_000


@dataclass(frozen=True)
class Optics:
    """The polariscope and camera of a synthetic photo.

    Attributes
    ----------
    fsigma : float or tuple of float
        Stress-optic coefficient [N/m] (one fringe order per ``fsigma`` of ``sigma_1 -
        sigma_2``); a tuple gives one per channel (e.g. R, G, B).
    m_per_px : float
        Scale [m per pixel].
    field : {"dark", "light"}
        Polariscope field.
    gain, offset : float
        A disk pixel is ``offset + gain * I`` before blur and noise.
    background : float, optional
        Value outside the disks; default that of unloaded material, ``offset`` in a dark
        field and ``offset + gain`` in a light field (an empty polariscope).
    blur : float
        Standard deviation of the Gaussian blur [pixels]; 0 = none.
    noise : float
        Standard deviation of the additive Gaussian noise (after the blur); 0 = none.
    gamma : float
        Encoding exponent: the stored value is ``v ** (1 / gamma)`` (1 = linear).
    supersample : int
        Samples per pixel side (1 = the pixel centre only).
    legacy : bool
        Use PeGS's stress engine before its 2023 fix (:func:`.stress.disk_stress`): wrong
        physics, for matching images made with it.
    core : float
        Regularisation length at contact points, a fraction of each radius
        (:mod:`.stress`).
    """

    fsigma: float | tuple[float, ...]
    m_per_px: float
    field: str = defaults.POLARISCOPE_FIELD
    gain: float = defaults.RENDER_GAIN
    offset: float = defaults.RENDER_OFFSET
    background: float | None = None
    blur: float = defaults.OPTICS_BLUR
    noise: float = defaults.RENDER_NOISE
    gamma: float = defaults.RENDER_GAMMA
    supersample: int = defaults.RENDER_SUPERSAMPLE
    legacy: bool = False
    core: float = DEFAULT_CORE

    def __post_init__(self):
        fs = np.atleast_1d(np.asarray(self.fsigma, dtype=float))
        if fs.ndim != 1 or fs.size == 0 or not (np.isfinite(fs).all() and (fs > 0).all()):
            raise InputError(f"fsigma must be one or more positive numbers [N/m], got "
                             f"{self.fsigma!r}")
        object.__setattr__(self, "fsigma", float(fs[0]) if fs.size == 1 else
                           tuple(float(v) for v in fs))
        if self.field not in FIELDS:
            raise InputError(f"field must be one of {', '.join(FIELDS)}, got {self.field!r}")
        def number(name, ok, what):
            v = getattr(self, name)
            if not (isinstance(v, numbers.Real) and not isinstance(v, bool)
                    and math.isfinite(v) and ok(v)):
                raise InputError(f"{name} must be {what}, got {v!r}")
            object.__setattr__(self, name, float(v))

        for name in ("m_per_px", "gamma", "core"):
            number(name, lambda v: v > 0, "a number > 0")
        for name in ("blur", "noise"):
            number(name, lambda v: v >= 0, "a number >= 0")
        for name in ("gain", "offset"):
            number(name, lambda v: True, "a finite number")
        if self.background is None:
            object.__setattr__(self, "background", self.offset + (
                self.gain if self.field == "light" else 0.0))
        number("background", lambda v: True, "a finite number")
        if not (isinstance(self.supersample, (int, np.integer)) and 1 <= self.supersample <= 16):
            raise InputError(f"supersample must be an integer 1..16, got {self.supersample!r}")

    @property
    def channels(self) -> int:
        """Number of channels (1 = grey)."""
        return 1 if isinstance(self.fsigma, float) else len(self.fsigma)

    def as_dict(self) -> dict:
        """JSON-ready parameters (for provenance)."""
        d = asdict(self)
        d["fsigma"] = list(self.fsigma) if self.channels > 1 else self.fsigma
        return d


@dataclass(frozen=True)
class RenderedPhoto:
    """A synthetic photo.

    Attributes
    ----------
    image : (H, W) or (H, W, C) ndarray of float64
        Values in ``[0, 1]`` (after blur, noise, clipping and gamma).
    labels : (H, W) ndarray of int32
        The disk owning each pixel centre (``-1`` background): the mask a solver fits.
    optics : Optics
    seed : int or None
        Seed of the noise.
    parameters : dict
        JSON-ready record of the optics, seed, shape and counts (provenance).
    """

    image: np.ndarray
    labels: np.ndarray
    optics: Optics
    seed: int | None = None
    parameters: dict = field(default_factory=dict)


@jit
def _owns(d, x, y, rows, cols, radii, nbr_start, nbrs):
    """True when sample (x = col, y = row) [px] inside disk ``d`` belongs to it (smallest
    power distance among the overlapping disks containing it, ties to the lower index)."""
    dx = x - cols[d]
    dy = y - rows[d]
    power = dx * dx + dy * dy - radii[d] * radii[d]
    for q in range(nbr_start[d], nbr_start[d + 1]):
        e = nbrs[q]
        ex = x - cols[e]
        ey = y - rows[e]
        pe = ex * ex + ey * ey - radii[e] * radii[e]
        if pe <= 0.0 and (pe < power or (pe == power and e < d)):
            return False
    return True


@jit
def _render_kernel(rows, cols, radii, m_per_px, start, px, py, nx, ny, fx, fy, s2, core_frac,
                   nbr_start, nbrs, inv_fsigma, dark, ss, out, cover, labels):
    """Accumulate into ``out`` (H, W, C) the mean over each pixel's ``ss x ss`` samples of the
    fringe intensity of the disk owning the sample, into ``cover`` (H, W) the fraction of the
    samples on a disk, and into ``labels`` the owner of each pixel centre."""
    height, width, n_channels = out.shape
    weight = 1.0 / (ss * ss)
    for d in range(radii.size):
        r = radii[d]
        r2 = r * r
        core = core_frac * r * m_per_px
        r0 = max(0, int(math.ceil(rows[d] - r - 0.5)))
        r1 = min(height - 1, int(math.floor(rows[d] + r + 0.5)))
        c0 = max(0, int(math.ceil(cols[d] - r - 0.5)))
        c1 = min(width - 1, int(math.floor(cols[d] + r + 0.5)))
        for pr in range(r0, r1 + 1):
            for pc in range(c0, c1 + 1):
                dy = pr - rows[d]
                dx = pc - cols[d]
                if dx * dx + dy * dy <= r2 and _owns(d, pc, pr, rows, cols, radii, nbr_start,
                                                     nbrs):
                    labels[pr, pc] = d
                for u in range(ss):
                    y = pr + (u + 0.5) / ss - 0.5
                    dy = y - rows[d]
                    for v in range(ss):
                        x = pc + (v + 0.5) / ss - 0.5
                        dx = x - cols[d]
                        if dx * dx + dy * dy > r2:
                            continue
                        if not _owns(d, x, y, rows, cols, radii, nbr_start, nbrs):
                            continue
                        a, b, c = _flamant_sum(dx * m_per_px, dy * m_per_px, start[d],
                                               start[d + 1], px, py, nx, ny, fx, fy, core, s2)
                        delta = math.sqrt((a - b) * (a - b) + 4.0 * c * c)
                        for ch in range(n_channels):
                            s = math.sin(math.pi * delta * inv_fsigma[ch])
                            intensity = s * s if dark else 1.0 - s * s
                            out[pr, pc, ch] += weight * intensity
                        cover[pr, pc] += weight


def _overlap_lists(centers, radii):
    """CSR lists of the disks each disk overlaps (centre distance < r_i + r_j)."""
    from scipy.spatial import cKDTree

    n = radii.size
    pairs = cKDTree(centers).query_pairs(2.0 * float(radii.max()), output_type="ndarray")
    if pairs.size:
        dist = np.hypot(*(centers[pairs[:, 0]] - centers[pairs[:, 1]]).T)
        pairs = pairs[dist < radii[pairs[:, 0]] + radii[pairs[:, 1]]]
    both = np.concatenate([pairs, pairs[:, ::-1]]) if pairs.size else np.zeros((0, 2), np.int64)
    order = np.argsort(both[:, 0], kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(both[:, 0], minlength=n), out=start[1:])
    return start, np.ascontiguousarray(both[order, 1], dtype=np.int64)


def render_photo(scene: Scene, optics: Optics, *, seed: int | None = None) -> RenderedPhoto:
    """Render a synthetic photoelastic photo of ``scene`` (disks in pixels, forces in N).

    Parameters
    ----------
    scene : Scene
        Disks (0-based ``(row, col)`` centres and radii [pixels]), contact forces [N] and the
        image shape (:mod:`.scene`).
    optics : Optics
        Fringe constant(s), scale, field, gain/offset/background, blur, noise, gamma,
        supersampling.
    seed : int, optional
        Seed of the noise (``numpy.random.default_rng``); needed for a reproducible noisy photo.

    Returns
    -------
    RenderedPhoto
        ``image`` is ``(H, W)`` for one ``fsigma``, ``(H, W, C)`` for several.

    Raises
    ------
    InputError
        Bad contacts (:meth:`.scene.ContactForces.validate`) or a photo above
        :data:`MAX_PIXELS`.

    Notes
    -----
    Module docstring: pixel membership, overlaps, order of the camera effects, cost. Forces are
    not required to balance; unbalanced loads give the Flamant sum all the same (not a disk
    solution).

    Examples
    --------
    >>> from forcetopo.photo.render.scene import ContactForces, Scene
    >>> scene = Scene.build([[20.0, 20.0]], [15.0],
    ...                     ContactForces.from_arrays([0, 0], [-1, -1], [2.0, 2.0], [0.0, 0.0],
    ...                                               [math.pi / 2, -math.pi / 2]))
    >>> photo = render_photo(scene, Optics(fsigma=100.0, m_per_px=1e-4))
    >>> photo.image.shape, int((photo.labels == 0).sum()) > 600
    ((37, 37), True)
    """
    height, width = scene.shape
    channels = optics.channels
    if height * width * channels > MAX_PIXELS:
        raise InputError(f"a {height} x {width} photo with {channels} channel(s) is above the "
                         f"limit of {MAX_PIXELS} values; render a smaller region or fewer "
                         "pixels per disk")
    loads = disk_loads(scene.centers, scene.contacts)
    radii_m = (scene.radii * optics.m_per_px)[np.repeat(np.arange(scene.radii.size),
                                                        np.diff(loads.start))]
    nx, ny = np.cos(loads.angle), np.sin(loads.angle)
    fx, fy = contact_forces(loads.angle, loads.fn, loads.ft)
    s2 = (loads.ft / (math.pi * radii_m) if optics.legacy else np.zeros_like(loads.ft))
    nbr_start, nbrs = _overlap_lists(scene.centers, scene.radii)
    out = np.zeros((height, width, channels))
    cover = np.zeros((height, width))
    labels = np.full((height, width), -1, dtype=np.int32)
    inv_fs = 1.0 / np.atleast_1d(np.asarray(optics.fsigma, dtype=float))
    _render_kernel(
        np.ascontiguousarray(scene.centers[:, 0]), np.ascontiguousarray(scene.centers[:, 1]),
        scene.radii, float(optics.m_per_px), loads.start,
        np.ascontiguousarray(radii_m * nx), np.ascontiguousarray(radii_m * ny),
        np.ascontiguousarray(nx), np.ascontiguousarray(ny), np.ascontiguousarray(fx),
        np.ascontiguousarray(fy), np.ascontiguousarray(s2), float(optics.core), nbr_start,
        nbrs, inv_fs, optics.field == "dark", int(optics.supersample), out, cover, labels,
    )
    image = optics.gain * out
    image += (optics.offset * cover + optics.background * (1.0 - cover))[:, :, None]
    if optics.blur > 0:
        from scipy.ndimage import gaussian_filter

        image = gaussian_filter(image, sigma=(optics.blur, optics.blur, 0), mode="nearest")
    if optics.noise > 0:
        image += np.random.default_rng(seed).normal(0.0, optics.noise, image.shape)
    np.clip(image, 0.0, 1.0, out=image)
    if optics.gamma != 1.0:
        image **= 1.0 / optics.gamma
    if channels == 1:
        image = image[:, :, 0]
    return RenderedPhoto(image=image, labels=labels, optics=optics, seed=seed,
                         parameters={"optics": optics.as_dict(), "seed": seed,
                                     "shape": [height, width], "disks": int(scene.radii.size),
                                     "contacts": len(scene.contacts)})
