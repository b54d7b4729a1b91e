"""Fringe intensity of a principal stress difference in monochrome or white light.

A circular polariscope in light of one wavelength shows ``sin^2(pi N)`` (dark field) of the
fringe order ``N = (sigma_1 - sigma_2) / fsigma``. A camera channel sees a band of
wavelengths: ``sin^2(pi N) = (1 - cos(2 pi N)) / 2``, averaged over a Gaussian spread of the
wavenumber about its centre (relative spread ``b``), becomes::

    (1 - V(N) cos(2 pi N)) / 2,     V(N) = exp(-decay N^2),   decay = 2 pi^2 b^2

so high fringe orders lose contrast and fade to the mean level 1/2 (the washed-out, coloured
fringes near the contacts of a white-light photo). ``decay = 0`` is monochrome light. The
light field is ``1 -`` that. ``decay`` is one number per photo and channel (the source's
spectrum times the channel's response), not a property of a disk.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["fringe_base", "fringe_slope"]


def fringe_base(phase: np.ndarray, decay: float = 0.0) -> np.ndarray:
    """Dark-field intensity ``(1 - V cos 2 phase) / 2`` in [0, 1] at ``phase = pi N``
    (``V = exp(-decay N^2)``; ``decay = 0``: ``sin^2 phase``)."""
    phase = np.asarray(phase, dtype=float)
    if decay > 0:
        n = phase / math.pi
        return 0.5 - 0.5 * np.exp(-decay * n * n) * np.cos(2.0 * phase)
    return np.sin(phase) ** 2


def fringe_slope(phase: np.ndarray, c: float, decay: float = 0.0) -> np.ndarray:
    """``d fringe_base / d delta`` at ``phase = c delta`` (``c = pi / fsigma``) [per N/m]."""
    phase = np.asarray(phase, dtype=float)
    if decay > 0:
        n = phase / math.pi
        v = np.exp(-decay * n * n)
        return v * (c * np.sin(2.0 * phase) + decay * n * (c / math.pi) * np.cos(2.0 * phase))
    return c * np.sin(2.0 * phase)
