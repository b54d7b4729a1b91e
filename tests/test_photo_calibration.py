"""The G^2 proxy against known forces (forcetopo.photo.render.proxy_calibration): rendered photos read back
through analyze's pipeline, true per-disk forces, rank correlations, monotone fits, bad input."""

import math
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import spearmanr

from forcetopo.errors import InputError
from forcetopo.photo import ContactForces, Optics, Scene, render_photo
from forcetopo.photo.render.proxy_calibration import (
    disk_force_sums,
    monotone_fit,
    proxy_calibration,
    render_calibration_photos,
    truth_files,
)
from forcetopo.photo.render.files import write_photo_png
from forcetopo.photo.render.scene import write_contacts_csv, write_disks_csv

RUN = Path(__file__).parent / "data" / "run-v1.0.h5"
FSIGMA, M_PER_PX, R = 140.0, 1e-4, 30.0


def _diametral_photo(path, orders, *, seed=0, noise=0.01, blur=1.0):
    """A photo of isolated disks of radius R px, each under a diametral load (two boundary
    contacts at a random direction) giving it the centre fringe order ``orders[k]``; its truth
    CSVs next to it. Returns the loads P [N]."""
    rng = np.random.default_rng(seed)
    n = len(orders)
    side = math.ceil(math.sqrt(n))
    pitch = 2 * R + 12
    centers = np.array([[pitch * (k // side) + R + 6, pitch * (k % side) + R + 6]
                        for k in range(n)], dtype=float)
    load = np.asarray(orders) * math.pi * (2 * R * M_PER_PX) * FSIGMA / 8.0  # N0 = 8P/(pi D fs)
    angle = rng.uniform(-math.pi, math.pi, n)
    contacts = ContactForces.from_arrays(
        i=np.repeat(np.arange(n), 2), j=np.full(2 * n, -1), fn=np.repeat(load, 2),
        ft=np.zeros(2 * n), angle=np.column_stack([angle, angle + math.pi]).ravel())
    scene = Scene.build(centers, np.full(n, R), contacts)
    optics = Optics(fsigma=FSIGMA, m_per_px=M_PER_PX, gain=0.5, offset=0.1, blur=blur,
                    noise=noise)
    photo = render_photo(scene, optics, seed=seed)
    write_photo_png(path, photo.image)
    disks_csv, contacts_csv = truth_files(path)
    write_disks_csv(disks_csv, centers, np.full(n, R))
    write_contacts_csv(contacts_csv, centers, contacts)
    return load


@pytest.fixture(scope="module")
def light_photos(tmp_path_factory):
    """Two photos of 25 disks at light loads (centre orders 0.02-0.5), one unloaded disk each."""
    root = tmp_path_factory.mktemp("calibration")
    rng = np.random.default_rng(3)
    photos, loads = [], []
    for k in range(2):
        orders = np.concatenate([[0.0], rng.uniform(0.02, 0.5, 24)])
        path = root / f"light-{k}.png"
        loads.append(_diametral_photo(path, orders, seed=k))
        photos.append(path)
    return photos, loads


def test_true_force_is_the_sum_of_the_disks_contact_forces(light_photos):
    photos, loads = light_photos
    cal = proxy_calibration(photos, levels=[0.1, 0.2])
    np.testing.assert_allclose(cal.force, 2 * np.concatenate(loads), rtol=1e-9)
    np.testing.assert_array_equal(cal.photo, np.repeat([0, 1], 25))
    np.testing.assert_array_equal(cal.levels, [0.1, 0.2])
    assert np.isnan(cal.mean_order).all()  # no JSON sidecars: no optics to convert with


def test_spearman_is_high_at_light_loads(light_photos):
    photos, _ = light_photos
    cal = proxy_calibration(photos)
    assert cal.spearman > 0.95 and cal.spearman_loaded > 0.95
    assert (cal.spearman_by_photo > 0.95).all() and (cal.spearman_loaded_by_photo > 0.95).all()
    # the recorded numbers are scipy's over the arrays returned
    assert cal.spearman == pytest.approx(spearmanr(cal.g2, cal.force).statistic)
    # the unloaded disk of each photo has the smallest G^2 of its photo
    for k in range(2):
        sel = cal.photo == k
        assert np.argmin(cal.g2[sel]) == np.argmin(cal.force[sel]) == 0


def test_fits_are_monotone_and_invert_each_other_where_g2_rises(light_photos):
    photos, _ = light_photos
    cal = proxy_calibration(photos)
    for xs, ys in ((cal.curve_force, cal.curve_g2), (cal.map_g2, cal.map_force)):
        assert (np.diff(xs) > 0).all() and (np.diff(ys) >= 0).all()
    grid = np.linspace(0, 1.2 * cal.g2.max(), 200)
    assert (np.diff(cal.force_from_g2(grid)) >= 0).all()
    np.testing.assert_allclose(cal.g2_from_force(cal.curve_force), cal.curve_g2)
    # fitted on one photo, the map converts the other photo's G^2 into its forces
    first, second = (proxy_calibration([p]) for p in photos)
    est = first.force_from_g2(second.g2)
    loaded = second.force > 0
    err = np.median(np.abs(est[loaded] - second.force[loaded])) / second.force[loaded].mean()
    assert err < 0.2  # a constant guess (the mean) is off by about 0.5


def test_heavy_loads_crowd_the_fringes_and_lower_the_rank_correlation(tmp_path):
    """Centre orders 2-6 on disks of r = 30 px: fringes a few pixels apart, which the 2 px blur
    of G^2 averages away; the light-load correlation is not reached."""
    rng = np.random.default_rng(5)
    light, heavy = tmp_path / "light.png", tmp_path / "heavy.png"
    _diametral_photo(light, rng.uniform(0.02, 0.5, 25), seed=1)
    _diametral_photo(heavy, rng.uniform(2.0, 6.0, 25), seed=2)
    cal = proxy_calibration([light, heavy])
    assert cal.spearman_by_photo[0] > 0.95
    assert cal.spearman_by_photo[1] < cal.spearman_by_photo[0] - 0.3


def test_a_photo_of_unloaded_disks_counts(tmp_path, light_photos):
    """No fringes at all (G^2 = 0 on every disk, which analyze refuses to normalize): still a
    calibration photo, whose own rank correlation is undefined."""
    _diametral_photo(tmp_path / "unloaded.png", np.zeros(9), noise=0.0)
    cal = proxy_calibration([tmp_path / "unloaded.png", light_photos[0][0]])
    assert (cal.g2[cal.photo == 0] == 0).all() and (cal.force[cal.photo == 0] == 0).all()
    assert np.isnan(cal.spearman_by_photo[0]) and cal.spearman_by_photo[1] > 0.95


def test_monotone_fit_pools_violators_and_averages_ties():
    xs, fit = monotone_fit([0, 1, 2], [1.0, 3.0, 2.0])
    np.testing.assert_allclose(xs, [0, 1, 2])
    np.testing.assert_allclose(fit, [1.0, 2.5, 2.5])
    xs, fit = monotone_fit([2, 0, 2, 1], [4.0, 0.0, 2.0, 1.0])  # ties at x = 2 averaged
    np.testing.assert_allclose(xs, [0, 1, 2])
    np.testing.assert_allclose(fit, [0.0, 1.0, 3.0])
    increasing = np.sort(np.random.default_rng(0).random(50))
    np.testing.assert_allclose(monotone_fit(np.arange(50), increasing)[1], increasing)


def test_disk_force_sums_normal_and_magnitude():
    c = ContactForces.from_arrays(i=[0, 0, 1], j=[1, -1, -1], fn=[3.0, 1.0, 2.0],
                                  ft=[4.0, 0.0, 0.0], angle=[0.0, 1.0, 2.0])
    np.testing.assert_allclose(disk_force_sums(3, c), [4.0, 5.0, 0.0])
    np.testing.assert_allclose(disk_force_sums(3, c, force_sum="magnitude"), [6.0, 7.0, 0.0])


def test_rendered_run_file_has_the_asked_top_load(tmp_path):
    photos, rho = render_calibration_photos(
        RUN, tmp_path, Optics(fsigma=FSIGMA, m_per_px=2.5e-4, noise=0.01), px_per_diameter=40,
        top_order=0.5, seed=0)
    assert [p.name for p in photos] == ["run-v1.0-s0000.png", "run-v1.0-s0001.png"]
    assert all(p.is_file() and all(t.is_file() for t in truth_files(p)) for p in photos)
    np.testing.assert_allclose(rho, [0.62, 0.625], atol=1e-6)
    cal = proxy_calibration(photos, levels=rho, options=None)
    assert cal.mean_order.max() == pytest.approx(0.5, rel=1e-6)  # from the JSON sidecars
    assert cal.g2.size == 6 and (cal.force > 0).any()


def test_rendering_stops_on_a_signal_and_resumes(tmp_path, monkeypatch):
    """A signal during the first photo stops before the second with Interrupted; the same call
    again renders only the second."""
    from forcetopo._signals import Interrupted
    from forcetopo.photo.render import files as render_files

    flag = type("Flag", (), {"signal": ""})()

    @contextmanager
    def fake_catch_signals():
        yield flag

    real = render_files._write_photo
    written = []

    def write_then_signal(*args, **kwargs):
        written.append(real(*args, **kwargs))
        flag.signal = "SIGTERM"
        return written[-1]

    optics = Optics(fsigma=FSIGMA, m_per_px=2.5e-4)
    monkeypatch.setattr(render_files, "catch_signals", fake_catch_signals)
    monkeypatch.setattr(render_files, "_write_photo", write_then_signal)
    with pytest.raises(Interrupted):
        render_calibration_photos(RUN, tmp_path, optics, px_per_diameter=40)
    assert [p.name for p in written] == ["run-v1.0-s0000.png"]
    flag.signal = ""
    monkeypatch.setattr(render_files, "_write_photo", lambda *a, **k: written.append(
        real(*a, **k)) or written[-1])
    photos, _ = render_calibration_photos(RUN, tmp_path, optics, px_per_diameter=40,
                                          snapshots=[-1, 0])
    assert [p.name for p in written] == ["run-v1.0-s0000.png", "run-v1.0-s0001.png"]
    assert [p.name for p in photos] == ["run-v1.0-s0001.png", "run-v1.0-s0000.png"]


@pytest.mark.parametrize("call, message", [
    (lambda p: proxy_calibration([]), "at least one photo"),
    (lambda p: proxy_calibration([p / "missing.png"]), "missing.png: no such file"),
    (lambda p: proxy_calibration([p / "light-0.png"], levels=[1, 2]), "one per photo"),
    (lambda p: proxy_calibration([p / "light-0.png"], force_sum="tangential"), "force_sum"),
    (lambda p: proxy_calibration([p / "one.png"]), "at least 3 disks"),
    (lambda p: proxy_calibration([p / "bad.png"]), "bad.contacts.csv"),
    (lambda p: monotone_fit([1, 2], [1.0]), "equally many"),
    (lambda p: monotone_fit([1, np.nan], [1.0, 2.0]), "finite"),
    (lambda p: render_calibration_photos(p / "none.h5", p, Optics(fsigma=1.0, m_per_px=1.0)),
     "no such run file"),
    (lambda p: render_calibration_photos(RUN, p, Optics(fsigma=1.0, m_per_px=1.0),
                                         top_order=0), "top_order"),
    (lambda p: render_calibration_photos(RUN, p, Optics(fsigma=1.0, m_per_px=1.0),
                                         snapshots=[2]), "index 2 is out of range"),
])
def test_bad_input_is_one_line(tmp_path, call, message):
    _diametral_photo(tmp_path / "light-0.png", [0.1, 0.2, 0.3, 0.4])
    _diametral_photo(tmp_path / "one.png", [0.3])
    _diametral_photo(tmp_path / "bad.png", [0.1, 0.2, 0.3, 0.4])
    disks_csv = truth_files(tmp_path / "bad.png")[0]
    disks_csv.write_text("\n".join(disks_csv.read_text().splitlines()[:-1]) + "\n")  # 3 disks
    with pytest.raises(InputError, match=message) as info:
        call(tmp_path)
    assert "\n" not in str(info.value)
