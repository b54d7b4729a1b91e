"""Kernels of forcetopo.homology run as plain Python (as under NUMBA_DISABLE_JIT=1)."""

import numpy as np

from forcetopo.homology import _kernels


def test_bucket_order_top_level_of_uint8_levels_without_jit():
    """Regression: with 255 thresholds, levels are uint8 and level 255 + 1 wrapped to 0 in
    plain Python (IndexError or wrong buckets in the NUMBA_DISABLE_JIT coverage run)."""
    levels = np.array([255, 0, 255, 3, 254], dtype=np.uint8)
    for kernel in (_kernels.bucket_order, _kernels.bucket_order.py_func):
        order = np.empty(levels.size, dtype=np.int32)
        starts = np.empty(255 + 2, dtype=np.int64)
        kernel(levels, 255, order, starts)
        assert order.tolist() == [1, 3, 4, 0, 2]
        assert starts[[0, 1, 4, 255, 256]].tolist() == [0, 1, 2, 3, 5]
