"""forcetopo.analyze, the library behind ``forcetopo analyze``: the command writes exactly
what the library does."""

import pytest
from test_cli_analyze import _fringe_photo, run_file  # noqa: F401 - run_file is a fixture

from forcetopo.analyze import (
    AnalyzeOptions,
    analyze_file,
    file_kind,
    write_results,
)
from forcetopo.cli import main
from forcetopo.errors import FormatError, InputError
from forcetopo.grids import parse_grid
from forcetopo.photo import PhotoOptions


def test_library_and_command_write_the_same_files(tmp_path, run_file):  # noqa: F811
    photo = tmp_path / "disks.png"
    (tmp_path / "disks_centers.txt").write_text(_fringe_photo(photo))
    centres = str(tmp_path / "{stem}_centers.txt")
    thresholds = parse_grid("0:3:0.05")  # what --thresholds gives
    options = AnalyzeOptions(photo=PhotoOptions(mode="g2-disks", centers=centres))
    analyses = [analyze_file(p, thresholds, options) for p in (run_file, photo)]
    run, pic = analyses
    assert run.kind == "simulation" and [r.snapshot for r in run.records] == [0, 1]
    assert [r.rho for r in run.records] == [0.70, 0.75]
    assert pic.kind == "image" and pic.records[0].n_disks == 3 and pic.disks.f_bar.size == 3
    assert pic.records[0].curve.b0[0] == 3
    lib = tmp_path / "lib"
    written = write_results(lib, analyses, plots=False)
    assert written == [f"{lib}/betti.csv (183 rows, 2 input(s))",
                       f"{lib}/disks.csv (3 disks, 1 photo(s))", f"{lib}/analyze.json"]
    cli = tmp_path / "cli"
    assert main(["analyze", str(run_file), str(photo), "--mode", "g2-disks", "--centers",
                 centres, "--no-plots", "--out", str(cli)]) == 0
    for name in ("betti.csv", "disks.csv", "analyze.json"):
        assert (lib / name).read_bytes() == (cli / name).read_bytes()


def test_file_kind_and_options(tmp_path):
    (tmp_path / "x.txt").write_text("text")
    with pytest.raises(FormatError, match="unsupported file"):
        file_kind(tmp_path / "x.txt")
    with pytest.raises(InputError, match="is a directory"):
        file_kind(tmp_path)
    with pytest.raises(InputError, match="resolution= must be > 0"):
        AnalyzeOptions(resolution=0)
    with pytest.raises(InputError, match="min_hole_area= must be >= 0"):
        AnalyzeOptions(min_hole_area=-1)
    assert AnalyzeOptions().hole_area(10.0) == 5 and AnalyzeOptions().hole_area(20.0) == 20
