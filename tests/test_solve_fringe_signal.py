"""Disks without fringe signal (``forcetopo.photo.solve.fringe_signal``, ``solve_packing(...,
unloaded=)``): known truth from renders of a 4 x 3 grid of touching disks in light field, the
bottom row a horizontal chain pressed between two walls, the rows above unloaded (their
contacts touch but carry nothing), each disk with a smooth texture of its own (the mottle of
a real material) and pixel noise."""

import numpy as np
import pytest
from scipy import ndimage as ndi

from forcetopo.photo.solve.fringe_signal import fringe_signal, signal_free
from forcetopo.photo.solve.from_photo import SolveOptions, solve_photo
from forcetopo.photo.solve.packing_fit import contact_list, model_image
from photo_cases import FSIGMA, M_PER_PX, write_camera_photo

R_PX = 30.0
COLS, ROWS = 4, 3
SHAPE = (int(2 * R_PX * ROWS) + 20, int(2 * R_PX * COLS) + 20)


def _grid():
    """Centres ``(row, col)``, radii and every touching pair, plus the two walls at the ends
    of the loaded (bottom) row; the index of each disk's row (0: the loaded one)."""
    centers, row_of = [], []
    for r in range(ROWS):
        for c in range(COLS):
            centers.append((SHAPE[0] - 10 - R_PX - 2 * R_PX * r, 10 + R_PX + 2 * R_PX * c))
            row_of.append(r)
    centers, radii = np.array(centers), np.full(len(centers), R_PX)
    pairs = [(a, b) for a in range(len(centers)) for b in range(a + 1, len(centers))
             if np.hypot(*(centers[a] - centers[b])) < 2 * R_PX + 0.5]
    boundary = [(0, np.pi), (COLS - 1, 0.0)]
    return centers, radii, contact_list(centers, radii, pairs=pairs, boundary=boundary), \
        np.array(row_of)


def _chain_loads(contacts, row_of, load):
    """``load`` fσ R on every contact of the bottom row (walls included), 0 elsewhere."""
    unit = FSIGMA * R_PX * M_PER_PX
    j = contacts.j
    on_chain = (row_of[contacts.i] == 0) & ((j < 0) | (row_of[np.maximum(j, 0)] == 0))
    return np.where(on_chain, load * unit, 0.0), np.zeros(contacts.m), on_chain


def _texture(seed, sd):
    """A smooth random texture [intensity] of standard deviation ``sd`` (a few pixels wide)."""
    t = ndi.gaussian_filter(np.random.default_rng(seed).normal(size=SHAPE), 3.0)
    return t * (sd / t.std())


def _render(fn, ft, centers, radii, contacts, fsigma=FSIGMA, seed=0):
    model = model_image(SHAPE, centers, radii, contacts, fn, ft, fsigma=fsigma,
                        m_per_px=M_PER_PX, field="light", gain=0.4, offset=0.35)
    inside = np.isfinite(model)
    image = np.where(inside, model, 0.9)
    noise = np.random.default_rng(seed + 1).normal(0.0, 0.01, SHAPE)
    return image, inside, noise


def test_signal_free_needs_a_gap_and_a_group():
    # a continuum of loads: no gap, no disk split off
    assert not signal_free(np.geomspace(1e-4, 1e-1, 12))[0].any()
    # one low disk alone is not a population
    assert not signal_free([1e-5, 1e-3, 2e-3, 3e-3])[0].any()
    # the texture group, whatever its absolute level
    for scale in (1e-6, 1.0):
        m = np.array([1.0, 1.3, 0.8, 9.0, 20.0, 1.1, np.nan]) * scale
        ns, gap, thr = signal_free(m)
        assert ns.tolist() == [True, True, True, False, False, True, False]
        assert gap == pytest.approx(9.0 / 1.3) and thr == pytest.approx(1.3 * scale)


def test_unloaded_disks_are_found_loaded_ones_not():
    centers, radii, contacts, row_of = _grid()
    fn, ft, _ = _chain_loads(contacts, row_of, 0.8)
    image, inside, noise = _render(fn, ft, centers, radii, contacts)
    photo = np.clip(image + np.where(inside, _texture(2, 0.015), 0.0) + noise, 0, 1)
    fs = fringe_signal(photo, centers, radii)
    assert fs.kind == "channel"
    np.testing.assert_array_equal(fs.no_signal, row_of > 0)
    # every row loaded (0.5, 0.8, 1.2 fσ R): nothing is split off
    loaded = contact_list(centers, radii, pairs=np.column_stack([contacts.i, contacts.j])[
        contacts.j >= 0], boundary=[(k, a) for r in range(ROWS)
                                    for k, a in ((r * COLS, np.pi), (r * COLS + COLS - 1, 0.0))])
    rows_loaded = np.zeros(loaded.m)
    for r, level in enumerate((0.5, 0.8, 1.2)):
        row = row_of == r
        j = loaded.j
        rows_loaded += np.where(row[loaded.i] & ((j < 0) | row[np.maximum(j, 0)]),
                                level * FSIGMA * R_PX * M_PER_PX, 0.0)
    image, inside, noise = _render(rows_loaded, np.zeros(loaded.m), centers, radii, loaded)
    photo = np.clip(image + np.where(inside, _texture(2, 0.015), 0.0) + noise, 0, 1)
    assert not fringe_signal(photo, centers, radii).no_signal.any()


