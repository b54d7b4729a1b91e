"""The overlay of disks, contacts and walls on a photo."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo import draw_overlay, write_overlay_png
from forcetopo.photo.overlay import OVERLAY_COLORS


def _near(out, row, col, colour, reach=1):
    patch = out[max(0, row - reach):row + reach + 1, max(0, col - reach):col + reach + 1]
    return np.any(np.all(np.abs(patch.astype(int) - colour) < 60, axis=-1))


def test_overlay_draws_disks_contacts_boundary_contacts_and_walls(tmp_path):
    image = np.zeros((100, 160))
    centers = np.array([[50.0, 40.0], [50.0, 100.0]])
    radii = np.array([30.0, 30.0])
    out = draw_overlay(image, centers, radii, contacts=[[0, 1]],
                       boundary_contacts=[[1, -math.pi / 2]],  # the top of disk 1 (y down)
                       walls=[[[5.0, 0.0], [5.0, 159.0]]], thickness=1)
    assert out.shape == (100, 160, 3) and out.dtype == np.uint8
    assert _near(out, 50, 10, OVERLAY_COLORS["disk"])          # left edge of disk 0
    assert _near(out, 50, 70, OVERLAY_COLORS["contact"])       # between the centres
    assert _near(out, 20, 100, OVERLAY_COLORS["boundary"], 2)  # rim point at -pi/2: row 20
    assert _near(out, 5, 130, OVERLAY_COLORS["wall"])
    assert not out[90:, 140:].any()                            # nothing drawn elsewhere
    write_overlay_png(tmp_path / "o.png", out)
    import cv2

    back = cv2.imread(str(tmp_path / "o.png"))[:, :, ::-1]
    np.testing.assert_array_equal(back, out)


def test_overlay_keeps_uint8_colour_and_checks_indices():
    rgb = np.full((40, 40, 3), 7, np.uint8)
    out = draw_overlay(rgb, np.zeros((0, 2)), np.zeros(0))
    np.testing.assert_array_equal(out, rgb)
    with pytest.raises(InputError, match="contacts name disks"):
        draw_overlay(rgb, [[20.0, 20.0]], [5.0], contacts=[[0, 1]])
    with pytest.raises(InputError, match="boundary contact on disk 3"):
        draw_overlay(rgb, [[20.0, 20.0]], [5.0], boundary_contacts=[[3, 0.0]])
    with pytest.raises(InputError, match="centres but"):
        draw_overlay(rgb, [[20.0, 20.0]], [5.0, 6.0])
