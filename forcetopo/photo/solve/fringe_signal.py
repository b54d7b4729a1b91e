"""Which disks of a photo carry fringe signal (``docs/solve.md``, *Disks without fringe signal*).

A disk whose contacts carry no load (or a load below what the photo resolves) shows no
isochromatic fringes: its pixels are the illumination over it and the texture of its
material (mottle, scratches, dust). Its ``R²`` is then not a measure of the fit: the model
has nothing to explain but that texture, and a fit that is free to load the disk paints the
texture with fine fringes at a low gain, loads that the photo does not show.

:func:`fringe_signal` measures, from the photo alone, how much each disk's pixels vary
beyond a smooth background, and splits off the disks at the photo's texture level:

- **the measure.** Within :data:`SIGNAL_MASK` of each radius, the variance left after the
  smooth background the fit uses (offset, gradient and radial term, regressed per disk:
  :func:`~forcetopo.photo.solve.disk_fit.background_level`). On a **colour photo in white
  light** (three channels that all carry the disks' light) it is taken of the chroma, each
  channel less the mean of the three: the retardation of a loaded disk transmits each
  wavelength differently (the isochromatics are coloured), while the texture of the material
  and the illumination's unevenness dim all wavelengths alike and mostly cancel in the
  chroma. On a monochrome photo (one channel carries light: a grey photo, a single-colour
  illumination, or one channel of a two-colour photo) it is taken of the photoelastic channel.
- **the split.** Fringes add to the texture, which is about the same on every disk of a
  photo. Sorted, the measures of a photo with disks without fringes fall into a group at the
  texture's level and, apart from it, the disks with fringes. The disks below the largest
  ratio between consecutive sorted measures are signal-free when that ratio is at least
  :data:`SIGNAL_GAP` and they are at least :data:`MIN_GROUP` disks (one odd disk is not a
  population); otherwise no disk is (a continuum of loads, every disk loaded, or too few
  disks to tell). No threshold is in absolute units, so neither the exposure nor the field
  nor the camera enters.

This is a classification of the photo, made before any fit; the solver then fits the
signal-free disks as unloaded (``solve_packing(..., unloaded=)``) and their ``R²`` is
reported apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import InputError

__all__ = ["SIGNAL_MASK", "SIGNAL_GAP", "MIN_GROUP", "COLOUR_FRACTION", "FringeSignal",
           "fringe_signal", "colour_photo", "signal_free"]

#: The measure is taken within this fraction of each radius (the rim and its dark edge out).
SIGNAL_MASK = 0.8

#: Consecutive sorted measures this many times apart split the signal-free disks from the
#: others [variance ratio; 3 is a ratio of 1.7 in standard deviation: fringes of the texture's
#: own contrast added to it double its variance, so the gap asks for more than that].
SIGNAL_GAP = 3.0

#: The signal-free group must hold at least this many disks.
MIN_GROUP = 2

#: A photo is a white-light colour photo when each of its three channels' median over the
#: disks is at least this fraction of the brightest channel's (the Gsq photos' weakest
#: channel, red, is 0.65 of their green; PeGS's two-colour Step09 photos, red light for
#: detection and green for the fringes, have blue at 0.36 of red and are monochrome by this
#: rule; test.jpg's green and blue are ~0: the value sits between the kinds measured).
COLOUR_FRACTION = 0.5


@dataclass(frozen=True)
class FringeSignal:
    """Each disk's fringe signal and the disks without any.

    Attributes
    ----------
    measure : (N,) ndarray
        Variance over the disk beyond its smooth background [intensity², in ``[0, 1]``
        units]: of the chroma (``kind == "chroma"``) or of the photoelastic channel
        (``"channel"``); NaN for a disk with too few pixels in the photo.
    kind : {"chroma", "channel"}
    no_signal : (N,) ndarray of bool
        Disks at the photo's texture level: no fringe signal.
    gap : float
        The largest ratio between consecutive sorted measures (NaN with fewer than two).
    threshold : float
        The largest measure of a signal-free disk (NaN when there is none).
    """

    measure: np.ndarray
    kind: str
    no_signal: np.ndarray
    gap: float
    threshold: float

    def as_dict(self) -> dict:
        """What ``solve.json`` records (``provenance.fringe_signal``)."""
        def num(v):
            return float(v) if math.isfinite(v) else None
        return {"kind": self.kind, "n_no_signal": int(self.no_signal.sum()),
                "gap": num(self.gap), "threshold": num(self.threshold),
                "min_gap": SIGNAL_GAP,
                "no_signal_disks": [int(k) for k in np.flatnonzero(self.no_signal)]}


def _as_float(image: np.ndarray) -> np.ndarray:
    """Pixel values as float64 in ``[0, 1]``: uint8 divided by 255, uint16 by 65535, float
    kept as is; InputError for any other dtype."""
    image = np.asarray(image)
    if image.dtype == np.uint8:
        return image.astype(np.float64) / 255.0
    if image.dtype == np.uint16:
        return image.astype(np.float64) / 65535.0
    if image.dtype.kind == "f":
        return image.astype(np.float64)
    raise InputError(f"image must be uint8, uint16 or float, got dtype {image.dtype}")


#: At most about this many pixels of a disk are measured (every ``s``-th row and column).
MAX_PIXELS = 4000


def _disk_pixels(shape, center, radius, frac):
    """Rows, columns and offsets ``(dx, dy)`` of the pixels within ``frac`` of a disk's
    radius that lie in the photo (every ``s``-th row and column, about :data:`MAX_PIXELS`)."""
    r = float(radius)
    cy, cx = float(center[0]), float(center[1])
    m = int(math.ceil(frac * r)) + 1
    r0, r1 = max(int(round(cy)) - m, 0), min(int(round(cy)) + m + 1, shape[0])
    c0, c1 = max(int(round(cx)) - m, 0), min(int(round(cx)) + m + 1, shape[1])
    if r1 <= r0 or c1 <= c0:
        return None
    step = max(1, int(math.ceil(math.sqrt(math.pi * (frac * r) ** 2 / MAX_PIXELS))))
    yy, xx = np.mgrid[r0:r1:step, c0:c1:step]
    dy, dx = yy - cy, xx - cx
    inside = dx * dx + dy * dy <= (frac * r) ** 2
    return yy[inside], xx[inside], dx[inside], dy[inside]


def colour_photo(image: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> bool:
    """Whether ``image`` is a white-light colour photo: three channels, each with a median
    over the disks' interiors at least :data:`COLOUR_FRACTION` of the brightest one's."""
    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] != 3 or not len(radii):
        return False
    values = []
    for c, r in zip(np.asarray(centers, float), np.asarray(radii, float)):
        px = _disk_pixels(image.shape, c, r, SIGNAL_MASK)
        if px is not None and px[0].size:
            values.append(_as_float(image[px[0], px[1]]))
    if not values:
        return False
    med = np.median(np.concatenate(values), axis=0)
    return bool(med.max() > 0 and np.all(med >= COLOUR_FRACTION * med.max()))


def _detrended_variance(values: np.ndarray, dx: np.ndarray, dy: np.ndarray,
                        radius: float) -> float:
    """Variance of ``values`` (P,) or (P, C) (summed over C) less their regression on an
    offset, a gradient and a radial term (the fit's smooth background)."""
    u, v = dx / radius, dy / radius
    design = np.column_stack([np.ones(u.size), u, v, u * u + v * v - 0.5])
    coef, *_ = np.linalg.lstsq(design, values, rcond=None)
    res = values - design @ coef
    return float(np.sum(np.mean(res * res, axis=0)))


def signal_free(measure: np.ndarray, *, gap: float = SIGNAL_GAP,
                min_group: int = MIN_GROUP) -> tuple[np.ndarray, float, float]:
    """The disks below the largest ratio between consecutive sorted measures, when that
    ratio is at least ``gap`` and they are at least ``min_group``.

    Parameters
    ----------
    measure : (N,) array_like
        Each disk's fringe measure [intensity²]; NaN: not classified (signal assumed).
    gap : float
        Smallest ratio that splits, > 1.
    min_group : int
        Fewest signal-free disks.

    Returns
    -------
    no_signal : (N,) ndarray of bool
    largest_gap : float
        The largest ratio found (NaN with fewer than two finite measures).
    threshold : float
        The largest signal-free measure (NaN when none).

    Examples
    --------
    >>> signal_free([1e-4, 1.2e-4, 2e-3, 5e-3])[0].tolist()
    [True, True, False, False]
    >>> signal_free([1e-4, 2e-4, 4e-4, 8e-4])[0].tolist()
    [False, False, False, False]
    """
    m = np.asarray(measure, dtype=float).ravel()
    out = np.zeros(m.size, dtype=bool)
    ok = np.flatnonzero(np.isfinite(m))
    if ok.size < 2:
        return out, math.nan, math.nan
    # a floor far below any photo's texture keeps log() finite on noise-free renders
    values = np.maximum(m[ok], 1e-12)
    order = np.argsort(values, kind="stable")
    logs = np.log(values[order])
    steps = np.diff(logs)
    at = int(np.argmax(steps))
    largest = float(math.exp(steps[at]))
    if largest < gap or at + 1 < min_group:
        return out, largest, math.nan
    out[ok[order[: at + 1]]] = True
    return out, largest, float(values[order[at]])


def fringe_signal(image: np.ndarray, centers: np.ndarray, radii: np.ndarray, *,
                  intensity: np.ndarray | None = None, frac: float = SIGNAL_MASK,
                  gap: float = SIGNAL_GAP) -> FringeSignal:
    """Each disk's fringe signal and the disks without any (this module's docstring).

    Parameters
    ----------
    image : (H, W) or (H, W, 3) ndarray
        The photo as read (uint8, uint16 or float; RGB order).
    centers : (N, 2) ndarray
        ``(row, col)`` 0-based [pixels].
    radii : (N,) ndarray
        [pixels]
    intensity : (H, W) ndarray, optional
        The photoelastic channel in ``[0, 1]``, measured on a monochrome photo (default: the
        image itself if grey, else its luminance).
    frac : float
        Measured within this fraction of each radius, in ``(0, 1]``.
    gap : float
        :func:`signal_free`'s smallest splitting ratio.

    Returns
    -------
    FringeSignal

    Notes
    -----
    One regression of four columns per disk over at most about :data:`MAX_PIXELS` of its
    pixels (every ``s``-th row and column): 0.1 s of CPU for test.jpg's 188 disks of radius
    ~130 px.
    """
    centers = np.asarray(centers, dtype=float).reshape(-1, 2)
    radii = np.asarray(radii, dtype=float).ravel()
    if not 0 < frac <= 1:
        raise InputError(f"frac must be a fraction of the radius in (0, 1], got {frac}")
    image = np.asarray(image)
    colour = colour_photo(image, centers, radii)
    if colour or intensity is None:
        data = image
    else:
        data = np.asarray(intensity, dtype=float)

    def values(rows, cols):
        """The measured quantity at the pixels: the chroma, the channel or the luminance."""
        v = _as_float(data[rows, cols])
        if colour:
            return v - v.mean(axis=1, keepdims=True)
        return v[:, :3] @ np.array([0.299, 0.587, 0.114]) if v.ndim == 2 else v

    measure = np.full(radii.size, np.nan)
    for k in range(radii.size):
        px = _disk_pixels(data.shape, centers[k], radii[k], frac)
        if px is None or px[0].size < 20:
            continue
        rows, cols, dx, dy = px
        measure[k] = _detrended_variance(values(rows, cols), dx, dy, radii[k])
    no_signal, largest, threshold = signal_free(measure, gap=gap)
    return FringeSignal(measure=measure, kind="chroma" if colour else "channel",
                        no_signal=no_signal, gap=largest, threshold=threshold)
