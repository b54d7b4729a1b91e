"""Initial configurations: the square lattice, CSV / HDF5 loading, the overlap check."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.simulate.initial import (
    check_overlaps,
    load_csv,
    load_initial,
    random_radii,
    square_lattice,
)


def _rho(state):
    xl, xr, yb, yt = state.walls
    return np.sum(np.pi * state.radii**2) / ((xr - xl - 1) * (yt - yb - 1))


def _min_gap(state):
    d = np.hypot(*(state.positions[:, None, :] - state.positions[None, :, :]).transpose(2, 0, 1))
    gap = d - state.radii[:, None] - state.radii[None, :]
    np.fill_diagonal(gap, np.inf)
    return gap.min()


def test_radii_uniform_in_the_spec_interval():
    rng = np.random.default_rng(1)
    r = random_radii(200_000, rp=0.2, rng=rng)
    assert r.min() >= 0.45 and r.max() <= 0.55
    assert r.min() < 0.4501 and r.max() > 0.5499
    assert r.mean() == pytest.approx(0.5, abs=1e-3)
    # uniform: variance (width**2 / 12)
    assert r.var() == pytest.approx(0.1**2 / 12, rel=0.02)
    assert np.all(random_radii(5, rp=0.0, rng=rng) == 0.5)


@pytest.mark.parametrize("n", [1, 7, 100, 401])
def test_lattice_reaches_rho0_without_overlap(n):
    state, rho = square_lattice(n, rp=0.2, rho0=0.6, v_init=1e-3, rng=3)
    assert state.n == n
    # k x k cells, k = ceil(sqrt(n)); spacing from rho0 unless below the largest diameter
    k = math.ceil(math.sqrt(n))
    area = np.sum(np.pi * state.radii**2)
    side = max(math.sqrt(area / 0.6), k * 2 * state.radii.max())
    assert rho == pytest.approx(area / side**2, rel=1e-12)
    if n in (1, 100):
        assert rho == pytest.approx(0.6, rel=1e-12)
    assert _rho(state) == pytest.approx(rho, rel=1e-12)
    if n > 1:
        assert _min_gap(state) > 0
    check_overlaps(state.positions, state.radii, state.walls)
    # square box, walls' inner tangent lines at 0 and L
    xl, xr, yb, yt = state.walls
    assert (xl, yb) == (-0.5, -0.5) and xr == yt


def test_wide_polydispersity_starts_at_the_largest_diameter_spacing():
    state, rho = square_lattice(100, rp=0.6, rho0=0.6, v_init=0.0, rng=0)
    dmax = 2 * state.radii.max()
    k = 10
    side = state.walls[1] - 0.5
    assert side == pytest.approx(k * dmax)
    assert rho < 0.6
    assert rho == pytest.approx(np.sum(np.pi * state.radii**2) / (k * dmax) ** 2)
    # the two largest-diameter neighbours just touch, nothing overlaps
    assert _min_gap(state) >= -1e-12
    check_overlaps(state.positions, state.radii, state.walls)


def test_velocities_small_zero_momentum_and_deterministic():
    a, _ = square_lattice(400, rp=0.2, rho0=0.6, v_init=1e-3, rng=5)
    b, _ = square_lattice(400, rp=0.2, rho0=0.6, v_init=1e-3, rng=5)
    c, _ = square_lattice(400, rp=0.2, rho0=0.6, v_init=1e-3, rng=6)
    assert np.array_equal(a.velocities, b.velocities) and np.array_equal(a.radii, b.radii)
    assert not np.array_equal(a.radii, c.radii)
    assert np.abs(a.velocities.mean(axis=0)).max() < 1e-15
    assert a.velocities.std() == pytest.approx(1e-3, rel=0.1)
    assert np.all(a.angular_velocities == 0)


def test_csv_with_and_without_header(tmp_path):
    plain = tmp_path / "plain.csv"
    plain.write_text("# two disks\n0,0,0.5\n2,0.5,0.4\n")
    s = load_csv(plain)
    assert s.positions.tolist() == [[0, 0], [2, 0.5]] and s.radii.tolist() == [0.5, 0.4]
    assert np.all(s.velocities == 0) and s.walls is None
    full = tmp_path / "full.csv"
    full.write_text("0,0,0.5,1,2,3\n2,0.5,0.4,-1,-2,-3\n")
    s = load_csv(full)
    assert s.velocities.tolist() == [[1, 2], [-1, -2]] and s.angular_velocities.tolist() == [3, -3]
    header = tmp_path / "header.csv"
    header.write_bytes(b"\xef\xbb\xbfr, vx, x, y\r\n0.5, 0.25, 1, 2\r\n")  # BOM, CRLF
    s = load_csv(header)
    assert s.positions.tolist() == [[1, 2]] and s.velocities.tolist() == [[0.25, 0]]
    assert load_initial(header).radii.tolist() == [0.5]


@pytest.mark.parametrize(
    "text, match",
    [
        ("", r"holds no disks"),
        ("x,y,r\n", r"holds no disks"),
        ("0,0\n", r"has 2 columns; expected a CSV table with columns x,y,r"),
        ("0,0,0.5\n1,1\n", r"row 2 has 2 values, expected 3"),
        ("0,0,0.5\n3,3,abc\n", r"row 2 is not numeric"),
        ("0,0,abc\n", r"bad header '0,0,abc'"),
        ("x,y,size\n0,0,1\n", r"bad header 'x,y,size'"),
        ("0,0,-0.5\n", r"disk 0 has radius -0.5; radii must be positive"),
        ("0,0,nan\n", r"radii contain non-finite values"),
    ],
)
def test_bad_csv_files(tmp_path, text, match):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(InputError, match=match):
        load_csv(path)


def test_unreadable_init_files(tmp_path):
    with pytest.raises(InputError, match=r"init file .*nope.csv' not found"):
        load_initial(tmp_path / "nope.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81garbage")
    with pytest.raises(InputError, match=r"cannot read init file"):
        load_initial(binary)
    csv = tmp_path / "disks.csv"
    csv.write_text("0,0,0.5\n")
    with pytest.raises(InputError, match=r"disks.csv' is not HDF5, so ':2' .* does not apply"):
        load_initial(f"{csv}:2")
    text = tmp_path / "text.h5"
    text.write_text("0,0,0.5\n")
    with pytest.raises(InputError, match=r"text.h5' is not an HDF5 file"):
        load_initial(text)
    fake = tmp_path / "fake.h5"
    fake.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 100)
    with pytest.raises(InputError, match=r"cannot use .*fake.h5' as init file"):
        load_initial(fake)


def test_overlap_check_finds_the_worst_pair():
    pos = np.array([[0.0, 0.0], [0.9, 0.0], [5.0, 0.0], [5.95, 0.0]])
    r = np.full(4, 0.5)
    with pytest.raises(InputError, match=r"disks 0 and 1 overlap by 0.1 d_ave \(2 overlapping pairs\)"):
        check_overlaps(pos, r)
    check_overlaps(pos, r, max_fraction=0.11)
    # touching exactly is not an overlap
    check_overlaps(np.array([[0.0, 0.0], [1.0, 0.0]]), np.full(2, 0.5))


def test_overlap_check_with_walls():
    walls = np.array([-0.5, 10.5, -0.5, 10.5])  # inner tangent lines at 0 and 10
    r = np.array([0.5])
    check_overlaps(np.array([[0.5, 9.5]]), r, walls)
    with pytest.raises(InputError, match=r"disk 0 reaches 0.2 d_ave past the top wall"):
        check_overlaps(np.array([[5.0, 9.7]]), r, walls)
    with pytest.raises(InputError, match=r"past the left wall"):
        check_overlaps(np.array([[-3.0, 5.0]]), r, walls)


def test_hdf5_init_carries_walls_and_velocities(tmp_path):
    from forcetopo.io import Snapshot, create_run_file, update_run_file

    n = 3
    snap = Snapshot(
        rho=0.1, step=10, time=0.2, positions=np.array([[1.0, 1.0], [3.0, 1.0], [1.0, 3.0]]),
        radii=np.full(n, 0.5), velocities=np.ones((n, 2)), angular_velocities=np.arange(n) * 1.0,
        force=np.zeros(n), force_instant=np.zeros(n), contacts=np.zeros((0, 2), np.int64),
        contact_normal_force=np.zeros(0), contact_tangential_force=np.zeros(0),
        wall_positions=np.array([-0.5, 5.5, -0.5, 5.5]),
    )
    path = tmp_path / "run.h5"
    create_run_file(path, config={"n": n})
    update_run_file(path, snapshot=snap)
    snap.positions = snap.positions + 0.25
    update_run_file(path, snapshot=snap)
    s = load_initial(path)
    assert s.source == f"{path}:1"  # the snapshot used, not "the last"
    assert s.positions.tolist() == (snap.positions).tolist()
    assert s.walls.tolist() == [-0.5, 5.5, -0.5, 5.5]
    assert s.angular_velocities.tolist() == [0, 1, 2]
    first = load_initial(f"{path}:0")
    assert first.positions.tolist() == (snap.positions - 0.25).tolist()
    with pytest.raises(InputError, match=r"holds 2 snapshots; index 5 is out of range"):
        load_initial(f"{path}:5")
    assert math.isclose(first.positions[0, 0], 1.0)
