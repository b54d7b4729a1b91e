"""Shared cases of the import tests: a small forcetopo packing, a LAMMPS run of it with the
dumps of docs/import.md, and an independent (plain Python) reader of those dumps."""

from __future__ import annotations

import importlib.util
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KN = math.pi**2 / 2  # docs/model.md
E_N, MU, DT = 0.5, 0.5, 0.02


def lammps_input_module():
    """``benchmarks/lammps_input.py`` (not part of the package)."""
    if "lammps_input" in sys.modules:
        return sys.modules["lammps_input"]
    path = ROOT / "benchmarks" / "lammps_input.py"
    spec = importlib.util.spec_from_file_location("lammps_input", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["lammps_input"] = module
    spec.loader.exec_module(module)
    return module


def lmp_binary() -> str | None:
    return shutil.which("lmp")


def packing(n: int, *, rho: float, kt: float, seed: int = 0, vc: float = 5e-3) -> dict:
    """forcetopo's lattice (rho0 = 0.60) compressed by its Engine to ``rho``."""
    from forcetopo.simulate import Engine, square_lattice

    lattice, _ = square_lattice(n, rp=0.2, rho0=0.60, v_init=1e-3, rng=seed)
    engine = Engine(lattice.positions, lattice.radii, velocities=lattice.velocities,
                    angular_velocities=lattice.angular_velocities, kn=KN, kt=kt, e_n=E_N,
                    mu=MU, dt=DT, walls=lattice.walls, wall_speed=vc)
    while engine.packing_fraction() < rho:
        engine.run(200)
    return {"positions": engine.positions, "radii": engine.radii,
            "velocities": engine.velocities, "angular_velocities": engine.angular_velocities,
            "walls": engine.wall_positions}


#: The LAMMPS lines of docs/import.md that dump what ``forcetopo import lammps`` reads.
DUMP_LINES = """\
compute pair all property/local patom1 patom2
compute force all pair/local force p4
compute z all contact/atom
dump atoms all custom {every} {atoms} id type x y z radius vx vy omegaz c_z
dump_modify atoms format float %.17g units yes time yes
dump contacts all local {every} {contacts} c_pair[1] c_pair[2] c_force[1] c_force[2]
dump_modify contacts format float %.17g
"""


def lammps_run(workdir: Path, state: dict, *, kt: float, steps: int, every: int,
               wall_speed: float = 0.0, atoms: str = "atoms.dump",
               contacts: str = "contacts.dump", extra: str = "") -> dict[str, Path]:
    """Run LAMMPS ``steps`` steps from ``state`` with the dumps of :data:`DUMP_LINES` (and
    the input lines ``extra`` after them).

    Returns the paths of the input script, data file, log and the two dumps.
    """
    li = lammps_input_module()
    workdir.mkdir(parents=True, exist_ok=True)
    ids = li.write_data_file(workdir / "sample.data", state["positions"], state["radii"],
                             velocities=state["velocities"],
                             angular_velocities=state["angular_velocities"],
                             wall_rows=li.wall_disk_rows(state["walls"]))
    law = li.ContactLaw.from_restitution(kn=KN, kt=kt, e_n=E_N, mu=MU, dt=DT)
    script = workdir / "in.sample"
    li.write_input_script(script, data_file="sample.data", law=law, runs=[], id_ranges=ids,
                          wall_speed=wall_speed)
    text = script.read_text() + DUMP_LINES.format(every=every, atoms=atoms,
                                                  contacts=contacts) + extra + \
        f"run {steps}\n"
    script.write_text(text)
    li.run_lammps("in.sample", log_file="log.sample", lmp=lmp_binary(), cwd=workdir)
    return {"script": script, "data": workdir / "sample.data", "log": workdir / "log.sample",
            "atoms": workdir / atoms, "contacts": workdir / contacts}


def read_dump_plain(path: Path) -> list[dict]:
    """Frames of a LAMMPS text dump, read with plain Python: a dict per frame with
    ``step`` and one list of floats per column name."""
    import gzip

    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        lines = fh.read().splitlines()
    frames, k = [], 0
    while k < len(lines):
        item = lines[k]
        if item.startswith("ITEM: TIMESTEP"):
            frames.append({"step": int(lines[k + 1])})
            k += 2
        elif item.startswith("ITEM: NUMBER OF"):
            frames[-1]["count"] = int(lines[k + 1])
            k += 2
        elif item.startswith("ITEM: ATOMS") or item.startswith("ITEM: ENTRIES"):
            names = item.split()[2:]
            rows = [[float(v) for v in line.split()]
                    for line in lines[k + 1:k + 1 + frames[-1]["count"]]]
            for c, name in enumerate(names):
                frames[-1][name] = [row[c] for row in rows]
            k += 1 + frames[-1]["count"]
        elif item.startswith("ITEM: BOX"):
            k += 4
        else:
            k += 2  # ITEM: UNITS / ITEM: TIME and their value
    return frames


def plain_disk_sums(atoms: dict, contacts: dict, wall_type: int = 2):
    """Per bulk disk (in id order): sum of |fn| and number of contact rows, from the plain
    frames, in the rows' order (the same summation order as the importer's)."""
    bulk_ids = sorted(int(i) for i, t in zip(atoms["id"], atoms["type"]) if int(t) != wall_type)
    index = {i: k for k, i in enumerate(bulk_ids)}
    count = [0] * len(bulk_ids)
    rows = list(zip(contacts["c_pair[1]"], contacts["c_pair[2]"], contacts["c_force[1]"],
                    contacts["c_force[2]"]))
    firsts, seconds = [], []
    for i, j, fn, ft in rows:
        if fn == 0.0 and ft == 0.0:
            continue
        i, j = int(i), int(j)
        if i not in index:  # a wall particle first: its bulk partner counts as the first
            i, j = j, i
        if i in index:
            firsts.append((index[i], abs(fn)))
            if j in index:
                seconds.append((index[j], abs(fn)))
    # the importer adds the first partners' sums, then the second partners'
    first_sum = [0.0] * len(bulk_ids)
    for k, f in firsts:
        first_sum[k] += f
        count[k] += 1
    second_sum = [0.0] * len(bulk_ids)
    for k, f in seconds:
        second_sum[k] += f
        count[k] += 1
    force = [a + b for a, b in zip(first_sum, second_sum)]
    return bulk_ids, np.array(force), np.array(count)


def pour_box(width: float, height: float, mu: float) -> str:
    """The opening lines of a LAMMPS script as in.pour.2d (LAMMPS's examples/pour) has them:
    a 2D box ``width`` x ``height``, open at the top (``fm``), Hooke pairs with shear
    history and friction ``mu``, dt 0.001."""
    return f"""\
dimension 2
atom_style sphere
boundary f fm p
newton off
comm_modify vel yes
region reg block 0 {width:g} 0 {height:g} -0.5 0.5 units box
create_box 1 reg
neighbor 0.2 bin
neigh_modify delay 0
pair_style gran/hooke/history 2000.0 NULL 50.0 NULL {mu} 1
pair_coeff * *
timestep 0.001
"""


def wall_gran_dumps(every: int, atom_columns: str = "") -> str:
    """The lines that dump, every ``every`` steps, a run with the ``fix wall/gran ...
    contacts`` walls ``xw`` and ``yw``: the atoms (with ``atom_columns`` after ``omegaz``)
    and the walls' contact columns (``atoms.dump``), the pairs by ``pair/local dist force
    p4`` (``contacts.dump``)."""
    return f"""\
compute pl all property/local patom1 patom2
compute pf all pair/local dist force p4
dump atoms all custom {every} atoms.dump id type x y z radius vx vy omegaz{atom_columns} &
    f_xw[1] f_xw[2] f_xw[3] f_xw[4] f_yw[1] f_yw[2] f_yw[3] f_yw[4]
dump_modify atoms format float %.17g
dump contacts all local {every} contacts.dump c_pl[1] c_pl[2] c_pf[1] c_pf[2] c_pf[3]
dump_modify contacts format float %.17g
"""


def run_lammps_script(tmp_path_factory, name: str, script: str) -> Path:
    """Run the LAMMPS input ``script`` (as ``in.NAME``, log ``log.lammps``) in a fresh
    directory and return it; skips the test when ``lmp`` is not installed."""
    import pytest

    if lmp_binary() is None:
        pytest.skip("LAMMPS (lmp) not installed")
    work = tmp_path_factory.mktemp(name)
    (work / f"in.{name}").write_text(script)
    subprocess.run([lmp_binary(), "-in", f"in.{name}", "-log", "log.lammps"], cwd=work,
                   check=True, capture_output=True)
    return work


def plain_wall_sums(fa: dict, fc: dict):
    """Per disk (id order) of one plain frame of a ``fix wall/gran ... contacts`` run
    (:func:`read_dump_plain`): sum of |F_n| and number of contacts, walls included, and the
    number of wall contacts, from the dumped numbers in plain Python: the pair rows
    (``c_pl[1..2]`` the ids, ``c_pf[2]`` the normal force, ``c_pf[3]`` the tangential) and the
    per-atom wall contacts (``f_xw[1]``/``f_yw[1]`` in contact, ``f_xw[2]`` / ``f_yw[3]`` the
    force: the x walls push along x, the y wall along y)."""
    ids = sorted(int(i) for i in fa["id"])
    index = {i: k for k, i in enumerate(ids)}
    force = [0.0] * len(ids)
    count = [0] * len(ids)
    for i, j, fn, ft in zip(fc.get("c_pl[1]", []), fc.get("c_pl[2]", []),
                            fc.get("c_pf[2]", []), fc.get("c_pf[3]", [])):
        if fn == 0.0 and ft == 0.0:
            continue
        for p in (int(i), int(j)):
            force[index[p]] += abs(fn)
            count[index[p]] += 1
    walls = [0] * len(ids)
    for k, p in enumerate(fa["id"]):
        for flag, comp in (("f_xw[1]", "f_xw[2]"), ("f_yw[1]", "f_yw[3]")):
            if fa[flag][k] != 0:
                force[index[int(p)]] += abs(fa[comp][k])
                count[index[int(p)]] += 1
                walls[index[int(p)]] += 1
    return np.array(force), np.array(count), np.array(walls)


def run_cli(*args, cwd=None):
    """``python -m forcetopo ARGS``: (exit code, stdout, stderr)."""
    proc = subprocess.run([sys.executable, "-m", "forcetopo", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True)
    return proc.returncode, proc.stdout, proc.stderr


def sample_dumps(tmp_path):
    """Plain-text copies of the committed LAMMPS sample (``tests/data/lammps``): its atoms
    lines, its contacts lines and ``write(a=None, c=None, name="")``, which writes the given
    lines (the sample's where None) to ``atoms{name}.dump`` and ``contacts{name}.dump`` in
    ``tmp_path`` and returns both paths."""
    import gzip

    sample = Path(__file__).with_name("data") / "lammps"
    atoms = gzip.decompress((sample / "atoms.dump.gz").read_bytes()).decode().splitlines()
    contacts = (sample / "contacts.dump").read_text().splitlines()

    def write(a=None, c=None, name=""):
        pa, pc = tmp_path / f"atoms{name}.dump", tmp_path / f"contacts{name}.dump"
        pa.write_text("\n".join(atoms if a is None else a) + "\n")
        pc.write_text("\n".join(contacts if c is None else c) + "\n")
        return pa, pc

    return atoms, contacts, write