def test_colour_photo_uses_the_chroma_a_neutral_texture_cancels_in():
    """White light: each channel's fringes at its own fσ (fσ ∝ wavelength), the texture a
    neutral dimming common to the three channels, strong enough that the channel alone does
    not split the unloaded disks off."""
    centers, radii, contacts, row_of = _grid()
    fn, ft, _ = _chain_loads(contacts, row_of, 0.8)
    dim = np.exp(_texture(4, 0.15))  # the same on every channel: neutral
    channels = []
    for c, scale in enumerate((1.2, 1.0, 0.85)):
        image, inside, noise = _render(fn, ft, centers, radii, contacts,
                                       fsigma=FSIGMA * scale, seed=10 + c)
        channels.append(np.where(inside, image * dim, image) + noise)
    rgb = np.clip(np.stack(channels, axis=-1), 0, 1)
    fs = fringe_signal(rgb, centers, radii)
    assert fs.kind == "chroma"
    np.testing.assert_array_equal(fs.no_signal, row_of > 0)
    grey = fringe_signal(rgb[..., 1], centers, radii)
    assert grey.kind == "channel" and not np.array_equal(grey.no_signal, row_of > 0)


def test_solve_fits_signal_free_disks_unloaded_and_reports_them_apart(tmp_path):
    centers, radii, contacts, row_of = _grid()
    fn, ft, on_chain = _chain_loads(contacts, row_of, 0.8)
    image, inside, noise = _render(fn, ft, centers, radii, contacts)
    photo = np.clip(image + np.where(inside, _texture(2, 0.015), 0.0) + noise, 0, 1)
    path, csv = write_camera_photo(tmp_path, "grid.png", photo, contacts)
    base = dict(fsigma=FSIGMA, m_per_px=M_PER_PX, field="light", disks=(centers, radii),
                contacts=csv, walls="none", starts=4, blur=0.0)
    with pytest.warns(UserWarning, match="no fringe signal"):
        ps = solve_photo(path, SolveOptions(**base))
    s = ps.solution
    np.testing.assert_array_equal(s.no_signal, row_of > 0)
    assert all(("nofringe" in f) == (r > 0) for f, r in zip(s.flags, row_of))
    assert np.all(s.fn[~on_chain] == 0) and np.all(s.ft[~on_chain] == 0)
    err = np.abs(s.fn[on_chain] - fn[on_chain]) / np.mean(fn[on_chain])
    assert np.max(err) < 0.05, err
    rep = ps.report
    assert rep.n_no_signal == 8 and rep.n_signal == 4 and rep.n_fitted == 12
    assert rep.r2_signal["median"] > 0.9
    # the all-disk median keeps the unloaded disks' R² of their background alone
    assert rep.r2["median"] < rep.r2_signal["median"]
    assert rep.as_dict()["n_no_signal"] == 8
    assert ps.provenance()["fringe_signal"]["no_signal_disks"] == \
        [int(k) for k in np.flatnonzero(row_of > 0)]
    assert "with fringe signal" in rep.summary_line()
    # the files: the flag in disks.csv, both distributions in solve.json
    import json

    from forcetopo.photo.solve.from_photo import write_solution

    write_solution(tmp_path / "out", ps)
    fit = json.loads((tmp_path / "out" / "solve.json").read_text())["fit"]
    assert fit["n_no_signal"] == 8 and fit["r2_signal"]["median"] > fit["r2"]["median"]
    assert (tmp_path / "out" / "disks.csv").read_text().count("nofringe") == 8


def test_report_judges_the_disks_with_signal_and_keeps_the_all_disk_median():
    from forcetopo.photo.solve.packing_fit import ForceSolution
    from forcetopo.photo.solve.report import fit_report

    n = 20
    r2 = np.array([0.9] * 8 + [0.1] * 12)   # 12 fringe-less disks: R² of their background
    flags = [""] * 8 + ["nofringe"] * 12
    nan = np.full(n, np.nan)
    s = ForceSolution(contacts=None, fn=np.zeros(0), ft=np.zeros(0), fn_err=np.zeros(0),
                      ft_err=np.zeros(0), z=np.full(n, 3), force_sum=nan, imbalance=nan,
                      r2=r2, rms=nan, flags=flags, gain=np.ones(n), offset=np.zeros(n))
    rep = fit_report(s)
    assert rep.r2["median"] == pytest.approx(0.1)          # all disks, as before
    assert rep.r2_signal["median"] == pytest.approx(0.9)   # the disks with signal
    assert (rep.n_no_signal, rep.n_signal, rep.flags["nofringe"]) == (12, 8, 12)
    assert not any(w.startswith("poor fit") for w in rep.warnings)
    assert any("12 of 20 disks show no fringe signal" in w for w in rep.warnings)
    # a nofringe disk is not warned as one whose forces the photo does not determine
    assert not any("flagged" in w for w in rep.warnings)
    d = rep.as_dict()
    assert d["r2"]["median"] == pytest.approx(0.1) and d["r2_signal"]["median"] == \
        pytest.approx(0.9)
