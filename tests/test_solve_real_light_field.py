"""``forcetopo solve`` on a light-field phone photo (Gsq_Method fixed_condition, in
../shared/data/photoelastic; skipped when absent): the background gradient is fitted by
default there; the 16 disks of its upper left, which show no fringes, are found without
fringe signal and fitted unloaded, and none of the disks with fringes is; with the pixels
behind the box's frame left out, the fit holds the box's top and bottom walls near each
other, as a compressed packing in balance must (without the gradient: median R² 0.28, walls
21 % apart; with the frame fitted as disk material the corner disk of the bottom chain takes
a self-balanced pair of wall forces, 46 % apart, docs/solve.md)."""

import warnings
from pathlib import Path

import numpy as np
import pytest

DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "photoelastic"
FIXED = DATA / "Gsq_Method" / "fixed_condition"

pytestmark = [pytest.mark.skipif(not (FIXED / "image.jpg").exists(),
                                 reason="photoelastic data not present"), pytest.mark.slow]


def _wall_totals(solution):
    """Vertical force [N] of the top and the bottom walls on the disks: boundary contacts
    within 0.6 rad of straight up (top, y down) or down."""
    c = solution.contacts
    wall = c.j < 0
    a = c.angle[wall]
    fy = -solution.fn[wall] * np.sin(a) + solution.ft[wall] * np.cos(a)
    return float(np.sum(fy[np.abs(a + np.pi / 2) < 0.6])), \
        float(-np.sum(fy[np.abs(a - np.pi / 2) < 0.6]))


#: The disks (rows of image_preprocessing.mat) of the upper left, with no fringes by eye; disk
#: 28 (next to them, faint fringes at one contact) may go either way.
FRINGELESS = {0, 1, 2, 3, 5, 6, 7, 8, 9, 10, 12, 13, 14, 16, 20, 25}


def test_fixed_condition_fits_its_background_and_balances_its_walls(tmp_path):
    from scipy.io import loadmat

    from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo
    from forcetopo.photo.solve.report import SolveWarning

    parts = loadmat(FIXED / "image_preprocessing.mat", squeeze_me=True,
                    struct_as_record=False)["particle"]
    centers = tmp_path / "centers.csv"
    centers.write_text("x,y,r\n" + "".join(f"{p.x},{p.y},{p.r}\n" for p in parts))
    optics = dict(channel="green", fsigma=390.08, m_per_px=0.01 / 66.5, field="light",
                  centers=str(centers))
    with warnings.catch_warnings():  # the poor-fit warning: the loaded half stays poor
        warnings.simplefilter("ignore", SolveWarning)
        ps = solve_photo(str(FIXED / "image.jpg"), SolveOptions(**optics))
    assert ps.fit_background
    assert np.nanmedian(ps.solution.r2) > 0.33
    assert ps.fringe_signal.kind == "chroma"
    flagged = set(np.flatnonzero(ps.solution.no_signal).tolist())
    assert FRINGELESS <= flagged <= FRINGELESS | {28}, flagged
    top, bottom = _wall_totals(ps.solution)
    assert top > 0 and abs(top - bottom) / max(top, bottom) < 0.15, (top, bottom)
