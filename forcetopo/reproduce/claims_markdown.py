"""The claims as markdown: the table, its columns, and the filler that replaces a marked
section of a markdown file (``docs/reproduction.md``'s claims, convergence and additivity
sections)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

from .._atomic import write_text_atomically
from ..errors import InputError
from .claims_context import Claim, finite
from .verdicts import AGREE, DISAGREE, NOT_TESTED, NOT_YET, VERDICTS

__all__ = ["claims_table", "MEASURED_TITLE", "measured_column", "MARK_START", "MARK_END",
           "fill_markdown", "additivity_section"]


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _ours(c: Claim) -> str:
    """The "ours" cell: the number, and the ρ definition's systematic when it has one."""
    if not finite(c.rho_systematic):
        return c.measured
    return f"{c.measured}; ρ definition: ± {c.rho_systematic:.2g}"


def _verdict_cell(c: Claim) -> str:
    """``**agree**``, marked knife-edge, and (for a claim testing a ρ position) whether the
    verdict changes with the ρ definition."""
    text = f"**{c.verdict}**" + (" (knife-edge)" if c.knife_edge else "")
    depends = c.depends_on_rho_definition
    if depends is None:
        return text
    if not depends:
        return text + "; the same with every ρ definition"
    other = ", ".join(f"{label}: {a['verdict']}" for label, a in c.rho_definition.items()
                      if a["verdict"] not in (c.verdict, "not reached"))
    return text + f"; depends on the ρ definition ({other})"


def claims_table(claims: Sequence[Claim], paper: dict[str, str] | None = None,
                 measured: dict[str, str] | None = None) -> str:
    """The claims as a markdown table: claim, figure, ours (with the ρ definition's
    systematic), ensembles, verdict (knife-edge, dependence on the ρ definition), reason,
    and with ``paper`` (claim id -> cell, :func:`forcetopo.reproduce.convergence.paper_column`)
    a column "at the paper's parameters" (extrapolated), with ``measured`` (claim id -> cell,
    :func:`measured_column`) a last column "measured at the paper's N and vc"."""
    extra = [(title, cells) for title, cells in
             (("at the paper's parameters", paper), (MEASURED_TITLE, measured))
             if cells is not None]
    lines = ["| # | the paper | fig. | ours | from | verdict | why |"
             + "".join(f" {title} |" for title, _ in extra),
             "|---|---|---|---|---|---|---|" + "---|" * len(extra)]
    for i, c in enumerate(claims, 1):
        lines.append("| " + " | ".join(_cell(x) for x in (
            str(i), c.statement, c.figure, _ours(c), ", ".join(c.ensembles) or "–",
            _verdict_cell(c), c.reason, *(cells.get(c.id, "not run") for _, cells in extra)))
            + " |")
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    knife = sum(c.knife_edge for c in claims)
    tested = [c for c in claims if c.depends_on_rho_definition is not None]
    depends = sum(bool(c.depends_on_rho_definition) for c in tested)
    lines.append("")
    lines.append(f"{counts[AGREE]} agree, {counts[DISAGREE]} disagree, "
                 f"{counts[NOT_YET]} not yet, {counts[NOT_TESTED]} not tested; "
                 f"{knife} knife-edge; {depends} of the {len(tested)} verdicts on a ρ "
                 "position depend on the ρ definition.")
    return "\n".join(lines) + "\n"


#: Title of the column filled from the paper-point export (:func:`measured_column`).
MEASURED_TITLE = "measured at the paper's N and vc"


def measured_column(point: Sequence[Claim] | None, ids: Sequence[str]) -> dict[str, str]:
    """The column "measured at the paper's N and vc": claim id -> cell.

    ``point`` is the claims evaluated on the ``paper-point`` export (the paper's N = 2000 and
    vc = 2.5e-5 run directly, :func:`~forcetopo.reproduce.claims.evaluate_claims`); a claim
    its systems allow gets its verdict (knife-edge marked) and number, the others (``not
    tested`` there, or no ``point``) "not run".
    """
    cells = dict.fromkeys(ids, "not run")
    for c in point or ():
        if c.id in cells and c.verdict != NOT_TESTED:
            cells[c.id] = (f"**{c.verdict}**" + (" (knife-edge)" if c.knife_edge else "")
                           + f": {_ours(c)}")
    return cells


MARK_START, MARK_END = "<!-- claims -->", "<!-- /claims -->"


def fill_markdown(path: str | Path, table: str, *, start: str = MARK_START,
                  end: str = MARK_END) -> Path:
    """Replace the text between ``<!-- claims -->`` and ``<!-- /claims -->`` (or the markers
    ``start`` and ``end``) in ``path`` (atomically); InputError if the markers are missing."""
    path = Path(path)
    if not path.exists():
        raise InputError(f"{str(path)!r} not found; give the markdown file to fill")
    text = path.read_text(encoding="utf-8")
    first = text.find(start)
    last = text.find(end, first + len(start)) if first >= 0 else -1
    if first < 0 or last < 0:
        raise InputError(f"{str(path)!r} has no '{start}' ... '{end}' section; add "
                         "the two markers where the table should go")
    new = text[:first + len(start)] + "\n" + table + text[last:]
    return write_text_atomically(path, new)


def additivity_section(convergence: Path | None, paper_point: Path | None) -> str:
    """The ``<!-- additivity -->`` section: the additivity test's table (and its files,
    written into the paper-point export), or why there is none."""
    from .additivity import additivity_table, additivity_test, write_additivity

    if convergence is None or paper_point is None:
        missing = " and ".join(n for n, d in (("convergence", convergence),
                                              ("paper-point", paper_point)) if d is None)
        return f"Not run: no {missing} export.\n"
    result = additivity_test(convergence, paper_point)
    write_additivity(result, paper_point)
    return additivity_table(result)
