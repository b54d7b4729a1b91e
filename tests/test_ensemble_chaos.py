"""Chaos (slow): workers killed, stopped and left stopped, finished and in-progress files
truncated or overwritten with 1 KiB of noise in the middle, a full disk (a file-size limit on
a round's processes), a second coordinator on the same directory, the coordinator itself
killed and restarted at random; the ensemble must end with exactly the summary of an
undisturbed run (every dataset of summary.h5 byte for byte)."""

import os
import random
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from forcetopo.ensemble.heartbeat import read_note

from ensemble_cases import SLOW_FLAGS, cli_flags

pytestmark = pytest.mark.slow

ARGS = ["--preset", "poly-kinetic", *cli_flags(SLOW_FLAGS), "--thresholds", "0:3:0.1",
        "--realizations", "5", "--workers", "2", "--flush-seconds", "0", "--hang-seconds", "8",
        "--retries", "50"]


#: Run the command with a file-size limit [bytes] (argv[1]) on its process tree.
_LIMITED = ("import resource, sys; limit = int(sys.argv[1]); "
            "resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit)); "
            "from forcetopo.cli import main; sys.exit(main(sys.argv[2:]))")


def _ensemble(out, limit=None, **kw):
    head = ([sys.executable, "-m", "forcetopo"] if limit is None
            else [sys.executable, "-c", _LIMITED, str(limit)])
    return subprocess.Popen([*head, "ensemble", *ARGS, "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _noise(path, rng):
    """The reproducer of silent damage: 1 KiB of random bytes in the middle, in place."""
    size = os.path.getsize(path)
    with open(path, "r+b") as fh:
        fh.seek(size // 2)
        fh.write(bytes(rng.getrandbits(8) for _ in range(1024)))


def _datasets(path):
    found = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                found[name] = (obj.dtype.str, obj.shape, np.asarray(obj[()]).tobytes())
        f.visititems(visit)
        found["attrs"] = {k: np.asarray(v).tobytes() for k, v in f.attrs.items()
                          if k not in ("forcetopo_version",)}
    return found


def _running_workers(out):
    pids = []
    for note in out.glob(".r[0-9][0-9][0-9][0-9].worker"):
        found = read_note(note)
        if found is not None:
            pids.append(found[1])
    return pids


def test_chaos_ends_with_the_undisturbed_summary(tmp_path):
    reference = tmp_path / "reference"
    ref = _ensemble(reference)
    _, err = ref.communicate(timeout=1800)
    assert ref.returncode == 0, err

    out = tmp_path / "chaos"
    rng = random.Random(20261218)
    stopped = set()
    events = []
    try:
        for round_ in range(40):
            full = rng.random() < 0.15  # a round on a "full disk"
            proc = _ensemble(out, limit=rng.choice([20_000, 150_000, 400_000]) if full else None)
            deadline = time.monotonic() + rng.uniform(2.0, 8.0)
            while time.monotonic() < deadline and proc.poll() is None:
                time.sleep(0.2)
            if proc.poll() is not None:  # finished this round
                _, err = proc.communicate()
                if full and proc.returncode != 0:  # one line naming the file, nothing else
                    events.append("full-disk")
                    lines = err.strip().splitlines()
                    assert proc.returncode == 1 and len(lines) == 1, err
                    assert lines[0].startswith("Error: ") and "File too large" in lines[0], err
                    assert not list(out.glob(".*.tmp-*")), list(out.iterdir())
                if proc.returncode == 0 and not full:
                    break
                continue
            action = rng.choice(["kill-worker", "stop-worker", "damage", "noise",
                                 "second-writer", "kill-coordinator", "term-coordinator"])
            events.append(action)
            pids = _running_workers(out)
            if action == "kill-worker" and pids:
                os.kill(rng.choice(pids), signal.SIGKILL)
            elif action == "stop-worker" and pids:
                pid = rng.choice(pids)
                os.kill(pid, signal.SIGSTOP)  # never resumed: the hang timeout must end it
                stopped.add(pid)
            elif action == "damage":
                files = sorted(out.glob("r*.measures.h5")) + sorted(out.glob("r[0-9]*[0-9].h5"))
                if files:
                    victim = rng.choice(files)
                    with open(victim, "r+b") as fh:
                        fh.truncate(os.path.getsize(victim) // 2)
            elif action == "noise":  # finished or in-progress files: checksums must tell
                files = sorted(out.glob("r*.measures.h5")) + sorted(out.glob("r[0-9]*[0-9].h5"))
                if files:
                    _noise(rng.choice(files), rng)
            elif action == "second-writer":  # refused at once, naming the holder
                second = _ensemble(out)
                _, err = second.communicate(timeout=300)
                lines = err.strip().splitlines()
                if proc.poll() is None:  # (the first may have just finished)
                    assert second.returncode == 2 and len(lines) == 1, err
                    assert "is in use by another forcetopo command" in lines[0], err
            elif action == "kill-coordinator":
                proc.kill()
            elif action == "term-coordinator":
                proc.terminate()
            try:
                proc.communicate(timeout=300)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.communicate()
        final = _ensemble(out)  # one more, undisturbed: finds any damage left from the last round
        _, err = final.communicate(timeout=1800)
        assert final.returncode == 0, (events, err)
    finally:
        for pid in stopped:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    assert len(events) >= 3, events
    a, b = _datasets(reference / "summary.h5"), _datasets(out / "summary.h5")
    assert a.keys() == b.keys()
    for name in a:
        assert a[name] == b[name], name
