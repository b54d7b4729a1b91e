"""The stderr progress bar: quiet off a terminal, draws on demand, sane rate and ETA."""

import io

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
