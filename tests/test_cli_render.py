"""``forcetopo render`` (subprocess) and the file layer behind it: run files and CSVs to PNG,
truth CSVs that render back to the same photo, provenance, reruns, stops, bad input."""

import json
import subprocess
import sys
import zlib
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.photo.render import files as render_files
from forcetopo.photo.render.image import Optics, render_photo
from forcetopo.photo.render.files import render_run_file, write_photo_png
from forcetopo.photo.render.scene import Scene, read_contacts_csv
from forcetopo.photo import read_centers

RUN = Path(__file__).parent / "data" / "run-v1.0.h5"


def _render(*args):
    return subprocess.run([sys.executable, "-m", "forcetopo", "render", *map(str, args)],
                          capture_output=True, text=True, timeout=300)


def _render_here(capsys, *args):
    """``forcetopo render ARGS`` in this process (fast: for the error paths)."""
    from forcetopo.cli import main

    code = main(["render", *map(str, args)])
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out, err)


def _png_text(path):
    """The ``forcetopo`` tEXt chunk of a PNG, parsed."""
    data = Path(path).read_bytes()
    pos = 8
    while pos < len(data):
        length = int.from_bytes(data[pos:pos + 4], "big")
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        crc = int.from_bytes(data[pos + 8 + length:pos + 12 + length], "big")
        assert crc == zlib.crc32(kind + body) & 0xFFFFFFFF
        if kind == b"tEXt" and body.startswith(b"forcetopo\x00"):
            return json.loads(body[10:].decode("latin-1"))
        pos += 12 + length
    raise AssertionError("no forcetopo tEXt chunk")


def test_run_file_renders_every_snapshot_with_truth_that_renders_back(tmp_path):
    out = tmp_path / "out"
    res = _render(RUN, "--out", out, "--px-per-diameter", 40, "--supersample", 2, "--blur",
                  0.7, "--noise", 0.02, "--seed", 3, "--bits", 16, "-q")
    assert res.returncode == 0, res.stderr
    assert "2 photo(s) written" in res.stdout
    for k in (0, 1):
        name = out / f"run-v1.0-s{k:04d}"
        png = cv2.imread(str(name) + ".png", cv2.IMREAD_UNCHANGED)
        assert png.dtype == np.uint16 and png.ndim == 2
        meta = json.loads(Path(str(name) + ".json").read_text())
        assert _png_text(str(name) + ".png") == meta
        assert meta["request"]["input"]["snapshot"] == k
        assert meta["details"]["m_per_px"] == pytest.approx(0.01 / 40)
        # the truth CSVs and the recorded parameters give back the same photo
        centers, radii = read_centers(str(name) + ".disks.csv", index_base=1)
        contacts = read_contacts_csv(str(name) + ".contacts.csv")
        scene = Scene.build(centers, radii, contacts, tuple(meta["details"]["shape"]))
        optics = Optics(**(meta["request"]["optics"]))
        again = render_photo(scene, optics, seed=meta["request"]["seed"]).image
        np.testing.assert_array_equal(np.rint(again * 65535).astype(np.uint16), png)
        assert (png > 0).any()


def test_rerun_skips_finished_photos_and_redoes_changed_ones(tmp_path):
    out = tmp_path / "out"
    assert _render(f"{RUN}:-1", "--out", out, "-q").returncode == 0
    png = out / "run-v1.0-s0001.png"
    assert png.exists() and not (out / "run-v1.0-s0000.png").exists()
    stamp = png.stat().st_mtime_ns
    res = _render(f"{RUN}:1", "--out", out, "-q")
    assert "already up to date" in res.stdout and png.stat().st_mtime_ns == stamp
    (out / "run-v1.0-s0001.contacts.csv").unlink()  # a missing truth file is made again
    res = _render(f"{RUN}:1", "--out", out, "-q")
    assert "1 photo(s) written" in res.stdout and (out / "run-v1.0-s0001.contacts.csv").exists()
    res = _render(f"{RUN}:1", "--out", out, "-q", "--fsigma", "100")
    assert "1 photo(s) written" in res.stdout
    assert json.loads((out / "run-v1.0-s0001.json").read_text())["request"]["optics"][
        "fsigma"] == 100.0


