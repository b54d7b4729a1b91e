"""``forcetopo figures`` as a user runs it: files written and listed, skips, one-line errors."""

import subprocess
import sys

import pytest

from forcetopo.cli import main


def _run(capsys, *args):
    code = main(["figures", *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _one_line_error(err, *patterns):
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), err
    for p in patterns:
        assert p in lines[0], (p, lines[0])


def test_draws_and_lists_the_files(tiny_reproduction, tmp_path, capsys):
    out = tmp_path / "figs"
    code, stdout, err = _run(capsys, str(tiny_reproduction), "--out", str(out),
                             "--only", "1,3", "--format", "png")
    assert code == 0, err
    assert sorted(p.name for p in out.iterdir()) == ["fig1.png", "fig3.png"]
    assert stdout.splitlines() == [f"wrote {out / 'fig1.png'}", f"wrote {out / 'fig3.png'}"]
    assert (out / "fig1.png").read_bytes().startswith(b"\x89PNG")


def test_skips_are_reported_and_nothing_drawn_is_an_error(tiny_reproduction, tmp_path, capsys):
    code, stdout, err = _run(capsys, str(tiny_reproduction / "systems" / "mono-static"),
                             "--out", str(tmp_path / "o"), "--only", "1,2")
    assert code == 2
    hint = " (found mono-static; --system mono-static draws it)"
    assert stdout.splitlines() == ["skipped fig1: no poly-kinetic ensemble" + hint,
                                   "skipped fig2: no poly-kinetic ensemble" + hint]
    _one_line_error(err, "no figure drawn", "no poly-kinetic ensemble")
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_system_draws_figures_1_to_3_of_another_preset(tiny_reproduction, tmp_path, capsys):
    # a user with one poly-static ensemble gets its Figs. 1-3, titled by that system
    from forcetopo.figures import load_sources

    ensemble = tiny_reproduction / "systems" / "poly-static"
    out = tmp_path / "o"
    code, stdout, err = _run(capsys, str(ensemble), "--out", str(out), "--only", "1,2,3,4",
                             "--format", "png", "--system", "poly-static")
    assert code == 0, err
    assert stdout.splitlines() == [f"wrote {out / f'fig{k}.png'}" for k in (1, 2, 3)] + \
        ["skipped fig4: no mono-static ensemble"]
    from forcetopo.figures.fig2 import figure_2

    entry = load_sources([ensemble]).system("poly-static")
    fig = figure_2(load_sources([ensemble]), preset="poly-static")
    assert fig._suptitle.get_text().startswith("poly-static (rp=0.2")
    assert entry.preset == "poly-static"
    # the default (poly-kinetic) is unchanged where it exists
    code, stdout, _ = _run(capsys, str(tiny_reproduction), "--out", str(tmp_path / "p"),
                           "--only", "2", "--format", "png")
    assert code == 0 and stdout.splitlines() == [f"wrote {tmp_path / 'p' / 'fig2.png'}"]


@pytest.mark.parametrize("args, patterns", [
    (["{missing}"], ["does not exist"]),
    (["{empty}"], ["no summary.h5 found", "forcetopo ensemble"]),
    (["{tiny}", "--only", "1,7"], ["unknown figure '7'", "rho_c"]),
    (["{tiny}", "--format", "png,gif"], ["unknown figure format gif"]),
])
def test_bad_input_is_one_line(args, patterns, tiny_reproduction, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    paths = {"missing": tmp_path / "missing", "empty": tmp_path / "empty",
             "tiny": tiny_reproduction}
    argv = [a.format(**paths) for a in args]
    code, _, err = _run(capsys, *argv, "--out", str(tmp_path / "o"))
    assert code == 2
    _one_line_error(err, *patterns)


def test_unwritable_out_is_one_line(tiny_reproduction, tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    code, _, err = _run(capsys, str(tiny_reproduction), "--out", str(blocker), "--only", "2")
    assert code == 2
    _one_line_error(err, str(blocker), "--out")


def test_subprocess_errors_and_help(tmp_path):
    run = subprocess.run([sys.executable, "-m", "forcetopo", "figures", str(tmp_path / "nope"),
                          "--out", str(tmp_path / "o")], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 2
    _one_line_error(run.stderr, "does not exist")
    run = subprocess.run([sys.executable, "-m", "forcetopo", "figures", str(tmp_path)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    _one_line_error(run.stderr, "--out")
    run = subprocess.run([sys.executable, "-m", "forcetopo", "figures", "--help"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and "--only" in run.stdout and "rho_c" in run.stdout


def test_a_broken_figure_is_one_error_line_and_exit_1(tiny_reproduction, tmp_path, capsys,
                                                      monkeypatch):
    import forcetopo.figures.fig3 as fig3_module

    def broken(sources):
        raise ValueError("bad\nvalue")

    monkeypatch.setattr(fig3_module, "figure_3", broken)
    out = tmp_path / "o"
    code, stdout, err = _run(capsys, str(tiny_reproduction), "--out", str(out),
                             "--only", "2,3", "--format", "png")
    assert code == 1
    assert stdout.splitlines() == [f"wrote {out / 'fig2.png'}"]
    _one_line_error(err, "fig3: ValueError: bad value", "--debug")
