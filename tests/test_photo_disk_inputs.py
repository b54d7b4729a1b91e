"""Given disks are checked against the photo before anything is allocated for them: a radius
of 1e8 px or one wider than the photo, a centre outside it, is one InputError naming it."""

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.pipeline import read_photo_disks


@pytest.fixture
def photo(tmp_path):
    from PIL import Image

    path = tmp_path / "photo.png"
    Image.fromarray(np.full((120, 200, 3), 128, dtype=np.uint8)).save(path)
    return path


@pytest.mark.parametrize("radius,fits", [(1e8, False), (3000.0, False), (100.0, True),
                                         (100.5, False), (0.0, False), (np.nan, False),
                                         (20.0, True)])
def test_radii_must_fit_the_photo(photo, radius, fits):
    disks = (np.array([[60.0, 100.0]]), np.array([radius]))
    if fits:
        _, centers, radii = read_photo_disks(str(photo), channel="green", disks=disks)
        assert radii.tolist() == [radius]
    else:
        with pytest.raises(InputError, match=r"does not fit the 200 x 120 photo.*\(0, 100\]"):
            read_photo_disks(str(photo), channel="green", disks=disks)


@pytest.mark.parametrize("centre", [(-5.0, 10.0), (60.0, 200.0), (1e9, 1e9)])
def test_centres_must_be_inside_the_photo(photo, centre):
    with pytest.raises(InputError, match="outside the 200 x 120 photo"):
        read_photo_disks(str(photo), channel="green",
                         disks=(np.array([centre]), np.array([10.0])))


def test_a_centres_file_with_a_huge_radius_is_refused(photo, tmp_path):
    csv = tmp_path / "centers.csv"
    csv.write_text("x,y,r\n100,60,1e8\n")
    with pytest.raises(InputError, match="radius 1e\\+08 px"):
        read_photo_disks(str(photo), channel="green", centers=csv)