def test_csv_input_renders_colour_and_light_field(tmp_path):
    disks = tmp_path / "disks.csv"
    disks.write_text("x,y,r\n31,31,20\n71.5,31,20.5\n")  # 1-based
    contacts = tmp_path / "contacts.csv"
    contacts.write_text("i,j,fn,ft,angle\n0,1,1.5,0.1,\n0,-1,1.5,-0.1,3.14159\n"
                        "1,-1,1.5,0.1,0\n")
    out = tmp_path / "out"
    res = _render(disks, "--contacts", contacts, "--m-per-px", 2.5e-4, "--fsigma",
                  "100,140,180", "--field", "light", "--size", "100x60", "--out", out)
    assert res.returncode == 0, res.stderr
    bgr = cv2.imread(str(out / "disks.png"), cv2.IMREAD_UNCHANGED)
    assert bgr.shape == (60, 100, 3) and bgr.dtype == np.uint8
    centers, radii = read_centers(disks)
    scene = Scene.build(centers, radii, read_contacts_csv(contacts), (60, 100))
    want = render_photo(scene, Optics(fsigma=(100.0, 140.0, 180.0), m_per_px=2.5e-4,
                                      field="light")).image
    np.testing.assert_array_equal(bgr[:, :, ::-1], np.rint(want * 255).astype(np.uint8))
    assert not (out / "disks.disks.csv").exists()  # the truth is the input


@pytest.mark.parametrize("extra, message", [
    (["--m-per-px", "1e-4"], "needs --contacts"),
    (["--contacts", "{dir}/c.csv"], "--m-per-px"),
    (["--contacts", "{dir}/bad.csv", "--m-per-px", "1e-4"], "j must be a disk index"),
    (["--contacts", "{dir}/c.csv", "--m-per-px", "1e-4", "--fsigma", "1,2"], "--fsigma"),
    (["--contacts", "{dir}/c.csv", "--m-per-px", "1e-4", "--size", "10by10"], "--size"),
    (["--contacts", "{dir}/c.csv", "--m-per-px", "1e-4", "--noise", "-1"], "noise"),
    (["--contacts", "{dir}/missing.csv", "--m-per-px", "1e-4"], "no such contacts file"),
])
def test_bad_input_is_one_line_error(tmp_path, capsys, extra, message):
    (tmp_path / "d.csv").write_text("x,y,r\n20,20,10\n")
    (tmp_path / "c.csv").write_text("i,j,fn,ft,angle\n0,-1,1,0,0\n0,-1,1,0,3.14159\n")
    (tmp_path / "bad.csv").write_text("i,j,fn,ft\n0,3,1,0\n")
    res = _render_here(capsys, tmp_path / "d.csv", *[e.format(dir=tmp_path) for e in extra],
                       "--out", tmp_path / "out")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error:") and message in lines[0], res.stderr
    assert not list((tmp_path / "out").glob("*.png")) if (tmp_path / "out").exists() else True


def test_bad_run_file_input(tmp_path, capsys):
    res = _render_here(capsys, f"{RUN}:5", "--out", tmp_path / "out")
    assert res.returncode == 2 and "out of range" in res.stderr
    res = _render_here(capsys, RUN, "--m-per-px", "1e-4", "--out", tmp_path / "out")
    assert res.returncode == 2 and "--diameter-m" in res.stderr
    not_h5 = tmp_path / "x.h5"
    not_h5.write_text("hello")
    res = _render_here(capsys, not_h5, "--out", tmp_path / "out")
    assert res.returncode == 2 and res.stderr.startswith("Error:")
    res = _render_here(capsys, RUN, "--out", not_h5)
    assert res.returncode == 2 and "not a directory" in res.stderr
    assert not_h5.read_text() == "hello"


def test_signal_stops_between_photos(tmp_path, monkeypatch):
    """A signal arriving while the first photo renders stops the loop before the second."""
    flag = type("Flag", (), {"signal": ""})()

    @contextmanager
    def fake_catch_signals():
        yield flag

    real = render_files._write_photo

    def write_then_signal(*args, **kwargs):
        path = real(*args, **kwargs)
        flag.signal = "SIGTERM"
        return path

    monkeypatch.setattr(render_files, "catch_signals", fake_catch_signals)
    monkeypatch.setattr(render_files, "_write_photo", write_then_signal)
    summary = render_run_file(str(RUN), tmp_path, lambda s: Optics(fsigma=100.0, m_per_px=s),
                              px_per_diameter=20, diameter_m=0.01, progress=False)
    assert summary.signal == "SIGTERM" and len(summary.written) == 1
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["run-v1.0-s0000.png"]


def test_png_writer_rounds_and_refuses_bad_shapes(tmp_path):
    image = np.array([[0.0, 0.5], [1.0, 2.0]])
    write_photo_png(tmp_path / "a.png", image, bits=8, metadata={"k": 1})
    np.testing.assert_array_equal(cv2.imread(str(tmp_path / "a.png"), cv2.IMREAD_UNCHANGED),
                                  [[0, 128], [255, 255]])
    assert _png_text(tmp_path / "a.png") == {"k": 1}
    with pytest.raises(InputError, match="grey"):
        write_photo_png(tmp_path / "b.png", np.zeros((2, 2, 2)))
    assert not (tmp_path / "b.png").exists()
