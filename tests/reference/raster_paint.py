"""Slow, obvious twin of forcetopo.raster.paint_disks (pure Python loops over every pixel)."""

import math

import numpy as np


def paint_disks_naive(shape, centers, radii, values, pairs, shrink, neck):
    """Paint by testing every pixel against every disk, then walk every contact line."""
    height, width = shape
    image = np.zeros(shape)
    mask = np.zeros(shape, dtype=bool)

    def put(row, col, value):
        if 0 <= row < height and 0 <= col < width:
            mask[row, col] = True
            image[row, col] = max(image[row, col], value)

    for (r, c), rad, val in zip(centers, radii, values):
        for row in range(height):
            for col in range(width):
                if (row - r) ** 2 + (col - c) ** 2 <= (rad - shrink) ** 2 and rad > shrink:
                    put(row, col, val)
        put(math.floor(r + 0.5), math.floor(c + 0.5), val)
    for i, j in pairs:
        value = min(values[i], values[j])
        (ri, ci), (rj, cj) = centers[i], centers[j]
        # Same line: along the dominant axis, the pixel whose centre is nearest the line.
        if abs(cj - ci) >= abs(rj - ri):
            a0, a1 = math.floor(ci + 0.5), math.floor(cj + 0.5)
            slope = (rj - ri) / (cj - ci) if cj != ci else 0.0
            for a in range(min(a0, a1), max(a0, a1) + 1):
                put(math.floor(ri + 0.5 + (a - ci) * slope), a, value)
        else:
            a0, a1 = math.floor(ri + 0.5), math.floor(rj + 0.5)
            slope = (cj - ci) / (rj - ri)
            for a in range(min(a0, a1), max(a0, a1) + 1):
                put(a, math.floor(ci + 0.5 + (a - ri) * slope), value)
    for i, j in pairs:
        gap = math.dist(centers[i], centers[j]) - radii[i] - radii[j]
        for row in range(height):
            for col in range(width):
                di = max(math.hypot(row - centers[i][0], col - centers[i][1]) - radii[i], 0.0)
                dj = max(math.hypot(row - centers[j][0], col - centers[j][1]) - radii[j], 0.0)
                g = max(gap, 0.0)
                if di + dj <= neck + g + min(g, 1.0):  # JOIN_GAP = 1
                    put(row, col, min(values[i], values[j]))
    return image, mask
