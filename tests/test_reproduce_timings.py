"""The timings section of docs/reproduction.md, generated from the exports' own JSON."""

import json
from pathlib import Path

import pytest

from forcetopo.errors import InputError
from forcetopo.reproduce import timings as T

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "reproduction"


def _reproduction(directory: Path, **fields) -> Path:
    directory.mkdir()
    doc = {"budget": {"name": "quick"},
           "ensembles": {"systems/a": {"realizations": 3, "used": [0, 1, 2]},
                         "systems/b": {"realizations": 2, "used": [0]}},  # one failed for good
           "ensembles_span_seconds": 5400.0, "ensembles_first_start": "2026-01-01T10:00:00Z",
           "ensembles_last_end": "2026-01-01T11:30:00Z", "wall_seconds": 90.0,
           "simulation_seconds": 7200.0, "measures_seconds": 12.4,
           "machine": {"cores": 4, "usable_cores": 2, "cpu_model": "X", "python": "3.12"},
           "exported_at": "2026-01-01T11:31:00Z"}
    doc.update(fields)
    (directory / "reproduction.json").write_text(json.dumps(doc))
    return directory


def test_row_from_known_times(tmp_path):
    cells = T.export_timings(_reproduction(tmp_path / "run"))
    assert cells == ["`run` (`quick` budget)", "4 in 2 ensembles",
                     "90.0 min (10:00:00–11:30:00 UTC; the last call's `wall_seconds`: 1.5 min)",
                     "7200 s = 2.0 core-hours", "12 s", "4 cores (2 usable), X, Python 3.12",
                     "2026-01-01"]


def test_long_runs_also_in_hours(tmp_path):
    cells = T.export_timings(_reproduction(tmp_path / "run", ensembles_span_seconds=9000.0))
    assert cells[2].startswith("2.50 h = 150.0 min (")


def test_one_row_per_export_in_order(tmp_path):
    a, b = _reproduction(tmp_path / "a"), _reproduction(tmp_path / "b")
    lines = T.timings_section([b, a]).splitlines()
    assert lines[2].startswith("| `b` ") and lines[3].startswith("| `a` ")
    assert all(lines[i].count(" | ") == 6 for i in (0, 2, 3))  # 7 cells a row


def test_not_an_export(tmp_path):
    with pytest.raises(InputError, match="neither reproduction.json nor convergence.json"):
        T.export_timings(tmp_path)
    (tmp_path / "reproduction.json").write_text("{")
    with pytest.raises(InputError, match="not valid JSON"):
        T.export_timings(tmp_path)


@pytest.mark.skipif(not (DATA / "machine" / "reproduction.json").exists(),
                    reason="no committed reproduction")
def test_committed_exports_regenerate_the_section_byte_for_byte():
    """The section between the markers is what the committed JSON gives (the ``--fill`` of
    ``python -m forcetopo.reproduce.claims``: the export, its convergence study and its
    paper-point export next to it)."""
    text = (ROOT / "docs" / "reproduction.md").read_text(encoding="utf-8")
    start = text.index(T.SECTION_START) + len(T.SECTION_START) + 1
    end = text.index(T.SECTION_END)
    exports = [DATA / "machine", DATA / "convergence", DATA / "paper-point"]
    assert text[start:end] == T.timings_section(exports)
