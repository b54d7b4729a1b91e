"""Slow, obvious twins of forcetopo.homology: one scipy labelling per threshold.

Foreground components: ``scipy.ndimage.label`` with the 3x3 block (8-connectivity). Holes:
label the background of the image padded with a one-pixel background frame, with the cross
(4-connectivity); every background component except the one containing the frame is a hole.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

EIGHT = np.ones((3, 3), dtype=bool)
FOUR = ndimage.generate_binary_structure(2, 1)


def hole_areas_naive(binary):
    """Areas [pixels] of the holes of a binary image, sorted."""
    padded = np.pad(np.asarray(binary, dtype=bool), 1, constant_values=False)
    labels, n = ndimage.label(~padded, structure=FOUR)
    outside = labels[0, 0]
    areas = np.bincount(labels.ravel(), minlength=n + 1)
    return sorted(int(areas[lab]) for lab in range(1, n + 1) if lab != outside)


def betti_naive(binary, min_hole_area=0):
    """(b0, b1) of a binary image, closed-pixel convention."""
    binary = np.asarray(binary, dtype=bool)
    _, b0 = ndimage.label(binary, structure=EIGHT)
    b1 = sum(1 for a in hole_areas_naive(binary) if a >= min_hole_area)
    return int(b0), int(b1)


def betti_curve_naive(image, thresholds, min_hole_area=0):
    """(b0, b1, b1_raw, foreground) arrays: ``betti_naive(image > t)`` for each threshold,
    compared in float64 (NumPy 2 compares a float32 image with a Python float in float32)."""
    image = np.asarray(image)
    out = np.zeros((4, len(thresholds)), dtype=np.int64)
    for i, t in enumerate(thresholds):
        fg = image > np.float64(t)
        b0, b1 = betti_naive(fg, min_hole_area)
        out[:, i] = b0, b1, betti_naive(fg)[1], fg.sum()
    return out
