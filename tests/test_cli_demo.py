"""``forcetopo demo`` (forcetopo/cli/demo.py over forcetopo/demo/) at a tiny size."""

import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import h5py
import numpy as np
import pytest

#: The tiny demo: 60 disks, walls 20x faster than the default (a few seconds).
TINY = ("--n", "60", "--vc", "2e-3")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _demo(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "forcetopo", "demo", *args],
                          capture_output=True, text=True, timeout=timeout)


def _printed(stdout: str) -> dict[str, str]:
    """The printed ``key: value`` lines, by key."""
    lines = {}
    for line in stdout.splitlines():
        key, sep, value = line.partition(": ")
        if sep:
            lines[key] = value
    return lines


def _path(value: str) -> Path:
    return Path(value.split(" (", 1)[0])


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "out"
    proc = _demo(*TINY, "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    return SimpleNamespace(out=out, proc=proc, lines=_printed(proc.stdout))


def test_demo_writes_two_pngs(demo):
    for stem in ("fig1", "fig2"):
        path = demo.out / f"{stem}.png"
        data = path.read_bytes()
        assert data[:8] == PNG_MAGIC, stem
        assert len(data) > 10_000, stem  # a drawn figure, not an empty canvas


def test_printed_paths_exist(demo):
    for key in ("fig1", "fig2", "summary", "run"):
        path = _path(demo.lines[key])
        assert path.is_absolute() and path.is_file(), (key, path)
    assert _path(demo.lines["summary"]) == (demo.out / "ensemble" / "summary.h5").resolve()
    assert _path(demo.lines["run"]) == (demo.out / "ensemble" / "r0000.h5").resolve()


def test_no_partial_or_old_directories_left(demo):
    assert sorted(p.name for p in demo.out.iterdir()) == ["ensemble", "fig1.png", "fig2.png"]


def test_snapshots_are_the_rho_grid(demo):
    # targets 0.62, 0.625, ..., 0.90 (rho_min, rho_step, rho_max of the preset): 57
    assert re.fullmatch(r"0\.620 to 0\.900 \(57 snapshots\)", demo.lines["rho"])
    with h5py.File(_path(demo.lines["summary"]), "r") as f:
        targets = f["grid/rho_target"][()]
    np.testing.assert_allclose(targets, np.arange(57) * 0.005 + 0.62, atol=1e-9)


def test_printed_numbers_match_the_summary(demo):
    with h5py.File(_path(demo.lines["summary"]), "r") as f:
        targets = f["grid/rho_target"][()]
        thresholds = f["grid/thresholds"][()]
        b0 = f["mean/b0"][()]
        rho = f["mean/rho"][()]
        fm = f["derived/fm"][()]
        b0_at_fm = f["derived/b0_at_fm"][()]
        rho_c = {k: float(f.attrs[f"rho_c_{k}"]) for k in ("b0", "z")}
        n = json.loads(f.attrs["parameters"])["config"]["n"]
    assert n == 60

    first, last = map(float, re.match(r"([\d.]+) to ([\d.]+)", demo.lines["rho"]).groups())
    assert first == pytest.approx(rho[0], abs=5e-4) and last == pytest.approx(rho[-1], abs=5e-4)

    m = re.fullmatch(r"(\d+) clusters, B0/N = ([\d.]+), at rho = ([\d.]+), F/<F> = ([\d.]+)",
                     demo.lines["B0 peak"])
    peak, per_n, at_rho, at_f = int(m[1]), float(m[2]), float(m[3]), float(m[4])
    assert peak == b0.max() and per_n == pytest.approx(b0.max() / 60, abs=5e-5)
    i, t = np.argwhere(b0 == b0.max())[0]  # the first maximum, row-major
    assert at_rho == pytest.approx(targets[i], abs=5e-4)
    assert at_f == pytest.approx(thresholds[t], abs=5e-3)

    k = int(np.argmin(np.abs(targets - 0.85)))
    m = re.fullmatch(r"F/<F> = ([\d.]+) \(B0 = (\d+), B0/N = ([\d.]+)\)",
                     demo.lines["Fm at rho = 0.850"])
    assert float(m[1]) == pytest.approx(fm[k], abs=5e-3)
    assert int(m[2]) == b0_at_fm[k]
    # F/<F>_m maximizes B0 at that rho: an independent look at the B0 row
    assert b0[k][np.argmin(np.abs(thresholds - fm[k]))] == b0[k].max()

    line = demo.lines["rho_c"]
    for key, what in (("b0", "B0(rho; Fm)"), ("z", "Z(rho)")):
        if math.isfinite(rho_c[key]):
            assert f"{rho_c[key]:.3f} from the inflection of {what}" in line
        else:
            assert f"none from {what}: " in line


def _main(capsys, *args):
    """``forcetopo demo ARGS`` in this process (for errors raised before any work)."""
    from forcetopo.cli import main

    code = main(["demo", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_bad_out_is_one_line_error(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("not a directory")
    code, out, err = _main(capsys, "--out", str(afile))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("Error: ")
    assert "is a file; give a directory" in err
    assert afile.read_text() == "not a directory"


@pytest.mark.parametrize("args, names", [(("--n", "0"), "n=0"), (("--vc", "-1"), "vc="),
                                         (("--seed", "-2"), "seed=-2")])
def test_bad_parameter_is_one_line_error_before_any_work(tmp_path, capsys, args, names):
    never = tmp_path / "never"
    code, out, err = _main(capsys, *args, "--out", str(never))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("Error: ")
    assert names in err
    assert not never.exists()


def test_rerun_replaces_the_outputs_and_discards_another_interrupted_run(demo, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(demo.out, out)
    shutil.copytree(demo.out / "ensemble", out / "ensemble.partial")  # as if seed 0 stopped
    old_png = (out / "fig1.png").read_bytes()
    proc = _demo(*TINY, "--seed", "1", "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "discarded an interrupted demo with seed=0" in proc.stderr
    assert "replaced the earlier demo's outputs" in proc.stderr
    with h5py.File(out / "ensemble" / "summary.h5", "r") as f:
        assert json.loads(f.attrs["parameters"])["root_seed"] == 1
    assert (out / "fig1.png").read_bytes() != old_png  # another packing
    assert sorted(p.name for p in out.iterdir()) == ["ensemble", "fig1.png", "fig2.png"]


@pytest.mark.slow
def test_an_interrupted_run_with_the_same_parameters_is_continued(demo, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    shutil.copytree(demo.out / "ensemble", out / "ensemble.partial")
    (out / "ensemble.partial" / "summary.h5").unlink()  # stopped before the reduction
    proc = _demo(*TINY, "--out", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert "resumed an interrupted run" in proc.stderr
    assert _printed(proc.stdout)["B0 peak"] == demo.lines["B0 peak"]


@pytest.mark.slow
def test_ctrl_c_leaves_a_resumable_run(tmp_path):
    out = tmp_path / "out"
    args = ["--n", "200", "--vc", "1e-4", "--out", str(out), "--quiet"]
    proc = subprocess.Popen([sys.executable, "-m", "forcetopo", "demo", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    manifest = out / "ensemble.partial" / "manifest.json"
    deadline = time.monotonic() + 240
    while not manifest.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(2.0)  # let the simulation start
    os.kill(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=240)
    assert proc.returncode == 130, stderr
    assert f"Continue with: forcetopo demo --out {out} --n 200" in stderr
    assert not (out / "fig1.png").exists()
    status = json.loads(manifest.read_text())["status"]["0"]["status"]
    assert status == "interrupted"
    again = _demo(*args)
    assert again.returncode == 0, again.stderr
    assert "resumed an interrupted run" in again.stderr
    assert (out / "fig1.png").read_bytes()[:8] == PNG_MAGIC


# ----------------------------------------------------------------------------- API, no run


def _summary(b0, targets, thresholds, fm, rho_c_b0=float("nan"), rho_c_z=0.8):
    b0 = np.asarray(b0, dtype=float)
    return SimpleNamespace(
        parameters={"config": {"n": 10}}, rho_target=np.asarray(targets, dtype=float),
        thresholds=np.asarray(thresholds, dtype=float),
        mean={"rho": np.asarray(targets, dtype=float) + 0.001, "b0": b0},
        fm=np.asarray(fm, dtype=float), b0_at_fm=b0.max(axis=1), rho_c_b0=rho_c_b0,
        rho_c_z=rho_c_z, notes={"rho_c_b0": "no finite value"},
    )


def test_headline_by_hand():
    from forcetopo.demo import demo_headline

    b0 = [[1, 2, 0], [3, 5, 5], [0, 4, 1]]  # peak 5 first at (row 1, col 1)
    h = demo_headline(_summary(b0, [0.80, 0.845, 0.90], [0.0, 1.5, 3.0], [1.5, 1.5, 1.5]))
    assert (h.b0_peak, h.b0_peak_per_n, h.b0_peak_rho, h.b0_peak_fbar) == (5, 0.5, 0.845, 1.5)
    assert (h.fm_rho, h.fm, h.b0_at_fm) == (0.845, 1.5, 5)
    assert (h.rho_first, h.rho_last, h.snapshots) == (0.801, 0.901, 3)
    assert math.isnan(h.rho_c_b0) and h.rho_c_z == 0.8
    assert h.rho_c_notes == {"b0": "no finite value"}


def test_headline_without_rho_085():
    from forcetopo.demo import demo_headline

    h = demo_headline(_summary([[1, 2], [3, 4]], [0.62, 0.80], [0.0, 1.0], [1.0, 1.0]))
    assert math.isnan(h.fm) and math.isnan(h.fm_rho)
    assert h.b0_peak == 4 and h.b0_peak_rho == 0.80


def _foreign_ensemble(out, demo):
    (out / "ensemble").mkdir()
    (out / "ensemble" / "mine.txt").write_text("not a demo's")


def _foreign_partial(out, demo):  # an ensemble directory without a manifest
    shutil.copytree(demo.out / "ensemble", out / "ensemble.partial")
    (out / "ensemble.partial" / "manifest.json").unlink()


def _foreign_figure(out, demo):
    (out / "fig1.png").write_bytes(b"my own figure")


@pytest.mark.parametrize("make", [_foreign_ensemble, _foreign_partial, _foreign_figure])
def test_foreign_files_are_not_replaced(demo, tmp_path, capsys, make):
    out = tmp_path / "out"
    out.mkdir()
    make(out, demo)
    before = sorted((p.relative_to(out), p.stat().st_size) for p in out.rglob("*"))
    code, stdout, err = _main(capsys, *TINY, "--out", str(out))
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and "is not the output of an earlier forcetopo demo" in err
    assert sorted((p.relative_to(out), p.stat().st_size) for p in out.rglob("*")) == before


def test_the_demo_has_one_module_path():
    import importlib

    import forcetopo

    assert forcetopo.run_demo is importlib.import_module("forcetopo.demo").run_demo
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("forcetopo.demo_run")
