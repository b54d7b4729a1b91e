"""forcetopo import mercurydpm. MercuryDPM is not installable here, so its reader is tested on
files written from the layout MercuryDPM documents ("Understanding the output files": the 2D
``.data`` header ``N time xmin zmin xmax zmax`` and rows ``x z vx vz rad qz omez xi``; the
``.fstat`` three ``#`` lines per time step and rows ``time i j cx cy cz delta deltat fn ft nx
ny nz tx ty tz``, each pair twice, walls negative) from a packing whose contacts are known."""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pytest

from forcetopo.errors import FormatError, InputError
from forcetopo.importers import ImportOptions, import_mercurydpm
from forcetopo.io import read_provenance, read_run

STATE = Path(__file__).with_name("data") / "import_state.npz"
KN = 1000.0


def _packing():
    with np.load(STATE, allow_pickle=False) as z:
        pos, rad, walls = z["positions"] * 0.002, z["radii"] * 0.002, z["walls"] * 0.002
    inner = walls + np.array([0.5, -0.5, 0.5, -0.5]) * 0.002  # walls' inner lines [m]
    return pos, rad, inner


def _contacts(pos, rad, inner):
    """Truth: every overlapping pair (i < j) and disk-wall contact, linear springs."""
    rows = []
    n = len(rad)
    for i in range(n):
        for j in range(i + 1, n):
            d = pos[j] - pos[i]
            dist = float(np.hypot(*d))
            if dist < rad[i] + rad[j]:
                rows.append((i, j, rad[i] + rad[j] - dist, d / dist))
        for w, (axis, line, sign) in enumerate(((0, inner[0], -1), (0, inner[1], 1),
                                                (1, inner[2], -1), (1, inner[3], 1))):
            gap = sign * (line - pos[i, axis])
            if gap < rad[i]:
                normal = np.zeros(2)
                normal[axis] = sign
                rows.append((i, -(w + 1), rad[i] - gap, normal))
    return rows


def _write(tmp_path, frames, *, name="run", shuffle=0):
    """Write NAME.data and NAME.fstat for ``frames`` (list of (time, pos, rad, contacts))."""
    data, fstat = [], []
    rng = np.random.default_rng(shuffle)
    for time, pos, rad, rows in frames:
        xmin, xmax = pos[:, 0].min() - 0.01, pos[:, 0].max() + 0.01
        zmin, zmax = pos[:, 1].min() - 0.01, pos[:, 1].max() + 0.01
        box = " ".join(repr(float(v)) for v in (xmin, zmin, xmax, zmax))
        data.append(f"{len(rad)} {float(time)!r} {box}")
        for (x, z), r in zip(pos, rad):
            data.append(f"{float(x)!r} {float(z)!r} 0 0 {float(r)!r} 0 0 0")
        fstat += [f"# {float(time)!r} 1",
                  f"# {float(xmin)!r} 0 {float(zmin)!r} {float(xmax)!r} 0 {float(zmax)!r}", "#"]
        lines = []
        for i, j, delta, normal in rows:
            fn = KN * delta
            c = pos[i] + normal * (rad[i] - delta / 2)
            for a, b, nrm in ((i, j, normal), (j, i, -normal)) if j >= 0 else ((i, j, normal),):
                # the 2D run lives in the x-z plane: cy is 0
                lines.append(f"{float(time)!r} {a} {b} {float(c[0])!r} 0 {float(c[1])!r} "
                             f"{float(delta)!r} 0 {float(fn)!r} 0 "
                             f"{float(nrm[0])!r} 0 {float(nrm[1])!r} 0 0 0")
        order = rng.permutation(len(lines)) if shuffle else range(len(lines))
        fstat += [lines[k] for k in order]
    pd, pf = tmp_path / f"{name}.data", tmp_path / f"{name}.fstat"
    pd.write_text("\n".join(data) + "\n")
    pf.write_text("\n".join(fstat) + "\n")
    return pd, pf


def _truth_force(n, rows):
    force = np.zeros(n)
    for i, j, delta, _ in rows:
        force[i] += KN * delta
        if j >= 0:
            force[j] += KN * delta
    return force


def test_documented_layout_round_trip(tmp_path):
    pos, rad, inner = _packing()
    rows = _contacts(pos, rad, inner)
    assert any(j < 0 for _, j, _, _ in rows) and sum(j >= 0 for _, j, _, _ in rows) > 50
    pd, pf = _write(tmp_path, [(0.0, pos, rad, rows), (0.5, pos, rad, rows)], shuffle=1)
    out = tmp_path / "run.h5"
    result = import_mercurydpm(pd, pf, out, options=ImportOptions(
        box=tuple(inner), length_scale=0.002, force_scale=1.0, dt=1e-3))
    assert result.snapshots == 2 and not result.warnings
    run = read_run(out)
    snap = run.snapshots[1]
    assert snap.step == 500 and snap.time == 0.5
    assert np.allclose(snap.force, _truth_force(len(rad), rows), rtol=1e-12, atol=0)
    # each pair once; wall contacts on the side the truth says (from the contact point)
    bulk = sorted(tuple(sorted(p)) for p in snap.contacts.tolist() if p[1] >= 0)
    assert bulk == sorted((i, j) for i, j, _, _ in rows if j >= 0)
    walls = sorted(p for p in map(tuple, snap.contacts.tolist()) if p[1] < 0)
    assert walls == sorted((i, j) for i, j, _, _ in rows if j < 0)
    assert np.allclose(snap.positions, pos / 0.002, rtol=0, atol=1e-12)
    with np.load(STATE, allow_pickle=False) as z:
        assert np.allclose(snap.wall_positions, z["walls"], rtol=0, atol=1e-12)
    assert read_provenance(out)["source_format"] == "mercurydpm"


