"""Fast checks of the LAMMPS input writer used by benchmarks/dem.py (no timing here).

The LAMMPS runs at the end are skipped where ``lmp`` is not installed (Debian package
``lammps``); they take well under a second each.
"""

from __future__ import annotations

import importlib.util
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

KN_DEFAULT = math.pi**2 / 2  # model.md


def damping_from_restitution(e_n, kn, mbar=0.5):
    """model.md: gamma_n = 2 a w0 / sqrt(pi**2 + a**2), a = -ln e_n, w0 = sqrt(kn / mbar)."""
    a = -math.log(e_n)
    return 2.0 * a * math.sqrt(kn / mbar) / math.sqrt(math.pi**2 + a**2)

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "lammps_input.py"
_spec = importlib.util.spec_from_file_location("lammps_input", _PATH)
li = importlib.util.module_from_spec(_spec)
sys.modules["lammps_input"] = li
_spec.loader.exec_module(li)

needs_lmp = pytest.mark.skipif(shutil.which("lmp") is None, reason="LAMMPS (lmp) not installed")


def _law(kt=0.0, dt=0.02):
    return li.ContactLaw.from_restitution(kn=KN_DEFAULT, kt=kt, e_n=0.5, mu=0.5, dt=dt)


def _read_sections(path):
    """A tiny independent reader of the data file: header counts and section rows."""
    lines = Path(path).read_text().splitlines()
    header = {}
    sections = {}
    current = None
    for line in lines[1:]:
        text = line.split("#")[0].strip()
        if not text:
            continue
        words = text.split()
        if words[0] in ("Atoms", "Velocities"):
            current = words[0]
            sections[current] = []
        elif current is None:
            header[" ".join(w for w in words if not _isnum(w))] = [float(w) for w in words if _isnum(w)]
        else:
            sections[current].append([float(w) for w in words])
    return header, {k: np.array(v) for k, v in sections.items()}


def _isnum(word):
    try:
        float(word)
    except ValueError:
        return False
    return True


def test_contact_law_matches_model():
    law = _law(kt=0.8 * KN_DEFAULT)
    assert law.gamma_n == pytest.approx(damping_from_restitution(0.5, KN_DEFAULT), rel=1e-14)
    assert law.gamma_n == pytest.approx(1.354, abs=5e-4)  # model.md
    assert law.gamma_t == pytest.approx(0.5 * law.gamma_n, rel=1e-15)
    assert law.kn == KN_DEFAULT and law.mu == 0.5 and law.dt == 0.02


def test_pair_style_kinetic_and_static():
    kinetic = li.pair_style_command(_law(kt=0.0)).split()
    static = li.pair_style_command(_law(kt=0.8 * KN_DEFAULT)).split()
    assert kinetic[1] == "gran/hooke"  # gran/hooke/history divides by kt when capping
    assert static[1] == "gran/hooke/history"
    law = _law(kt=0.8 * KN_DEFAULT)
    values = [float(v) for v in static[2:7]]
    assert values == [law.kn, law.kt, law.gamma_n, law.gamma_t, law.mu]  # exact round trip
    assert static[7] == "1"  # tangential damping on


@pytest.mark.parametrize("walls", [[-0.5, 20.3, -0.5, 20.3], [1.25, 40.0, -3.0, 30.5]])
def test_wall_rows_match_engine(walls):
    Engine = pytest.importorskip("forcetopo.simulate.engine").Engine
    engine = Engine(np.array([[10.0, 10.0]]), np.array([0.5]), kn=KN_DEFAULT, kt=0.0, e_n=0.5,
                    mu=0.5, dt=0.02, walls=walls)
    rows = li.wall_disk_rows(walls)
    np.testing.assert_array_equal(np.vstack(rows), engine.wall_disks())
    for row, (axis, value) in zip(rows, [(0, walls[0]), (0, walls[1]), (1, walls[2]), (1, walls[3])]):
        assert np.all(row[:, axis] == value)
        np.testing.assert_allclose(np.diff(row[:, 1 - axis]), 1.0)


