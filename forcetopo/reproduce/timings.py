"""How long the committed reproduction runs took, read from their exports: the
``<!-- timings -->`` section of ``docs/reproduction.md``.

Each export records its own times: ``reproduction.json`` (``forcetopo reproduce`` of a budget:
the ensembles' span from the first realization's start to the last one's end, the simulation
and measure seconds summed over realizations, the wall time of the exporting call) and
``convergence.json`` (the convergence study: its wall time). :func:`timings_section` turns them
into one markdown table, so the page's timings are regenerated from the data like its claims
table (``python -m forcetopo.reproduce.claims DIR --fill docs/reproduction.md``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Sequence

from ..errors import InputError

__all__ = ["SECTION_START", "SECTION_END", "export_timings", "timings_section"]

SECTION_START, SECTION_END = "<!-- timings -->", "<!-- /timings -->"

_HEADER = ("| export | realizations | ensembles: wall time | simulation, summed | "
           "measures, summed | machine | exported |\n|---|---|---|---|---|---|---|")


def _minutes(seconds: float) -> str:
    """``4782.1`` -> ``'79.7 min'``; from 2 h on also the hours (``'2.49 h = 149.3 min'``)."""
    if seconds >= 7200:
        return f"{seconds / 3600:.2f} h = {seconds / 60:.1f} min"
    return f"{seconds / 60:.1f} min"


def _core_hours(seconds: float) -> str:
    """``8362.5`` -> ``'8363 s = 2.3 core-hours'``."""
    return f"{seconds:.0f} s = {seconds / 3600:.1f} core-hours"


def _clock(stamp: str) -> str:
    """``'2026-12-24T17:16:12Z'`` -> ``'17:16:12'``."""
    return stamp.split("T", 1)[1].rstrip("Z")


def _machine(machine: dict) -> str:
    return (f"{machine.get('cores', '?')} cores ({machine.get('usable_cores', '?')} usable), "
            f"{machine.get('cpu_model', '?')}, Python {machine.get('python', '?')}")


def export_timings(directory: str | Path) -> list[str]:
    """The table row's cells of one export directory.

    Parameters
    ----------
    directory : str or Path
        An export of ``forcetopo reproduce --data-out`` (holding ``reproduction.json``) or of
        the convergence study (holding ``convergence.json``).

    Returns
    -------
    list of str
        The cells: the directory's name and budget, the realizations, the wall time [min]
        (for a reproduction: the ensembles' span with its UTC clock times, and the wall time
        of the last ``forcetopo reproduce`` call on the directory), the summed simulation and measure seconds, the machine and
        the export's date.

    Raises
    ------
    InputError
        Neither file in ``directory``, or one that is not valid JSON.
    """
    directory = Path(directory)
    for name in ("reproduction.json", "convergence.json"):
        path = directory / name
        if path.exists():
            break
    else:
        raise InputError(f"{str(directory)!r} holds neither reproduction.json nor "
                         "convergence.json; give an export of forcetopo reproduce --data-out")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise InputError(f"{str(path)!r} is not valid JSON ({exc}); export it again") from None
    label = f"`{directory.name}` (`{doc['budget']['name']}` budget)"
    if name == "reproduction.json":
        realizations = sum(len(e.get("used", [])) for e in doc["ensembles"].values())
        count = f"{realizations} in {len(doc['ensembles'])} ensembles"
        wall = (f"{_minutes(doc['ensembles_span_seconds'])} "
                f"({_clock(doc['ensembles_first_start'])}–{_clock(doc['ensembles_last_end'])} "
                f"UTC; the last call's `wall_seconds`: {_minutes(doc['wall_seconds'])})")
        simulation = _core_hours(doc["simulation_seconds"])
        measures = f"{doc['measures_seconds']:.0f} s"
    else:
        realizations = sum(p["realizations"] for p in doc["points"])
        count = f"{realizations} in {len(doc['points'])} ensembles"
        wall = f"{_minutes(doc['wall_seconds'])} (the whole study)"
        simulation = measures = "–"
    return [label, count, wall, simulation, measures, _machine(doc.get("machine", {})),
            doc.get("exported_at", "?").split("T", 1)[0]]


def timings_section(directories: Sequence[str | Path]) -> str:
    """The markdown table of the timings of ``directories`` (one row each, in order).

    Parameters
    ----------
    directories : sequence of str or Path
        Export directories (:func:`export_timings`).

    Returns
    -------
    str
        The table and a line saying where the numbers come from, ending in a newline.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "study"
    >>> d.mkdir()
    >>> _ = (d / "convergence.json").write_text(json.dumps({
    ...     "budget": {"name": "convergence"}, "points": [{"realizations": 3}] * 2,
    ...     "wall_seconds": 600.0, "machine": {"cores": 2}, "exported_at": "2026-01-02T03:04:05Z"}))
    >>> timings_section([d]).splitlines()[2].split(" | ")[1:4]
    ['6 in 2 ensembles', '10.0 min (the whole study)', '–']
    """
    rows = [" | ".join(export_timings(d)) for d in directories]
    return (_HEADER + "\n" + "".join(f"| {r} |\n" for r in rows)
            + "\nFrom each export's `reproduction.json` or `convergence.json`; simulation and\n"
            "measure seconds are summed over the realizations (core-seconds), wall times are "
            "the clock's.\n")
