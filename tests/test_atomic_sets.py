"""One command's outputs land as a set (``forcetopo._atomic.staged_outputs``): all new or all
old after a failed write, a signal, or a kill among the renames of the commit."""

import errno
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from forcetopo._atomic import finish_staged_outputs, staged_outputs, write_text_atomically


def _tree(directory):
    """Every file under ``directory`` (hidden ones too) -> its text."""
    directory = Path(directory)
    return {p.relative_to(directory).as_posix(): p.read_text()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def _visible(directory):
    return {k: v for k, v in _tree(directory).items() if not k.split("/")[-1].startswith(".")}


def _write_set(out, tag, names, prune=True):
    with staged_outputs(out, "cmd", prune=prune) as stage:
        for name in names:
            (stage.path / name).parent.mkdir(parents=True, exist_ok=True)
            write_text_atomically(stage.path / name, f"{tag} {name}\n")
    return stage


def test_a_set_replaces_the_previous_one_and_drops_its_stale_files(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("the user's own\n")
    _write_set(out, "old", ["a.csv", "b.csv", "plots/x.png", "plots/y.png"])
    stage = _write_set(out, "new", ["a.csv", "plots/x.png", "c.json"])
    assert _visible(out) == {"a.csv": "new a.csv\n", "c.json": "new c.json\n",
                             "plots/x.png": "new plots/x.png\n", "mine.txt": "the user's own\n"}
    assert not stage.path.exists() and stage.final(stage.path / "a.csv") == str(out / "a.csv")
    assert sorted(p.name for p in out.iterdir() if p.name.startswith(".")) == [".cmd.set"]


def test_without_pruning_the_files_not_written_stay(tmp_path):
    out = tmp_path / "out"
    _write_set(out, "old", ["fig1.png", "fig2.png"], prune=False)
    _write_set(out, "new", ["fig2.png"], prune=False)
    assert _visible(out) == {"fig1.png": "old fig1.png\n", "fig2.png": "new fig2.png\n"}


@pytest.mark.parametrize("failure", ["disk full", "interrupt"])
def test_a_failure_midway_leaves_the_old_set_whole(tmp_path, failure):
    out = tmp_path / "out"
    _write_set(out, "old", ["a.csv", "b.csv", "c.json"])
    before = _tree(out)
    error = (OSError(errno.ENOSPC, "No space left on device") if failure == "disk full"
             else KeyboardInterrupt())
    with pytest.raises(type(error)) as caught:
        with staged_outputs(out, "cmd") as stage:
            write_text_atomically(stage.path / "a.csv", "new a.csv\n")
            if failure == "disk full":
                raise OSError(errno.ENOSPC, "No space left on device",
                              str(stage.path / "b.csv"))
            raise error
    assert _tree(out) == before  # not one new file, no staging directory left
    if failure == "disk full":  # named as the file it would have become
        assert caught.value.filename == str(out / "b.csv") and caught.value.errno == errno.ENOSPC


def test_a_kill_among_the_renames_is_finished_by_the_next_writer(tmp_path):
    """The process dies (``os._exit``, like SIGKILL) after the first file of the new set is in
    place: the directory holds a mix until the next ``staged_outputs`` on it, which finishes
    the commit first, so that the new set is whole before it writes its own."""
    out = tmp_path / "out"
    _write_set(out, "old", ["a.csv", "b.csv", "c.json"])
    script = textwrap.dedent(f"""
        import os, sys
        sys.path.insert(0, {str(Path(__file__).parents[1])!r})
        import forcetopo._atomic as atomic
        real, moved = os.replace, []
        def dying(src, dst):
            real(src, dst)
            if (os.path.dirname(os.fspath(dst)) == {str(out)!r}
                    and not os.path.basename(dst).startswith(".")):
                moved.append(dst)
                if len(moved) == 1:
                    os._exit(9)
        atomic.os.replace = dying
        with atomic.staged_outputs({str(out)!r}, "cmd") as stage:
            for name in ("a.csv", "b.csv"):
                atomic.write_text_atomically(stage.path / name, "new " + name + "\\n")
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert proc.returncode == 9, proc.stderr
    mixed = _visible(out)
    assert mixed["a.csv"] == "new a.csv\n" and mixed["b.csv"] == "old b.csv\n"  # cut short
    handled = finish_staged_outputs(out)
    assert [p.name.split("-")[0] for p in handled] == [".cmd.commit"]
    assert _visible(out) == {"a.csv": "new a.csv\n", "b.csv": "new b.csv\n"}  # c.json: stale
    assert sorted(_tree(out)) == [".cmd.set", "a.csv", "b.csv"]


def test_a_dead_writers_staging_directory_is_removed_a_live_ones_kept(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    stale = out / f".cmd.stage-{dead}-0123456789abcdef"
    live = out / f".cmd.stage-{os.getppid()}-0123456789abcdef"
    for directory in (stale, live):
        directory.mkdir()
        (directory / "a.csv").write_text("half\n")
    _write_set(out, "new", ["a.csv"])
    assert not stale.exists() and live.exists() and (out / "a.csv").read_text() == "new a.csv\n"