def test_data_file_contents(tmp_path):
    rng = np.random.default_rng(1)
    n = 7
    pos = rng.uniform(2, 8, size=(n, 2))
    rad = rng.uniform(0.45, 0.55, size=n)
    vel = rng.normal(size=(n, 2))
    omg = rng.normal(size=n)
    rows = li.wall_disk_rows([0.0, 10.0, 0.0, 10.0])
    ids = li.write_data_file(tmp_path / "s.data", pos, rad, velocities=vel,
                             angular_velocities=omg, wall_rows=rows)
    header, sec = _read_sections(tmp_path / "s.data")
    n_wall = sum(len(r) for r in rows)
    assert header["atoms"] == [n + n_wall]
    assert header["atom types"] == [2]
    atoms, vels = sec["Atoms"], sec["Velocities"]
    assert atoms.shape == (n + n_wall, 7) and vels.shape == (n + n_wall, 7)
    np.testing.assert_array_equal(atoms[:, 0], np.arange(1, n + n_wall + 1))
    bulk = atoms[:n]
    assert np.all(bulk[:, 1] == 1) and np.all(atoms[n:, 1] == 2)
    np.testing.assert_array_equal(bulk[:, 2], 2 * rad)
    # LAMMPS: mass = density * pi d^3 / 6 (also in 2D); model: m = d^2
    mass = bulk[:, 3] * math.pi * bulk[:, 2] ** 3 / 6.0
    np.testing.assert_allclose(mass, (2 * rad) ** 2, rtol=1e-14)
    np.testing.assert_array_equal(bulk[:, 4:6], pos)
    assert np.all(atoms[:, 6] == 0.0)
    np.testing.assert_array_equal(vels[:n, 1:3], vel)
    np.testing.assert_array_equal(vels[:n, 6], omg)
    assert np.all(vels[n:, 1:] == 0.0)
    # ID ranges: contiguous, in the order left, right, bottom, top
    assert ids["bulk"] == (1, n)
    first = n + 1
    for name, row in zip(li.WALL_NAMES, rows):
        assert ids[name] == (first, first + len(row) - 1)
        np.testing.assert_array_equal(atoms[first - 1 : first - 1 + len(row), 4:6], row)
        first += len(row)
    # the box holds every atom
    (xlo, xhi), (ylo, yhi) = header["xlo xhi"], header["ylo yhi"]
    assert xlo < atoms[:, 4].min() and atoms[:, 4].max() < xhi
    assert ylo < atoms[:, 5].min() and atoms[:, 5].max() < yhi


def test_input_script_walls_and_integration(tmp_path):
    ids = {"bulk": (1, 5), "left": (6, 8), "right": (9, 11), "bottom": (12, 14), "top": (15, 17)}
    li.write_input_script(tmp_path / "s.in", data_file="s.data", law=_law(), runs=[(100, "a"), (50, None)],
                          id_ranges=ids, wall_speed=2.5e-5, skin=0.25)
    text = (tmp_path / "s.in").read_text()
    lines = text.splitlines()
    for required in ("dimension 2", "atom_style sphere", "comm_modify vel yes",
                     "fix integrate bulk nve/sphere disc", "fix flat all enforce2d",
                     "timestep 0.02", "neighbor 0.25 bin"):
        assert required in lines
    assert any(ln.startswith("neigh_modify") and ln.endswith("exclude type 2 2") for ln in lines)
    moves = {ln.split()[1]: ln.split() for ln in lines if ln.startswith("fix move_")}
    expected = {"left": (2.5e-5, 0.0), "right": (-2.5e-5, 0.0), "bottom": (0.0, 2.5e-5),
                "top": (0.0, -2.5e-5)}
    for name, (vx, vy) in expected.items():
        words = moves[f"move_{name}"]
        assert words[2] == f"wall_{name}" and words[3:5] == ["move", "linear"]
        assert (float(words[5]), float(words[6]), float(words[7])) == (vx, vy, 0.0)
        assert words[-2:] == ["units", "box"]  # not lattice units
        first, last = ids[name]
        assert f"group wall_{name} id {first}:{last}" in lines
    runs = [ln for ln in lines if ln.startswith("run ")]
    assert runs == ["run 100", "run 50"]
    dumps = [ln for ln in lines if ln.startswith("write_dump")]
    assert len(dumps) == 1 and "sort id" in dumps[0]


