"""Synthetic photoelastic photos for the tests: disks under diametral load in a dark- or
light-field polariscope (an intensity model, not a stress solution)."""

import numpy as np


def fringe_photo(forces, shape=(120, 360), *, field="dark", texture=0.0, seed=0):
    """Disks under diametral load (contacts at top and bottom) in a dark- or light-field
    polariscope: fringe order ``N = f * r / (distance to the nearer contact + r / 4)``,
    ``I = 0.8 sin^2(pi N)`` (dark field, black background) or ``0.8 cos^2(pi N) + 0.1``
    (light field, background 0.95), plus uniform surface texture of amplitude ``texture``."""
    rng = np.random.default_rng(seed)
    image = np.full(shape, 0.0 if field == "dark" else 0.95)
    rows, cols = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    centers, radii = [], []
    r = 40.0
    for k, f in enumerate(forces):
        c = (60.0, 45.0 + 90.0 * k)
        inside = np.hypot(rows - c[0], cols - c[1]) <= r
        near = np.minimum(np.hypot(rows - (c[0] - r), cols - c[1]),
                          np.hypot(rows - (c[0] + r), cols - c[1]))
        order = f * r / (near + r / 4)
        level = (0.8 * np.sin(np.pi * order) ** 2 if field == "dark"
                 else 0.8 * np.cos(np.pi * order) ** 2 + 0.1)
        image[inside] = level[inside]
        centers.append(c)
        radii.append(r)
    if texture:
        image += texture * rng.uniform(-1, 1, size=shape)
    return np.clip(image, 0, 1), np.array(centers), np.array(radii)
