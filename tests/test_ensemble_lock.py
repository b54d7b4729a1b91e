"""One coordinator per directory: a second command on a locked directory is refused at once
naming the holder; a lock whose holder is gone is taken over with a message."""

import json
import os
import socket
import subprocess
import sys
import time

import pytest

from forcetopo.ensemble.lock import LOCK_NAME, DirectoryLock, DirectoryLocked, read_holder
from forcetopo.errors import InputError

from ensemble_cases import SLOW_FLAGS, TINY_FLAGS, cli_flags

TINY_ARGS = ["--preset", "poly-kinetic", *cli_flags(TINY_FLAGS), "--thresholds", "0:3:0.1"]


def _write_lock(root, *, pid, host=None, age=0.0):
    root.mkdir(parents=True, exist_ok=True)
    path = root / LOCK_NAME
    path.write_text(json.dumps({"pid": pid, "host": host or socket.gethostname(),
                                "started": time.time() - age, "command": "forcetopo ensemble x",
                                "token": "t" * 32}))
    if age:
        os.utime(path, (time.time() - age, time.time() - age))
    return path


@pytest.fixture
def live_pid():
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    yield proc.pid
    proc.kill()
    proc.wait()


@pytest.fixture
def dead_pid():
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_lock_names_its_holder_and_is_removed_on_release(tmp_path):
    root = tmp_path / "ens"
    with DirectoryLock(root) as lock:
        holder = read_holder(root / LOCK_NAME)
        assert holder.pid == os.getpid() and holder.host == socket.gethostname()
        assert holder.token == lock.holder.token and holder.started <= time.time()
        with DirectoryLock(root):  # re-entrant within one process
            pass
        assert (root / LOCK_NAME).exists()
    assert not (root / LOCK_NAME).exists()


def test_a_live_holder_is_refused_at_once(tmp_path, live_pid):
    root = tmp_path / "ens"
    _write_lock(root, pid=live_pid)
    t0 = time.monotonic()
    with pytest.raises(DirectoryLocked, match=f"pid {live_pid} on host") as info:
        DirectoryLock(root).acquire()
    assert time.monotonic() - t0 < 1.0
    assert isinstance(info.value, InputError)  # the CLI's exit status 2
    assert read_holder(root / LOCK_NAME).pid == live_pid  # untouched


def test_a_dead_holder_on_this_host_is_taken_over_with_a_message(tmp_path, dead_pid):
    root = tmp_path / "ens"
    _write_lock(root, pid=dead_pid)
    said = []
    with DirectoryLock(root, say=said.append):
        assert read_holder(root / LOCK_NAME).pid == os.getpid()
    assert len(said) == 1 and f"pid {dead_pid}" in said[0] and "no longer runs" in said[0]


def test_another_hosts_lock_is_taken_over_only_when_stale(tmp_path):
    root = tmp_path / "ens"
    _write_lock(root, pid=1, host="node-elsewhere", age=60.0)
    with pytest.raises(DirectoryLocked, match="node-elsewhere"):
        DirectoryLock(root, stale_seconds=600).acquire()
    _write_lock(root, pid=1, host="node-elsewhere", age=3600.0)
    said = []
    with DirectoryLock(root, say=said.append, stale_seconds=600):
        assert read_holder(root / LOCK_NAME).pid == os.getpid()
    assert len(said) == 1 and "not refreshed for 60 min" in said[0]


def test_a_reused_pid_does_not_hold_the_lock(tmp_path, live_pid):
    root = tmp_path / "ens"
    path = _write_lock(root, pid=live_pid)
    data = json.loads(path.read_text())
    data["proc_start"] = "1"  # not the start time of the process that now has this pid
    path.write_text(json.dumps(data))
    said = []
    with DirectoryLock(root, say=said.append):
        pass
    assert len(said) == 1 and "another process" in said[0]


def test_two_coordinators_on_one_directory(tmp_path):
    """The second of two `forcetopo ensemble` commands on one --out stops at once, exit 2,
    naming the first; the first is not disturbed."""
    out = tmp_path / "ens"
    args = [sys.executable, "-m", "forcetopo", "ensemble", "--preset", "poly-kinetic",
            *cli_flags(SLOW_FLAGS), "--thresholds", "0:3:0.1", "--realizations", "2",
            "--workers", "1", "--out", str(out)]
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while read_holder(out / LOCK_NAME) is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert read_holder(out / LOCK_NAME).pid == first.pid
        t0 = time.monotonic()
        second = subprocess.run(args, capture_output=True, text=True, timeout=120)
        assert time.monotonic() - t0 < 20  # an interpreter start, not a realization
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("Error: "), second.stderr
        assert f"pid {first.pid} on host {socket.gethostname()}" in lines[0]
        assert "forcetopo ensemble" in lines[0]
    finally:
        first.terminate()
        _, err = first.communicate(timeout=120)
    assert first.returncode == 143, err
    assert not (out / LOCK_NAME).exists()  # released on the way out


def test_reproduce_takes_the_lock_of_its_directory(tmp_path, live_pid):
    out = tmp_path / "repro"
    _write_lock(out, pid=live_pid)
    proc = subprocess.run([sys.executable, "-m", "forcetopo", "reproduce", "--budget", "quick",
                           "--out", str(out), "--data-out", str(tmp_path / "data"), "-q"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("Error: the reproduction directory") and f"pid {live_pid}" in last
    assert "Traceback" not in proc.stderr


def test_ensemble_api_holds_the_lock_and_releases_it(tmp_path, dead_pid, capsys):
    from forcetopo.ensemble.run import run_ensemble

    from ensemble_cases import THRESHOLDS, TINY

    out = tmp_path / "ens"
    _write_lock(out, pid=dead_pid)
    result = run_ensemble(TINY, out, realizations=1, workers=1, thresholds=THRESHOLDS,
                          progress=False)
    assert result.complete
    assert "taking over its lock" in capsys.readouterr().err
    assert not (out / LOCK_NAME).exists()
