"""Pixels of a disk the photo does not show (``forcetopo.photo.solve.hidden``): beyond a wall
line or behind the box's frame they are left out of the disk's fit. Known truth from a render
of a horizontal chain of three disks between two walls whose left disk is partly covered by
a bright frame strip."""

import warnings

import numpy as np

from forcetopo.photo.solve.hidden import frame_edges, hidden_pixels, mark_hidden
from forcetopo.photo.solve.packing_fit import contact_list, model_image, solve_packing
from forcetopo.photo.solve.walls import Wall
from photo_cases import FSIGMA, M_PER_PX

R_PX = 30.0
SHAPE = (80, 200)


def test_hidden_pixels_are_the_disk_beyond_the_wall_line():
    centers, radii = np.array([[40.0, 40.0], [40.0, 100.0]]), np.array([R_PX, R_PX])
    wall = Wall(p0=(0.0, 25.0), p1=(79.0, 25.0), normal=(0.0, 1.0), source="given")
    rows, cols = hidden_pixels(SHAPE, centers, radii, [wall])
    R, C = np.mgrid[:SHAPE[0], :SHAPE[1]]
    expect = ((R - 40) ** 2 + (C - 40) ** 2 <= R_PX ** 2) & (C < 25)
    assert rows.size == expect.sum() > 0
    assert expect[rows, cols].all()
    img = np.full(SHAPE, 0.5)
    marked, n = mark_hidden(img, centers, radii, [wall])
    assert n == rows.size and np.isnan(marked).sum() == n and not np.isnan(img).any()
    # a disk inside the container is untouched: the same array comes back
    same, n0 = mark_hidden(img, centers[1:], radii[1:], [wall])
    assert n0 == 0 and same is img


def _chain():
    centers = np.array([[40.0, 10 + R_PX + 2 * R_PX * k] for k in range(3)])
    radii = np.full(3, R_PX)
    contacts = contact_list(centers, radii, pairs=[(0, 1), (1, 2)],
                            boundary=[(0, np.pi), (2, 0.0)])
    return centers, radii, contacts


def _render(frame=None):
    """The chain at 0.8 fσ R in light field with noise; with ``frame``, the box's frame
    (bright, a dark line at its inner edge) over the columns left of ``frame``."""
    centers, radii, contacts = _chain()
    load = 0.8 * FSIGMA * R_PX * M_PER_PX
    fn, ft = np.full(contacts.m, load), np.zeros(contacts.m)
    model = model_image(SHAPE, centers, radii, contacts, fn, ft, fsigma=FSIGMA,
                        m_per_px=M_PER_PX, field="light", gain=0.4, offset=0.35)
    photo = np.where(np.isfinite(model), model, 0.9)
    photo = photo + np.random.default_rng(0).normal(0, 0.01, SHAPE)
    if frame is not None:
        photo[:, :frame] = 0.85
        photo[:, frame - 2:frame] = 0.3
    return photo, centers, radii, contacts, fn, ft


# the wall where the left disk's rim touches it, and the frame's inner edge 14 px inside it
OUTER = Wall(p0=(0.0, 10.0), p1=(79.0, 10.0), normal=(0.0, 1.0), source="given")
FRAME = 10 + 14


def test_frame_edge_found_where_the_frame_is_and_nowhere_else():
    photo, centers, radii, _, _, _ = _render(FRAME)
    edges = frame_edges(photo, centers, radii, [OUTER])
    assert len(edges) == 1 and edges[0].source == "frame"
    cols = [edges[0].p0[1], edges[0].p1[1]]
    assert np.allclose(cols, FRAME, atol=1.5)   # past the frame's dark line
    plain, *_ = _render(None)
    assert frame_edges(plain, centers, radii, [OUTER]) == []


def test_a_frame_over_a_disk_left_out_recovers_the_chain():
    photo, centers, radii, contacts, fn, ft = _render(FRAME)
    kw = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", blur=0.0)
    edges = frame_edges(photo, centers, radii, [OUTER])
    marked, n = mark_hidden(photo, centers, radii, [OUTER] + edges)
    assert n > 0
    err_marked = _error(solve_packing(marked, centers, radii, contacts, **kw), fn, ft)
    err_plain = _error(solve_packing(photo, centers, radii, contacts, **kw), fn, ft)
    assert err_marked < 0.05
    assert err_plain > 2 * err_marked   # the frame fitted as disk material misleads the fit


