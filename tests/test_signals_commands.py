"""SIGINT and SIGTERM sent to ``forcetopo analyze`` (many files), ``render`` and ``solve`` in a
subprocess, each once it is under way (a file or a progress marker seen, never a fixed sleep):
exactly one line on stderr besides the progress lines, exit status 130 / 143, and for
``analyze`` the finished files kept and the same command completing with the outputs of an
undisturbed run, byte for byte."""

from __future__ import annotations

import filecmp
import math
import signal
import subprocess
import sys
import textwrap
import time

import cv2
import numpy as np
import pytest

SIGNALS = [signal.SIGINT, signal.SIGTERM]
N_PHOTOS = 8


def _wait_for(proc, ready, what, timeout=120.0):
    deadline = time.monotonic() + timeout
    while not ready():
        assert proc.poll() is None, f"ended before {what}: {proc.communicate()}"
        assert time.monotonic() < deadline, f"no {what} after {timeout} s"
        time.sleep(0.02)


def _stop(proc, sig):
    """Send ``sig``; the process's stderr once it has ended."""
    try:
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()  # never left running, whatever failed
    return err


def _one_line(err: str, progress: str = "") -> str:
    """The one line of ``err`` that is not a progress line (starting with ``progress``)."""
    lines = [line for line in err.strip().splitlines()
             if not (progress and line.startswith(progress))]
    assert len(lines) == 1, err
    assert "Traceback" not in err and "Exception" not in err, err
    return lines[0]


