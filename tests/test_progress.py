"""The stderr progress bar: quiet off a terminal, draws on demand, sane rate and ETA."""

import io
import sys

import pytest

from forcetopo._progress import Counter, ProgressBar, format_duration


class FakeClock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_quiet_when_not_a_terminal():
    stream = io.StringIO()
    bar = ProgressBar(1000, stream=stream)  # StringIO is not a TTY
    bar.update(500, force=True, rho=0.7)
    bar.close()
    assert stream.getvalue() == "" and not bar.due()


def test_rate_eta_and_fields():
    clock = FakeClock()
    stream = io.StringIO()
    bar = ProgressBar(10_000, start=2_000, enabled=True, stream=stream, clock=clock, interval=1.0)
    clock.t += 4.0
    assert bar.rate(4_000) == 500.0
    line = bar.line(4_000, {"rho": 0.71234, "Z": 3.5})
    assert "40.0%" in line and "rho=0.7123" in line and "Z=3.5" in line
    assert "500 steps/s" in line and "ETA 12s" in line  # 6000 steps left at 500/s
    bar.update(4_000, rho=0.7)
    assert stream.getvalue().startswith("\r[") and not bar.due()
    clock.t += 0.5
    bar.update(4_100, rho=0.8)  # too soon: not redrawn
    assert "rho=0.8" not in stream.getvalue()
    clock.t += 1.0
    bar.update(4_200, rho=0.8)
    assert "rho=0.8" in stream.getvalue()
    bar.close()
    assert stream.getvalue().endswith("\n")


def test_format_duration():
    assert [format_duration(s) for s in (5, 75, 3725, float("nan"), -1)] == [
        "5s", "1m15s", "1h02m", "?", "?"]


def test_item_progress_over_files():
    import io

    from forcetopo._progress import ItemProgress

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    bar = ItemProgress(4, "analyze", stream=tty)
    bar.step("x.png")
    bar.message("Error: y.png: empty file")  # ends the bar's line first
    bar.step("y.png")
    bar.close()
    assert tty.getvalue() == ("\r\x1b[Kanalyze [######------------------] 1/4 x.png\n"
                              "Error: y.png: empty file\n"
                              "\r\x1b[Kanalyze [############------------] 2/4 y.png\n")
    plain = io.StringIO()  # not a terminal: one line per file
    bar = ItemProgress(2, "analyze", stream=plain)
    bar.step("x.png")
    bar.step("y.png")
    bar.close()
    assert plain.getvalue().splitlines() == ["analyze [############------------] 1/2 x.png",
                                             "analyze [########################] 2/2 y.png"]


def test_counter_counts_without_a_total():
    clock = FakeClock()
    stream = io.StringIO()
    count = Counter("import", "frames", enabled=True, stream=stream, clock=clock, interval=1.0)
    clock.t += 2.0
    assert count.line(3_000) == "import: 3,000 frames (1,500 frames/s)"
    count(3_000)  # a progress(count) callback
    assert stream.getvalue() == "\rimport: 3,000 frames (1,500 frames/s)\x1b[K"
    clock.t += 0.5
    count(3_100)  # too soon: not redrawn
    assert "3,100" not in stream.getvalue()
    clock.t += 1.0
    count(4_000)
    assert "4,000 frames" in stream.getvalue() and "%" not in stream.getvalue()
    count.close()
    assert stream.getvalue().endswith("\n")
    quiet = io.StringIO()
    off = Counter("import", "frames", stream=quiet)  # StringIO is not a TTY
    off(10)
    off.close()
    assert quiet.getvalue() == "" and Counter(unit="frames").line(0).startswith("0 frames")


class _Terminal(io.StringIO):
    def isatty(self):
        return True


@pytest.mark.parametrize("bar_kind", ["items", "steps", "counter"])
@pytest.mark.parametrize("failure", ["io", "input", "interrupt"])
def test_a_failing_commands_last_line_stands_alone(monkeypatch, tmp_path, bar_kind, failure):
    """A command fails while its progress line is drawn in place on a terminal: stderr ends
    with the one ``Error:`` (or ``Interrupted``) line, alone, after the progress line's end."""
    import errno

    import forcetopo.cli.figures
    from forcetopo import cli
    from forcetopo._progress import ItemProgress
    from forcetopo.errors import InputError

    terminal = _Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)

    def failing(args):
        if bar_kind == "items":
            ItemProgress(3, "figures").step("fig1")
        elif bar_kind == "steps":
            ProgressBar(10).update(4, force=True)
        else:
            Counter("figures", "frames", enabled=True)(7)
        if failure == "io":
            raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / "o" / "f.csv"))
        if failure == "input":
            raise InputError("a bad flag; use a good one")
        raise KeyboardInterrupt

    monkeypatch.setattr(forcetopo.cli.figures, "run", failing)
    code = cli.main(["figures", str(tmp_path), "--out", str(tmp_path / "o")])
    text = terminal.getvalue()
    assert code == {"io": 1, "input": 2, "interrupt": 130}[failure]
    assert text.endswith("\n") and "\r" in text  # a bar was drawn in place
    before, last = text[:-1].rsplit("\n", 1)
    assert last.startswith("Interrupted by SIGINT." if failure == "interrupt" else "Error: ")
    assert before.startswith("\r") and "\x1b" not in last and "\r" not in last


def test_end_open_lines_ends_only_open_lines():
    from forcetopo._progress import end_open_lines

    drawn, closed = _Terminal(), _Terminal()
    bar = ProgressBar(10, enabled=True, stream=drawn)
    bar.update(3, force=True)
    done = ProgressBar(10, enabled=True, stream=closed)
    done.update(10, force=True)
    done.close()
    end_open_lines()
    end_open_lines()
    assert drawn.getvalue().endswith("\x1b[K\n") and drawn.getvalue().count("\n") == 1
    assert closed.getvalue().count("\n") == 1
