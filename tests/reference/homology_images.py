"""Random test images for the homology tests (deterministic given an rng)."""

from __future__ import annotations

import numpy as np


def random_shape(rng, max_side=64):
    """A shape from 1x1 up, with a fair share of single rows and columns."""
    kind = rng.integers(4)
    if kind == 0:
        return 1, int(rng.integers(1, max_side + 1))
    if kind == 1:
        return int(rng.integers(1, max_side + 1)), 1
    side = max(1, max_side // 4) if kind == 2 else max_side
    return int(rng.integers(1, side + 1)), int(rng.integers(1, side + 1))


def disks_image(rng, shape, n_disks, radius_range=(0.5, 6.0), n_values=None):
    """Overlapping disks, each painted with a random value (later ones on top), background 0.

    With ``n_values`` the values are integers ``1..n_values`` (many ties).
    """
    height, width = shape
    img = np.zeros(shape)
    rows, cols = np.mgrid[0:height, 0:width]
    for _ in range(n_disks):
        r0 = rng.uniform(-2, height + 2)
        c0 = rng.uniform(-2, width + 2)
        rad = rng.uniform(*radius_range)
        value = rng.integers(1, n_values + 1) if n_values else rng.uniform(0.1, 3.0)
        img[(rows - r0) ** 2 + (cols - c0) ** 2 <= rad * rad] = value
    return img


def random_image(rng, max_side=64):
    """One image of a random family: uniform noise, integer noise (ties), binary noise at a
    random density, overlapping disks (distinct or tied values), constant, float32 values
    that are not float64 round numbers, signed zeros with negatives, signed integers."""
    shape = random_shape(rng, max_side)
    family = rng.integers(9)
    if family == 6:  # float32(0.1 k) != 0.1 k: compared with float64 thresholds
        return (rng.integers(0, 6, size=shape) * np.float32(0.1)).astype(np.float32)
    if family == 7:  # -0.0 and 0.0 have different bits but are the same level
        return rng.choice(np.array([-0.0, 0.0, -1.5, 2.0]), size=shape)
    if family == 8:
        dtype = (np.int8, np.int16, np.int32, np.int64)[int(rng.integers(4))]
        return rng.integers(-3, 3, size=shape).astype(dtype)
    if family == 0:
        return rng.random(shape)
    if family == 1:
        return rng.integers(0, rng.integers(2, 6), size=shape).astype(float)
    if family == 2:
        return (rng.random(shape) < rng.uniform(0.1, 0.9)).astype(float)
    if family == 3:
        n = int(rng.integers(1, 4 + shape[0] * shape[1] // 20))
        return disks_image(rng, shape, n)
    if family == 4:
        n = int(rng.integers(1, 4 + shape[0] * shape[1] // 20))
        return disks_image(rng, shape, n, n_values=int(rng.integers(1, 4)))
    return np.full(shape, float(rng.integers(-2, 3)))


def probe_thresholds(image):
    """Thresholds hitting every distinct value exactly (ties), every gap between consecutive
    values, and both sides of the range."""
    values = np.unique(np.asarray(image, dtype=np.float64))
    mids = (values[1:] + values[:-1]) / 2
    return np.concatenate([[values[0] - 1.0], values, mids, [values[-1] + 1.0]])