def _popen(*args, cwd=None):
    return subprocess.Popen([sys.executable, *map(str, args)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, cwd=cwd)


# ----------------------------------------------------------------------------- analyze


@pytest.fixture(scope="module")
def photos(tmp_path_factory):
    """``N_PHOTOS`` noise photos (250 x 300 px) and the outputs of one undisturbed run."""
    here = tmp_path_factory.mktemp("photos")
    names = []
    for k in range(N_PHOTOS):
        rng = np.random.default_rng(k)
        image = cv2.GaussianBlur(rng.uniform(size=(250, 300)), (0, 0), 2.0)
        cv2.imwrite(str(here / f"p{k}.png"), np.rint(image / image.max() * 255)
                    .astype(np.uint8))
        names.append(f"p{k}.png")
    res = subprocess.run([sys.executable, "-m", "forcetopo", *_analyze_args(names, "ref")],
                         capture_output=True, text=True, cwd=here, timeout=300)
    assert res.returncode == 0, res.stderr
    return here, names


def _analyze_args(names, out):
    return ["analyze", *names, "--thresholds", "0:3:0.01", "--out", out]


def _same_outputs(a, b):
    files = ["betti.csv", "overlay.png", *(f"plots/p{k}.png" for k in range(N_PHOTOS))]
    match, mismatch, errors = filecmp.cmpfiles(a, b, files, shallow=False)
    assert (mismatch, errors) == ([], []), (mismatch, errors)
    # nothing left of the interrupted run: the files of an undisturbed one and its set record
    assert sorted(p.name for p in b.iterdir()) == sorted(p.name for p in a.iterdir()) == [
        ".analyze.set", "analyze.json", "betti.csv", "overlay.png", "plots"]


@pytest.mark.parametrize("sig", SIGNALS)
def test_analyze_stopped_keeps_finished_files_and_the_rerun_completes(photos, sig):
    here, names = photos
    out = f"stopped-{sig.name}"
    partial = here / out / ".partial"
    proc = _popen("-m", "forcetopo", *_analyze_args(names, out), cwd=here)
    _wait_for(proc, lambda: (partial / "p1.npz").exists(), "a second finished file")
    err = _stop(proc, sig)
    assert proc.returncode == 128 + sig, err
    assert _one_line(err, "analyze [") == f"Interrupted by {sig.name}.", err
    kept = sorted(p.name for p in partial.glob("*.npz"))
    assert "p0.npz" in kept and "p1.npz" in kept and len(kept) < N_PHOTOS, kept
    assert not (here / out / "betti.csv").exists()

    res = subprocess.run([sys.executable, "-m", "forcetopo", *_analyze_args(names, out)],
                         capture_output=True, text=True, cwd=here, timeout=300)
    assert res.returncode == 0, res.stderr
    assert f"kept the results of {len(kept)} of {N_PHOTOS} input(s)" in res.stdout
    _same_outputs(here / "ref", here / out)  # and the kept results are gone


def test_analyze_redoes_a_file_changed_since_its_result_was_kept(tmp_path):
    """A kept result is used only for the same file (size, mtime) and the same options."""
    from forcetopo.analyze import AnalyzeOptions, analyze_file
    from forcetopo.analyze.resume import PartialResults, provenance
    from forcetopo.photo import PhotoOptions

    photo = tmp_path / "a.png"
    cv2.imwrite(str(photo), (np.random.default_rng(1).uniform(size=(40, 50)) * 255)
                .astype(np.uint8))
    thresholds = np.linspace(0, 2, 21)
    options = AnalyzeOptions()
    key = provenance(str(photo), thresholds, options)
    analysis = analyze_file(photo, thresholds, options)
    partial = PartialResults(tmp_path / "out")
    assert partial.load("a", key) is None
    partial.save("a", key, analysis)
    back = partial.load("a", key)
    assert back.path == analysis.path and back.normalize == analysis.normalize
    for field in ("thresholds", "b0", "b1", "b1_raw", "foreground"):
        np.testing.assert_array_equal(getattr(back.records[0].curve, field),
                                      getattr(analysis.records[0].curve, field))
    assert back.records[0].normalization == analysis.records[0].normalization
    assert back.records[0].curve.min_hole_area == analysis.records[0].curve.min_hole_area

    other = AnalyzeOptions(photo=PhotoOptions(mode="intensity"))
    assert partial.load("a", provenance(str(photo), thresholds, other)) is None
    assert partial.load("a", provenance(str(photo), thresholds[:-1], options)) is None
    assert partial.load("a", provenance(str(photo), thresholds, options,
                                        images=("img", "a"))) is None
    cv2.imwrite(str(photo), np.zeros((40, 51), np.uint8))  # replaced by another photo
    assert partial.load("a", provenance(str(photo), thresholds, options)) is None
    (tmp_path / "out" / ".partial" / "a.npz").write_bytes(b"not an npz")
    assert partial.load("a", key) is None  # unreadable: analysed again
    partial.clear()
    assert not (tmp_path / "out" / ".partial").exists()


# ----------------------------------------------------------------------------- render


@pytest.mark.parametrize("sig", SIGNALS)
def test_render_stopped_between_photos_prints_one_line(tmp_path, sig):
    for k in range(N_PHOTOS):
        (tmp_path / f"d{k}.csv").write_text("x,y,r\n61,61,40\n141.5,61,40.5\n")
        (tmp_path / f"d{k}_contacts.csv").write_text(
            "i,j,fn,ft,angle\n0,1,1.5,0.1,\n0,-1,1.5,-0.1,3.14159\n1,-1,1.5,0.1,0\n")
    out = tmp_path / "out"
    proc = _popen("-m", "forcetopo", "render", *(f"d{k}.csv" for k in range(N_PHOTOS)),
                  "--contacts", "{stem}_contacts.csv", "--m-per-px", 1.25e-4, "--size",
                  "200x120", "--supersample", 4, "--out", out, "-q", cwd=tmp_path)
    _wait_for(proc, lambda: (out / "d0.png").exists(), "a first photo")
    err = _stop(proc, sig)
    assert proc.returncode == 128 + sig, err
    line = _one_line(err)
    assert line.startswith((f"Stopped by {sig.name};", f"Interrupted by {sig.name}")), err
    written = sorted(out.glob("d*.png"))
    # the photos are rendered in the order given: the stop left the first few, none after a gap,
    # and not the last one; no temporary file of a photo cut short stays behind
    assert [p.name for p in written] == [f"d{k}.png" for k in range(len(written))]
    assert len(written) < N_PHOTOS
    assert not list(out.glob(".*.tmp-*")), sorted(out.iterdir())
    for path in written:  # each photo written is whole: written atomically, before the stop
        assert cv2.imread(str(path), cv2.IMREAD_UNCHANGED).shape[:2] == (120, 200), path


# ----------------------------------------------------------------------------- solve

#: ``forcetopo solve`` as the command line runs it, printing ``fitting`` on stdout once the
#: first disk is fitted (the marker to wait for).
_SOLVE = textwrap.dedent("""
    import sys
    from forcetopo import _progress
    from forcetopo.cli import main

    update = _progress.ProgressBar.update

    def update_and_tell(self, step, *args, **kwargs):
        if step >= 1:
            print("fitting", flush=True)
        return update(self, step, *args, **kwargs)

    _progress.ProgressBar.update = update_and_tell
    sys.exit(main(["solve", *sys.argv[1:]]))
""")


def _packing_photo(tmp_path, rows=6, cols=6, radius=20.0):
    """A photo of touching disks (forces: a uniform squeeze) and its 1-based centres CSV."""
    from forcetopo.photo.render.image import Optics, render_photo
    from forcetopo.photo.render.scene import ContactForces, Scene
    from forcetopo.photo.solve.packing_fit import contact_list

    centers = np.array([(30 + a * 2 * radius * math.sqrt(0.75),
                         30 + b * 2 * radius + (radius if a % 2 else 0))
                        for a in range(rows) for b in range(cols)])
    radii = np.full(len(centers), radius)
    contacts = contact_list(centers, radii, tolerance=0.05)
    scene = Scene.build(centers, radii, ContactForces.from_arrays(
        contacts.i, contacts.j, np.full(contacts.m, 0.1), np.zeros(contacts.m),
        contacts.angle), margin=6)
    image = render_photo(scene, Optics(fsigma=100.0, m_per_px=1e-4, blur=1.0)).image
    photo = tmp_path / "photo.png"
    cv2.imwrite(str(photo), np.rint(np.clip(image, 0, 1) * 255).astype(np.uint8))
    disks = tmp_path / "disks.csv"
    disks.write_text("x,y,r\n" + "".join(f"{c + 1},{r + 1},{q}\n" for (r, c), q in
                                         zip(centers.tolist(), radii.tolist())))
    return photo, disks


@pytest.mark.parametrize("sig", SIGNALS)
def test_solve_stopped_prints_one_line_with_the_signals_status(tmp_path, sig):
    photo, disks = _packing_photo(tmp_path)
    out = tmp_path / "out"
    proc = _popen("-c", _SOLVE, photo, "--centers", disks, "--fsigma", 100, "--m-per-px",
                  1e-4, "--field", "dark", "--out", out)
    _wait_for(proc, lambda: proc.stdout.readline().strip() == "fitting", "a fitted disk")
    err = _stop(proc, sig)
    assert proc.returncode == 128 + sig, err
    line = _one_line(err)
    assert line.startswith((f"Interrupted ({sig.name}): disks not fitted are flagged",
                            f"Interrupted by {sig.name}")), err
    if line.startswith("Interrupted ("):  # stopped in the fit: the partial solution written
        assert "stopped" in (out / "disks.csv").read_text()
