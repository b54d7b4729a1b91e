"""B0 and B1 of binary images by plain labelling (scipy), the closed-pixel convention of
docs/model.md: 8-connected foreground, holes = 4-connected background components that
do not reach the outside (the image is padded with background)."""

import numpy as np
from scipy import ndimage

EIGHT = np.ones((3, 3), dtype=bool)


def betti_oracle(binary):
    binary = np.asarray(binary, dtype=bool)
    _, b0 = ndimage.label(binary, structure=EIGHT)
    padded = np.pad(~binary, 1, constant_values=True)
    _, nbg = ndimage.label(padded)  # default structure: 4-connectivity
    return int(b0), int(nbg - 1)


def components(binary):
    labels, n = ndimage.label(np.asarray(binary, dtype=bool), structure=EIGHT)
    return labels, int(n)
