"""Fast checks of the frame-to-frame functions of benchmarks/step09_frames.py on synthetic frames
(matching disks, 'unchanged' disks, the common contact list, the image change); the real
photos are only read by the benchmark itself."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np

from forcetopo.photo import ContactForces, Optics, Scene, render_photo

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "step09_frames.py"
_spec = importlib.util.spec_from_file_location("step09_frames", _PATH)
sf = importlib.util.module_from_spec(_spec)
sys.modules["step09_frames"] = sf
_spec.loader.exec_module(sf)


def _frame(centers, radii, pairs, walls, loads, shape=(120, 200)):
    """A frame dict as ``load_frame`` returns, its image rendered from the pairs' loads."""
    centers = np.asarray(centers, float)
    radii = np.asarray(radii, float)
    contacts = ContactForces.from_arrays(
        i=[a for a, _ in pairs], j=[b for _, b in pairs], fn=loads, ft=np.zeros(len(pairs)))
    image = render_photo(Scene.build(centers, radii, contacts, shape=shape),
                         Optics(fsigma=100.0, m_per_px=1e-4)).image
    return {"image": image, "centers": centers, "radii": radii,
            "pairs": np.array(pairs, dtype=int).reshape(-1, 2),
            "walls": np.array(walls, dtype=float).reshape(-1, 2)}


def test_matching_unchanged_disks_and_common_contacts():
    c1 = [[60, 40], [60, 100], [60, 160]]
    f1 = _frame(c1, [30, 30, 30], [(0, 1), (1, 2)], [(0, math.pi), (2, 0.0)], [1.0, 1.0])
    # frame 4 lists the disks in another order; disk 2 (now row 0) moved 4 px and lost its
    # wall contact
    c4 = [[60, 164], [60.5, 40], [60, 100.5]]
    f4 = _frame(c4, [30, 30, 30], [(1, 2), (2, 0)], [(1, math.pi + 0.1)], [1.0, 1.0])
    match, dist = sf.match_frames(f1, f4)
    np.testing.assert_array_equal(match, [1, 2, 0])
    np.testing.assert_allclose(dist, [0.5, 0.5, 4.0])
    keep, kept = sf.unchanged_disks(f1, f4, match, dist, moved=1.0)
    np.testing.assert_array_equal(kept, [True, True, False])
    np.testing.assert_array_equal(keep, [True, True, False])
    (pairs1, walls1), (pairs4, walls4) = sf.common_contacts(f1, f4, match)
    np.testing.assert_array_equal(pairs1, [[0, 1], [1, 2]])
    np.testing.assert_array_equal(pairs4, [[1, 2], [2, 0]])
    np.testing.assert_allclose(walls1, [[0, math.pi]])  # within 0.3 rad
    np.testing.assert_allclose(walls4, [[1, math.pi + 0.1]])


def test_image_change_is_zero_for_a_shifted_copy_and_large_for_new_fringes():
    c1 = [[60, 40], [60, 100]]
    f1 = _frame(c1, [30, 30], [(0, 1)], [], [2.0])
    shifted = _frame([[61, 42], [61, 102]], [30, 30], [(0, 1)], [], [2.0])
    other = _frame(c1, [30, 30], [(0, 1)], [], [5.0])
    same = sf.image_change(f1, shifted, np.array([0, 1]))
    new = sf.image_change(f1, other, np.array([0, 1]))
    assert (same < 1e-9).all()  # integer shift: the crops are identical
    assert (new > 0.5).all()