def test_default_box_is_the_domain_and_gzip(tmp_path):
    pos, rad, inner = _packing()
    rows = _contacts(pos, rad, inner)
    pd, pf = _write(tmp_path, [(0.0, pos, rad, rows)])
    gz = tmp_path / "run.fstat.gz"
    gz.write_bytes(gzip.compress(pf.read_bytes()))
    out = tmp_path / "run.h5"
    import_mercurydpm(pd, gz, out)
    snap = read_run(out).snapshots[0]
    d = 2 * rad.mean()
    xmin, xmax = pos[:, 0].min() - 0.01, pos[:, 0].max() + 0.01
    assert snap.wall_positions[0] == pytest.approx(xmin / d - 0.5, rel=1e-12)
    assert snap.wall_positions[1] == pytest.approx(xmax / d + 0.5, rel=1e-12)
    assert read_provenance(out)["box"]["rule"] == "file"


def test_mismatched_times_and_truncation(tmp_path):
    pos, rad, inner = _packing()
    rows = _contacts(pos, rad, inner)
    pd, pf = _write(tmp_path, [(0.0, pos, rad, rows), (0.5, pos, rad, rows)])
    text = pf.read_text().splitlines()
    k = [i for i, ln in enumerate(text) if ln.startswith("# 0.5")][0]
    bad = list(text)
    bad[k] = "# 0.25 1"
    pf.write_text("\n".join(bad) + "\n")
    # the common times are imported, the others reported (files written at other intervals)
    result = import_mercurydpm(pd, pf, tmp_path / "r.h5")
    assert result.snapshots == 1 and read_run(tmp_path / "r.h5").snapshots[0].time == 0.0
    kd = [i for i, ln in enumerate(pd.read_text().splitlines()) if ln.split()[1:2] == ["0.5"]]
    assert result.warnings == [
        f"{pd}: line {kd[0] + 1}: 1 time step(s) (times 0.5) have no time step of the same "
        f"time in {pf}; left out, the common times imported",
        f"{pf}: line {k + 1}: 1 time step(s) (times 0.25) have no time step of the same time "
        f"in {pd}; left out, the common times imported"]
    bad[0] = "# 0.125 1"
    pf.write_text("\n".join(bad) + "\n")
    with pytest.raises(FormatError, match=rf"{pd}: line 1: time 0.0: no time is in both"):
        import_mercurydpm(pd, pf, tmp_path / "r.h5")
    pf.write_text("\n".join(text) + "\n")
    pd.write_bytes(pd.read_bytes()[:-200])  # the last .data frame cut
    result = import_mercurydpm(pd, pf, tmp_path / "r.h5")
    assert result.snapshots == 1 and "imported up to time 0.0" in result.warnings[0]


def test_unknown_partner_and_3d_refused(tmp_path):
    pos, rad, inner = _packing()
    rows = _contacts(pos, rad, inner)
    pd, pf = _write(tmp_path, [(0.0, pos, rad, rows)])
    text = pf.read_text().splitlines()
    parts = text[3].split()
    parts[2] = "500"
    text[3] = " ".join(parts)
    pf.write_text("\n".join(text) + "\n")
    with pytest.raises(FormatError, match=rf"{pf}: line 4: contact with particle id 500"):
        import_mercurydpm(pd, pf, tmp_path / "r.h5")
    # the 3D layout with particles off the plane
    lines = [f"{len(rad)} 0 0 0 0 1 1 1"] + [
        f"{float(x)!r} {float(y)!r} {0.01 * k!r} 0 0 0 {float(r)!r} 0 0 0 0 0 0 0"
        for k, ((x, y), r) in enumerate(zip(pos, rad))]
    pd.write_text("\n".join(lines) + "\n")
    _, pf = _write(tmp_path, [(0.0, pos, rad, [])], name="empty")
    with pytest.raises(InputError, match="3D data"):
        import_mercurydpm(pd, pf, tmp_path / "r.h5")


def test_cli_mercurydpm(tmp_path):
    import import_cases as ic

    pos, rad, inner = _packing()
    pd, pf = _write(tmp_path, [(0.0, pos, rad, _contacts(pos, rad, inner))])
    out = tmp_path / "run.h5"
    code, stdout, stderr = ic.run_cli("import", "mercurydpm", "--data", pd, "--fstat", pf,
                                      "--out", out)
    assert code == 0, stderr
    assert "1 snapshot(s) of N=64 disks" in stdout
    assert read_run(out).snapshots[0].contacts.shape[0] > 50


def test_insertion_gives_snapshots_of_different_n(tmp_path):
    """Particles inserted between time steps (MercuryDPM's insertion boundaries): each time
    step a snapshot of its own N, with the forces of its own contacts."""
    pos, rad, inner = _packing()
    k = len(rad) - 12
    early = (pos[:k], rad[:k], _contacts(pos[:k], rad[:k], inner))
    late = (pos, rad, _contacts(pos, rad, inner))
    pd, pf = _write(tmp_path, [(0.0, *early), (0.5, *late)])
    out = tmp_path / "run.h5"
    result = import_mercurydpm(pd, pf, out, options=ImportOptions(box=tuple(inner)))
    assert result.snapshots == 2
    assert any("different N" in w for w in result.warnings)
    run = read_run(out)
    d = 2 * rad[:k].mean()  # the first frame's length scale
    for snap, (p, r, rows) in zip(run.snapshots, (early, late)):
        assert snap.positions.shape == (len(r), 2)
        assert np.allclose(snap.positions, p / d, rtol=0, atol=1e-12)
        force = _truth_force(len(r), rows)
        assert np.allclose(snap.force / snap.force.mean(), force / force.mean(), rtol=1e-12)
    assert read_provenance(out)["particles"]["changes"] == 1
