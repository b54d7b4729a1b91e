"""Channels of a photo: one of them, as float64 intensity in ``[0, 1]``."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import defaults
from ..errors import InputError, InputTypeError
from .._validation import check_choice

__all__ = ["CHANNELS", "select_channel"]

#: Channels :func:`select_channel` knows. ``luminance`` is Rec. 601 luma
#: ``0.299 R + 0.587 G + 0.114 B`` (what OpenCV and MATLAB's rgb2gray use).
CHANNELS = defaults.CHANNELS


def select_channel(image: ArrayLike, channel: str = defaults.CHANNEL) -> np.ndarray:
    """One channel of a photo as float64 intensity in ``[0, 1]``.

    Parameters
    ----------
    image : (H, W) or (H, W, 3) array_like
        uint8 (divided by 255), uint16 (by 65535) or float (kept as is); colour in RGB order.
    channel : {"luminance", "red", "green", "blue"}
        Grey images have one channel, returned whatever is asked.

    Returns
    -------
    (H, W) ndarray of float64
    """
    check_choice("channel", channel, CHANNELS)
    image = np.asarray(image)
    if image.dtype == np.uint8:
        scale = 255.0
    elif image.dtype == np.uint16:
        scale = 65535.0
    elif image.dtype.kind == "f":
        scale = 1.0
    else:
        raise InputTypeError(f"image must be uint8, uint16 or float, got dtype {image.dtype}")
    if image.ndim == 2:
        out = image.astype(np.float64)
    elif image.ndim == 3 and image.shape[2] == 3:
        if channel == "luminance":
            out = image.astype(np.float64) @ np.array([0.299, 0.587, 0.114])
        else:
            out = image[:, :, CHANNELS.index(channel) - 1].astype(np.float64)
    else:
        raise InputError(f"image must have shape (H, W) or (H, W, 3), got {image.shape}")
    return np.ascontiguousarray(out / scale)

