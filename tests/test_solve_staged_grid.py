"""The staged search of three free normal forces (forcetopo.photo.solve.propagation.
staged_grid) on disks loaded beyond two fringes at their centre, with blur 1.5 px: rendered
by the independent forward model (forcetopo.photo.render.image), one or more contacts of
each disk known (their true forces), the three others searched."""

from __future__ import annotations

import numpy as np
import pytest

from forcetopo.photo.solve.disk_fit import _disk_crop, _select_pixels, balanced_basis
from forcetopo.photo.solve.packing_fit import _exclusion, _resolvable_load, _stride
from forcetopo.photo.solve.propagation import free_loads, staged_grid
from test_solve_multifringe import FSIGMA, M_PER_PX, photo

BLUR = 1.5


def _search(image, center, radius, ang, known, values):
    """staged_grid on one disk as the propagation scores it (the blurred model on the disk's
    grid, the contacts' unresolved pixels left out)."""
    z = ang.size
    T, _, _ = balanced_basis(ang)
    b, M = free_loads(T, known, values)
    mean = float(np.mean(values[0, known]))
    stride = _stride(radius, 0.9, 4000)
    crop = _disk_crop(center, radius, ang, image.shape, m_per_px=M_PER_PX, mask=0.9,
                      blur=BLUR, stride=stride)
    ex = _exclusion(np.full(z, 2.0 * mean / (FSIGMA * M_PER_PX)), stride, BLUR, radius)
    px = _select_pixels(crop, image, radius, ang, ex)
    sel = px.grid[1]
    near = np.min(np.hypot(crop.dx[sel, None] - radius * np.cos(ang)[None, :],
                           crop.dy[sel, None] - radius * np.sin(ang)[None, :]), axis=1) / radius
    upper = 2.0 * _resolvable_load(radius, stride) * FSIGMA * radius * M_PER_PX
    return staged_grid(crop.D, crop.S, crop.shape, sel, px.obs, b, M, mean, near, upper=upper,
                       fsigma=FSIGMA, field="dark", gain=1.0, offset=0.0, blur=BLUR / stride)


@pytest.mark.slow
@pytest.mark.parametrize("level, seed", [(3.5, 3), (4.0, 8)])
def test_three_free_normal_forces_found_beyond_two_fringes_with_blur_1p5(level, seed):
    # the 3 x 3 packing with every disk at a mean load of 3.5-4 fsigma R (centre orders
    # of 2-4), noise 0.05: on every disk with four or more contacts, the first z - 3
    # contacts given their true forces, the three others found within 3 % of the disk's
    # mean normal force (the last stage's step; the truth's minimum is +-2-4 % wide there)
    centers, radii, contacts, fn, ft, image = photo(level, BLUR, seed)
    tried = 0
    for k in range(radii.size):
        idx, ang = contacts.of_disk(k)
        if idx.size < 4:
            continue
        known = np.arange(idx.size) < idx.size - 3
        values = np.vstack([fn[idx], ft[idx]])
        q = _search(image, centers[k], radii[k], ang, known, values)
        assert q is not None
        # within 3 % of the disk's mean normal force (the metric of the benchmarks)
        error = np.abs(q - fn[idx][~known]) / np.mean(fn[idx])
        assert error.max() < 0.03, (k, error)
        tried += 1
    assert tried >= 5
