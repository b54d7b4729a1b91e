"""Sample data that ships with forcetopo, so that the photo recipes and their tests run on a
fresh install with nothing else downloaded.

- :func:`step09_photo` — ``step09-0001.jpg``, a real photoelastic photo of about 29
  bidisperse disks (r ≈ 50 and 74 px) in a rectangular cell compressed from the top, 900×800 px,
  8-bit RGB, dark field: the red channel shows the evenly lit disks (use it to find them), the
  green channel the isochromatic fringes (the force image). From the original PeGS test data
  (J. Kollmer, repository ``jekollmer/PEGS``, ``DATA/test/Step09-0001.jpg``), byte for byte,
  under its MIT-style licence (``LICENSE-PEGS.txt`` beside it), which asks that work using it
  cite Daniels, Kollmer & Puckett, "Photoelastic force measurements in granular materials",
  Rev. Sci. Instrum. 88, 051808 (2017).

The files sit inside the package (``forcetopo/samples/``), so they are found the same way from
a source checkout and from an installed wheel.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["SAMPLE_CITATION", "step09_photo", "sample_licence"]

_HERE = Path(__file__).resolve().parent

#: The publication the sample photo's licence asks to be cited.
SAMPLE_CITATION = ("K. E. Daniels, J. E. Kollmer and J. G. Puckett, \"Photoelastic force "
                   "measurements in granular materials\", Rev. Sci. Instrum. 88, 051808 (2017)")


def step09_photo() -> Path:
    """Path of the sample photoelastic photo ``step09-0001.jpg``.

    Returns
    -------
    path : pathlib.Path
        The JPEG file (900×800 px, RGB, dark field; red channel: the disks, green channel:
        the fringes). Read it with :func:`forcetopo.photo.read_image`.

    Notes
    -----
    Licence and citation: :func:`sample_licence` and :data:`SAMPLE_CITATION`.

    Examples
    --------
    >>> from forcetopo.samples import step09_photo
    >>> step09_photo().name
    'step09-0001.jpg'
    >>> step09_photo().is_file()
    True
    """
    return _HERE / "step09-0001.jpg"


def sample_licence() -> str:
    """The licence text of the sample photo (MIT-style PeGS licence, (c) 2016 J. Kollmer).

    Returns
    -------
    text : str
        The licence as shipped in ``forcetopo/samples/LICENSE-PEGS.txt``.
    """
    return (_HERE / "LICENSE-PEGS.txt").read_text(encoding="utf-8")
