"""The colour fit (``forcetopo.photo.solve.colour_fit``). Known truth: a row of three disks
between walls rendered in three channels, each with its own stress-optic coefficient (the
ratios of a camera's red, green and blue bands for ``fσ ∝ λ``), gain and offset: the ratios
are measured back from the fringes, and the three-channel fit recovers the rendered forces
from a monochrome solution whose loads are off."""

import dataclasses

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.solve.colour_fit import channel_fsigma_ratios, colour_image, refine_colour
from forcetopo.photo.solve.packing_fit import model_image, solve_packing
from photo_cases import FSIGMA, M_PER_PX, disk_row, row_loads

RATIOS = (1.13, 1.0, 0.87)


def _render(load, seed=0):
    centers, radii, contacts = disk_row(squeezed=True)
    fn, ft = row_loads(contacts, load)
    shape = (100, 260)
    rng = np.random.default_rng(seed)
    rgb = np.empty(shape + (3,))
    for c, (ratio, gain, offset) in enumerate(zip(RATIOS, (0.3, 0.5, 0.4), (0.1, 0.3, 0.2))):
        model = model_image(shape, centers, radii, contacts, fn, ft, fsigma=FSIGMA * ratio,
                            m_per_px=M_PER_PX, field="light", gain=gain, offset=offset)
        rgb[:, :, c] = np.where(np.isfinite(model), model, 0.9) + rng.normal(0, 0.01, shape)
    return rgb, centers, radii, contacts, fn, ft


def test_ratios_measured_back_from_the_fringes():
    rgb, centers, radii, contacts, fn, ft = _render(1.4)
    sol = solve_packing(rgb[:, :, 1], centers, radii, contacts, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="light", blur=0.0, fit_gain=True)
    ratios, disks = channel_fsigma_ratios(rgb, centers, radii, contacts, sol.fn, sol.ft,
                                          sol.r2, fsigma=FSIGMA, m_per_px=M_PER_PX,
                                          field="light", reference=1)
    assert len(disks) == 3
    assert np.allclose(ratios, RATIOS, atol=0.02), ratios


def test_colour_fit_recovers_the_forces_from_loads_that_are_off():
    rgb, centers, radii, contacts, fn, ft = _render(1.4, seed=1)
    green = rgb[:, :, 1]
    sol = solve_packing(green, centers, radii, contacts, fsigma=FSIGMA, m_per_px=M_PER_PX,
                        field="light", blur=0.0, fit_gain=True)
    off = dataclasses.replace(sol, fn=sol.fn * 0.8, ft=sol.ft * 0.8)
    out = refine_colour(rgb, centers, radii, off, reference=1, photo=green, ratios=RATIOS)
    err = np.max(np.abs(out.fn - fn)) / np.mean(fn)
    assert err < 0.03, err
    assert np.all(out.r2 > 0.95)
    assert out.params["colour"]["ratios"] == list(RATIOS)
    # the ratios measured at the fit's own loads
    measured = refine_colour(rgb, centers, radii, sol, reference=1, photo=green)
    assert np.allclose(measured.params["colour"]["ratios"], RATIOS, atol=0.02)


def test_colour_needs_three_channels():
    with pytest.raises(InputError, match="RGB"):
        colour_image(np.zeros((10, 10)))
