"""16-bit PNG / float TIFF export with the scale recorded; the colour rendering."""

import cv2
import numpy as np
import pytest

from forcetopo.errors import FormatError, InputError
from forcetopo.raster import (
    atomic_write,
    force_image,
    read_png16,
    read_tiff_float,
    render_force_image,
    write_png16,
    write_tiff_float,
)


@pytest.fixture
def fimage():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 6, size=(20, 2))
    return force_image(pos, np.full(20, 0.5), rng.exponential(size=20), resolution=8)


def test_png16_round_trip(tmp_path, fimage):
    meta = {"resolution": fimage.resolution, "origin": list(fimage.origin)}
    scale = write_png16(tmp_path / "f.png", fimage.image, metadata=meta)
    assert scale == 1e-3
    back, got = read_png16(tmp_path / "f.png")
    assert np.max(np.abs(back - fimage.image)) <= scale / 2 + 1e-12
    assert got["scale"] == scale and got["resolution"] == 8.0
    raw = cv2.imread(str(tmp_path / "f.png"), cv2.IMREAD_UNCHANGED)  # any reader: 16-bit grey
    assert raw.dtype == np.uint16 and raw.shape == fimage.image.shape
    big = fimage.image * 1000  # does not fit 16 bits at 1e-3
    scale = write_png16(tmp_path / "big.png", big)
    assert np.isclose(scale, big.max() / 65535)
    assert np.max(np.abs(read_png16(tmp_path / "big.png")[0] - big)) <= scale / 2 * 1.0001


def test_png16_errors(tmp_path):
    with pytest.raises(InputError, match="negative"):
        write_png16(tmp_path / "n.png", -np.ones((2, 2)))
    with pytest.raises(InputError, match="does not fit"):
        write_png16(tmp_path / "n.png", np.full((2, 2), 100.0), scale=1e-3)
    cv2.imwrite(str(tmp_path / "plain.png"), np.zeros((3, 3), np.uint16))
    with pytest.raises(FormatError, match="no forcetopo scale"):
        read_png16(tmp_path / "plain.png")


def test_tiff_float_round_trip(tmp_path, fimage):
    write_tiff_float(tmp_path / "f.tif", fimage.image, metadata={"resolution": 8.0})
    back, meta = read_tiff_float(tmp_path / "f.tif")
    np.testing.assert_array_equal(back, fimage.image.astype(np.float32))
    assert meta == {"resolution": 8.0, "scale": 1.0}
    odd = np.arange(15.0).reshape(3, 5)
    write_tiff_float(tmp_path / "o.tif", odd, metadata={"note": "odd-length"})
    np.testing.assert_array_equal(read_tiff_float(tmp_path / "o.tif")[0], odd)


def test_render_writes_png_with_colour_bar(tmp_path, fimage):
    fig = render_force_image(fimage.image, mask=fimage.mask, extent=fimage.extent,
                             path=tmp_path / "fig1.png", title="rho = 0.85")
    assert len(fig.axes) == 2  # the image and its colour bar
    assert fig.axes[1].get_ylabel().startswith("$\\bar F")
    rendered = cv2.imread(str(tmp_path / "fig1.png"))
    assert rendered is not None and rendered.shape[0] > 100
    assert fig.axes[0].images[0].colorbar.extend == "neither"
    capped = render_force_image(fimage.image, vmax=0.5 * fimage.image.max())
    assert capped.axes[0].images[0].get_clim() == (0.0, 0.5 * fimage.image.max())
    assert capped.axes[0].images[0].colorbar.extend == "max"  # values above: an arrow


def test_atomic_write_keeps_old_file_on_error(tmp_path):
    path = tmp_path / "keep.txt"
    path.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_write(path, "w") as f:
            f.write("new, half written")
            raise RuntimeError("boom")
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.txt"]
    with atomic_write(path, "w") as f:
        f.write("new")
    assert path.read_text() == "new"