def test_parse_loop_time():
    log = ("LAMMPS (29 Sep 2021 - Update 2)\n...\n"
           "Loop time of 1.5 on 1 procs for 200 steps with 2176 atoms\n\n"
           "Performance: 7652859.413 tau/day, 4428.738 timesteps/s\n"
           "80.0% CPU use with 1 MPI tasks x 1 OpenMP threads\n...\n"
           "Loop time of 3.25e-01 on 1 procs for 20 steps with 2176 atoms\n")
    runs = li.parse_loop_time(log)
    assert [(r.loop_time, r.steps, r.atoms) for r in runs] == [(1.5, 200, 2176), (0.325, 20, 2176)]
    assert runs[0].cpu_time == pytest.approx(1.2)  # 80 % of the loop's wall time
    assert np.isnan(runs[1].cpu_use)  # no CPU line after the second loop
    assert runs[0].version == "29 Sep 2021 - Update 2"
    with pytest.raises(ValueError, match="Loop time"):
        li.parse_loop_time("LAMMPS (x)\nERROR: something\n")


@needs_lmp
def test_lammps_reads_masses_and_moves_walls(tmp_path):
    rad = np.array([0.45, 0.5, 0.55])
    pos = np.array([[3.0, 3.0], [5.0, 5.0], [7.0, 7.0]])
    rows = li.wall_disk_rows([0.0, 10.0, 0.0, 10.0])
    ids = li.write_data_file(tmp_path / "m.data", pos, rad, wall_rows=rows)
    li.write_input_script(tmp_path / "m.in", data_file="m.data", law=_law(), runs=[(1000, "m.dump")],
                          id_ranges=ids, wall_speed=1e-3)
    (tmp_path / "m.in").write_text((tmp_path / "m.in").read_text().replace(
        "id type x y vx vy omegaz radius", "id type x y vx vy omegaz radius mass"))
    runs = li.run_lammps("m.in", log_file="m.log", cwd=tmp_path)
    assert runs[-1].steps == 1000 and runs[-1].atoms == 3 + sum(len(r) for r in rows)
    dump = li.read_dump(tmp_path / "m.dump")
    bulk = dump["type"] == 1
    np.testing.assert_allclose(dump["mass"][bulk], (2 * rad) ** 2, rtol=1e-12)
    assert np.all(dump["mass"][~bulk] > 1e14)
    walls = np.vstack(rows)
    moved = np.column_stack([dump["x"][~bulk], dump["y"][~bulk]])
    shift = 1000 * 0.02 * 1e-3  # inward, in box units (d_ave)
    expected = walls.copy()
    n_l, n_r, n_b = len(rows[0]), len(rows[1]), len(rows[2])
    expected[:n_l, 0] += shift
    expected[n_l:n_l + n_r, 0] -= shift
    expected[n_l + n_r:n_l + n_r + n_b, 1] += shift
    expected[n_l + n_r + n_b:, 1] -= shift
    np.testing.assert_allclose(moved, expected, atol=1e-12)


@needs_lmp
def test_lammps_head_on_restitution(tmp_path):
    """LAMMPS's damping carries model.md's gamma_n over: e -> 0.5 as dt -> 0."""
    v0 = 0.1
    results = {}
    for dt in (0.02, 0.002):
        law = _law(dt=dt)
        ids = li.write_data_file(tmp_path / "h.data", [[-0.51, 0.0], [0.51, 0.0]], [0.5, 0.5],
                                 velocities=[[v0 / 2, 0.0], [-v0 / 2, 0.0]])
        li.write_input_script(tmp_path / "h.in", data_file="h.data", law=law,
                              runs=[(int(round(2.0 / dt)), "h.dump")], id_ranges=ids)
        li.run_lammps("h.in", log_file="h.log", cwd=tmp_path)
        dump = li.read_dump(tmp_path / "h.dump")
        results[dt] = (dump["vx"][1] - dump["vx"][0]) / v0
    assert results[0.002] == pytest.approx(0.5, abs=2e-3)
    # velocity Verlet at dt = 0.02 (50 steps per collision) overshoots by about 2%
    assert results[0.02] == pytest.approx(0.5, abs=0.015)
    assert abs(results[0.002] - 0.5) < abs(results[0.02] - 0.5)