def _error(sol, fn, ft):
    return float(np.max(np.hypot(sol.fn - fn, sol.ft - ft)) / np.mean(fn))


def _solved_chain(tmp_path, frame):
    """The chain's render (16-bit PNG) solved by ``solve_photo`` with its disks, contacts
    and walls given, written out (``write_solution``)."""
    import cv2

    from forcetopo import SolveOptions, solve_photo, write_solution
    from forcetopo.photo.solve.report import SolveWarning

    photo, centers, radii, contacts, _, _ = _render(frame)
    tmp_path.mkdir()
    path = tmp_path / "chain.png"
    cv2.imwrite(str(path), np.round(np.clip(photo, 0, 1) * 65535).astype(np.uint16))
    rows = "i,j,angle\n" + "".join(
        f"{i},{j},{a}\n" for i, j, a in zip(contacts.i, contacts.j, contacts.angle))
    (tmp_path / "contacts.csv").write_text(rows)
    o = SolveOptions(fsigma=FSIGMA, m_per_px=M_PER_PX, disks=(centers, radii),
                     contacts=tmp_path / "contacts.csv", walls="left=10,right=190",
                     field="light", blur=0.0, fit_gain=True, fit_background=False,
                     contact_width=0.0, fringe_signal=False)
    with warnings.catch_warnings():     # three disks: too few to judge (SolveWarning)
        warnings.simplefilter("ignore", SolveWarning)
        ps = solve_photo(path, o)
    write_solution(tmp_path / "out", ps)
    return ps, tmp_path / "out"


def test_frame_edges_recorded_in_solve_json_and_drawn_in_the_overlay(tmp_path):
    import json

    import cv2

    from forcetopo.photo.overlay import OVERLAY_COLORS

    ps, out = _solved_chain(tmp_path / "frame", FRAME)
    record = json.loads((out / "solve.json").read_text())["provenance"]
    assert [e["source"] for e in record["frame_edges"]] == ["frame"]
    edge = record["frame_edges"][0]
    assert np.allclose([edge["p0"][1], edge["p1"][1]], FRAME, atol=1.5)
    assert np.allclose(edge["normal"], [0.0, 1.0], atol=0.1)        # into the box
    assert record["hidden_pixels"] == ps.hidden_pixels > 0
    # the hidden pixels are the left disk's beyond the frame edge
    centers, radii = ps.centers, ps.radii
    R, C = np.mgrid[:SHAPE[0], :SHAPE[1]]
    behind = ((R - centers[0, 0]) ** 2 + (C - centers[0, 1]) ** 2 <= radii[0] ** 2) & \
        (C < min(edge["p0"][1], edge["p1"][1]))
    assert abs(ps.hidden_pixels - behind.sum()) <= 0.05 * behind.sum()

    from forcetopo.photo.overlay import packing_overlay

    def overlays(ps, out):
        """The overlay written, and the overlay drawn with and without the frame edges."""
        kw = dict(contacts=ps.contacts, walls=ps.walls)
        return (cv2.imread(str(out / "overlay.png"))[:, :, ::-1],
                packing_overlay(ps.intensity, ps.centers, ps.radii, frames=ps.frames, **kw),
                packing_overlay(ps.intensity, ps.centers, ps.radii, **kw))

    written, framed, bare = overlays(ps, out)
    assert np.array_equal(written, framed)
    drawn = (framed != bare).any(axis=2)                 # the frame edge's line alone
    rows, cols = np.nonzero(drawn)
    assert np.unique(rows).size >= 0.9 * SHAPE[0] and np.all(np.abs(cols - FRAME) <= 2)
    towards = (framed[drawn].astype(float) - bare[drawn]) * \
        (np.array(OVERLAY_COLORS["frame"], float) - bare[drawn])
    assert np.all(towards.sum(axis=1) > 0)              # each pixel moved towards orange
    # without a frame: none recorded, none drawn
    plain, out = _solved_chain(tmp_path / "plain", None)
    record = json.loads((out / "solve.json").read_text())["provenance"]
    assert record["frame_edges"] == [] and plain.frames == ()
    written, framed, bare = overlays(plain, out)
    assert np.array_equal(written, bare)
