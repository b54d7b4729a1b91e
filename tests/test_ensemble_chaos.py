"""Chaos (slow): workers killed, stopped and left stopped, finished and in-progress files
truncated or overwritten with 1 KiB of noise in the middle, a full disk (a file-size limit on
a round's processes), a second coordinator on the same directory, the coordinator itself
killed and restarted, each at a random one of the points where the ensemble has written
something new; the ensemble must end with exactly the summary of an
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


#: What can be done to a running ensemble; the first two end its coordinator.
ACTIONS = ["kill-coordinator", "term-coordinator", "kill-worker", "stop-worker", "damage",
           "noise", "second-writer"]

#: The chaos loop deals every action twice, in a random order (then the ensemble is left to
#: finish); at least MIN_DISTURBANCES must have been done, whatever the machine's speed.
DECK = 2
MIN_DISTURBANCES = 6
#: A coordinator that neither writes anything new nor exits for this long [s] has hung
#: (its hang timeout, --hang-seconds, is 8 s): the test fails rather than wait for ever.
STALL_SECONDS = 240


def _written(out):
    """What the ensemble has written so far: name, size and modification time of its run and
    measures files (a new checkpoint, a finished realization, a measured one all change it)."""
    marks = []
    for path in sorted(out.glob("r[0-9]*.h5")):
        try:
            st = path.stat()
        except FileNotFoundError:  # replaced between the listing and the stat
            continue
        marks.append((path.name, st.st_size, st.st_mtime_ns))
    return tuple(marks)


def _results(out):
    return sorted(out.glob("r*.measures.h5")) + sorted(out.glob("r[0-9]*[0-9].h5"))


def _disturb(action, out, proc, rng, stopped):
    """Do ``action`` to the ensemble in ``out`` run by ``proc``; False if there was nothing to
    do it to (no worker running, no file written yet)."""
    pids = _running_workers(out)
    files = _results(out)
    if action in ("kill-worker", "stop-worker") and not pids:
        return False
    if action in ("damage", "noise") and not files:
        return False
    if action in ("kill-worker", "stop-worker"):
        pid = rng.choice(pids)
        try:  # SIGSTOP: never resumed, the hang timeout must end it
            os.kill(pid, signal.SIGKILL if action == "kill-worker" else signal.SIGSTOP)
        except ProcessLookupError:  # the note outlived its worker by a moment
            return False
        if action == "stop-worker":
            stopped.add(pid)
    elif action == "damage":
        victim = rng.choice(files)
        with open(victim, "r+b") as fh:
            fh.truncate(os.path.getsize(victim) // 2)
    elif action == "noise":  # finished or in-progress files: checksums must tell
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
    return True


def _hung(proc, events, out, seconds=STALL_SECONDS):
    """Fail: the coordinator ``proc`` made no progress, or did not exit, for ``seconds`` (it
    is killed)."""
    workers = _running_workers(out)
    proc.kill()
    proc.communicate()
    pytest.fail(f"the coordinator hung for {seconds} s after {events} (workers {workers} in "
                "their notes)")


def test_chaos_ends_with_the_undisturbed_summary(tmp_path):
    """Disturbances are keyed to the ensemble's progress, not to the clock: each time it has
    written something new (a checkpoint, a finished or measured realization) the next one of
    a deck holding every action twice (a coordinator killed first, the rest shuffled) is
    done (one that has nothing to act on yet waits for the next progress); the second round
    runs on a full disk (a file-size limit below a run file's size), later ones may (and are
    not disturbed otherwise); a coordinator that finishes before MIN_DISTURBANCES finds a
    finished file damaged and is started again. So the loop disturbs as much, and as
    variously, on a fast machine as on a slow one, and ends; a coordinator that hangs fails
    it."""
    reference = tmp_path / "reference"
    ref = _ensemble(reference)
    _, err = ref.communicate(timeout=1800)
    assert ref.returncode == 0, err

    out = tmp_path / "chaos"
    rng = random.Random(20261218)
    stopped = set()
    events = []
    deck = ACTIONS * DECK
    deck.remove("kill-coordinator")
    rng.shuffle(deck)
    deck.insert(0, "kill-coordinator")  # the first round ends with work left for the second
    try:
        for round_ in range(60):
            full = round_ == 1 or rng.random() < 0.15  # a round on a "full disk" (the limit
            limit = 20_000 if round_ == 1 else rng.choice([20_000, 150_000, 400_000])
            proc = _ensemble(out, limit=limit if full else None)  # is its disturbance)
            seen, progressed = _written(out), time.monotonic()
            while proc.poll() is None and deck and not full:
                time.sleep(0.05)
                now = _written(out)
                if now == seen:
                    if time.monotonic() - progressed > STALL_SECONDS:
                        _hung(proc, events, out)
                    continue
                progressed = time.monotonic()
                action = deck[0]
                if _disturb(action, out, proc, rng, stopped):
                    events.append(action)
                    deck.pop(0)
                seen = _written(out)  # our own damage is not the ensemble's progress
                if action in ACTIONS[:2]:
                    break
            try:  # (the rest of the ensemble may run undisturbed meanwhile)
                _, err = proc.communicate(timeout=1200)
            except subprocess.TimeoutExpired:
                _hung(proc, events, out, 1200)
            if full and proc.returncode not in (0, -9, -15, 143):  # the file-size limit
                events.append("full-disk")  # ends with one line naming the file
                lines = err.strip().splitlines()
                errors = [x for x in lines if x.startswith("Error: ")]
                assert proc.returncode == 1 and errors == lines[-1:], err
                assert "File too large" in lines[-1] and "Traceback" not in err, err
                assert not list(out.glob(".*.tmp-*")), list(out.iterdir())
            if proc.returncode == 0 and not full:
                if len(events) >= MIN_DISTURBANCES:
                    break
                # finished too soon: a finished file damaged, for the next round to find
                action = rng.choice(["damage", "noise"])
                assert _disturb(action, out, proc, rng, stopped)
                events.append(f"{action} (finished)")
        final = _ensemble(out)  # one more, undisturbed: finds any damage left from the last round
        _, err = final.communicate(timeout=1800)
        assert final.returncode == 0, (events, err)
    finally:
        for pid in stopped:
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass
    print(f"{len(events)} disturbances: {', '.join(events)}")  # (shown with pytest -s)
    assert len(events) >= MIN_DISTURBANCES and "full-disk" in events, events
    a, b = _datasets(reference / "summary.h5"), _datasets(out / "summary.h5")
    assert a.keys() == b.keys()
    for name in a:
        assert a[name] == b[name], name


# -- bit flips, a full disk at each stage, two writers per command

def _flip_bits(path, rng, count=8):
    """Flip ``count`` single bits at random offsets in the second half of ``path`` (where the
    datasets' chunks are), in place: damage no length or structure check can see."""
    size = os.path.getsize(path)
    with open(path, "r+b") as fh:
        for _ in range(count):
            offset = rng.randrange(size // 2, size)
            fh.seek(offset)
            byte = fh.read(1)[0]
            fh.seek(offset)
            fh.write(bytes([byte ^ (1 << rng.randrange(8))]))


def _finish(out):
    proc = _ensemble(out)
    _, err = proc.communicate(timeout=1800)
    assert proc.returncode == 0, err
    return err


def _same_summary(reference, out):
    a, b = _datasets(reference / "summary.h5"), _datasets(out / "summary.h5")
    assert a.keys() == b.keys()
    for name in a:
        assert a[name] == b[name], name


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("chaos-reference") / "reference"
    _finish(out)
    return out


def test_bit_flips_in_finished_files_are_caught_and_redone(reference, tmp_path):
    import shutil

    out = tmp_path / "flipped"
    shutil.copytree(reference, out)
    rng = random.Random(20261224)
    victims = [*sorted(out.glob("r*.measures.h5"))[:2], sorted(out.glob("r[0-9]*[0-9].h5"))[-1]]
    for victim in victims:
        _flip_bits(victim, rng)
    err = _finish(out)
    assert "Warning" in err and "damaged" in err, err  # one warning line per damaged file
    _same_summary(reference, out)


def test_bit_flips_in_in_progress_files_are_caught_and_redone(reference, tmp_path):
    out = tmp_path / "in-progress"
    rng = random.Random(7)
    proc = _ensemble(out)
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.5)
        if list(out.glob("r[0-9]*[0-9].h5")) and list(out.glob("r*.measures.h5")):
            break
    proc.terminate()  # checkpointed; the run files of the running realizations are partial
    proc.communicate(timeout=300)
    for victim in sorted(out.glob("r[0-9]*[0-9].h5")) + sorted(out.glob(".r*.good.h5")):
        _flip_bits(victim, rng)
    _finish(out)
    _same_summary(reference, out)


def test_a_full_disk_at_each_stage_is_one_line_and_the_rerun_is_undisturbed(reference,
                                                                          tmp_path):
    """Limits below the manifest, a run file's first write, a finished run file and the
    summary: each round stops with one line naming the file, leaves no temporary file, and
    the next round continues; the last, unlimited, ends with the undisturbed summary."""
    sizes = {"manifest": os.path.getsize(reference / "manifest.json"),
             "run file": min(os.path.getsize(p) for p in reference.glob("r[0-9]*[0-9].h5")),
             "summary": os.path.getsize(reference / "summary.h5")}
    out = tmp_path / "full"
    for stage, limit in [("manifest", 1), ("run file", sizes["manifest"] + 1),
                         ("run file", sizes["run file"] // 2), ("summary", sizes["summary"] - 1)]:
        proc = _ensemble(out, limit=limit)
        _, err = proc.communicate(timeout=1800)
        if proc.returncode == 0:  # nothing at this stage was larger than the limit
            continue
        lines = err.strip().splitlines()
        errors = [x for x in lines if x.startswith("Error: ")]
        assert proc.returncode == 1 and len(errors) == 1, (stage, err)
        assert "File too large" in errors[0] and str(out) in errors[0], (stage, err)
        assert "Traceback" not in err and not list(out.rglob(".*.tmp-*")), (stage, err)
    _finish(out)
    _same_summary(reference, out)


def _two_writers(first_args, second_args, lock, timeout=600):
    """Start ``first_args``; once its lock ``lock`` exists start ``second_args`` on the same
    output: if the first still runs when the second ends, the second must have been refused
    with one line naming the holder."""
    head = [sys.executable, "-m", "forcetopo"]
    first = subprocess.Popen([*head, *map(str, first_args)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + timeout
        while not lock.exists() and first.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        second = subprocess.run([*head, *map(str, second_args)], capture_output=True,
                                text=True, timeout=timeout)
        overlapped = first.poll() is None
        _, err = first.communicate(timeout=timeout)
        assert first.returncode == 0, err
        if overlapped:
            lines = second.stderr.strip().splitlines()
            assert second.returncode == 2 and len(lines) == 1, second.stderr
            assert "is in use by another forcetopo command" in lines[0], second.stderr
            assert f"pid {first.pid}" in lines[0], second.stderr
        else:
            assert second.returncode == 0, second.stderr
        return overlapped
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()


def test_two_writers_per_command(reference, tmp_path):
    """Every command that writes: a second one on the same output while the first runs is
    refused and the first ends as if alone."""
    run = sorted(reference.glob("r[0-9]*[0-9].h5"))[0]
    photos = tmp_path / "photos"
    sim_args = ["--preset", "poly-kinetic", *cli_flags(SLOW_FLAGS), "--quiet"]
    cases = {
        "simulate": (["simulate", *sim_args, "--out", tmp_path / "sim.h5"],
                     ["simulate", *sim_args, "--overwrite", "--out", tmp_path / "sim.h5"],
                     tmp_path / ".sim.h5.lock"),
        "render": (["render", run, "--px-per-diameter", "20", "--quiet", "--out", photos],
                   ["render", run, "--px-per-diameter", "20", "--quiet", "--out", photos],
                   photos / ".lock"),
        "analyze": (["analyze", run, "--out", tmp_path / "an"],
                    ["analyze", run, "--out", tmp_path / "an"], tmp_path / "an" / ".lock"),
        "figures": (["figures", reference, "--only", "2", "--out", tmp_path / "fig"],
                    ["figures", reference, "--only", "2", "--out", tmp_path / "fig"],
                    tmp_path / "fig" / ".lock"),
        "ensemble": (["ensemble", *ARGS, "--out", tmp_path / "ens"],
                     ["ensemble", *ARGS, "--out", tmp_path / "ens"],
                     tmp_path / "ens" / ".lock"),
    }
    overlapped = {name: _two_writers(*case) for name, case in cases.items()}
    photo = sorted(photos.glob("*.png"))[-1]
    centers = photo.with_name(photo.stem + ".disks.csv")
    solve = ["solve", photo, "--centers", centers, "--fsigma", "140", "--m-per-px", "5e-4",
             "--walls", "none", "--quiet", "--out", tmp_path / "solved"]
    overlapped["solve"] = _two_writers(solve, solve, tmp_path / "solved" / ".lock")
    compare = ["compare", reference, photo, "--centers", centers, "--out", tmp_path / "cmp"]
    overlapped["compare"] = _two_writers(compare, compare, tmp_path / "cmp" / ".lock")
    assert sum(overlapped.values()) >= 4, overlapped  # most of them did run at once
