"""What every claim row reads its data through: :class:`Claim`, :class:`ClaimContext`.

The context holds the ensembles of one reproduction (:func:`forcetopo.figures.sources.load_sources`),
split into the main ones and the v_init ensembles (a system run again at another initial
velocity spread), and the packing-fraction definition the rows are evaluated with: forcetopo's
own (``shift=None``) or one of the alternatives of :mod:`forcetopo.reproduce.rho_definition`.
A row that tests a ρ position reads its ρ values (snapshot grid, ρ_c) through
:meth:`ClaimContext.grid`, :meth:`ClaimContext.index` and :meth:`ClaimContext.rho_c`, so the
same code evaluates it with every definition.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .rho_definition import RHO_SHIFTS, Geometry, geometry_of, shifted_error, shifted_rho
from .verdicts import NOT_TESTED, NOT_YET

__all__ = ["Claim", "ClaimContext", "Missing", "NotTested", "NotReached", "RHO_TOLERANCE",
           "evaluate_one",
           "finite", "pm", "key", "se", "thr_index", "rho_index"]

#: A snapshot counts as "at ρ" if its target is within this of ρ (or within half the local
#: spacing of the grid, when a shifted definition stretches it).
RHO_TOLERANCE = 0.0026


@dataclass
class Claim:
    """One claim of the paper and its check.

    Attributes
    ----------
    id : str
        Short identifier (``"rho_c_mu_range"``).
    figure : str
        Where the paper makes it (``"Fig. 4d"``, ``"text, p. 5"``).
    statement : str
        The paper's statement (quoted or paraphrased).
    measured : str
        Our number with its error bar, as text (``"0.801 +/- 0.004"``).
    value, error : float
        The main number and its (statistical) error (NaN where not applicable).
    ensembles : list of str
        Ensembles it came from (relative to the reproduction root where possible).
    verdict : str
        ``"agree"``, ``"disagree"``, ``"not yet"`` or ``"not tested"``.
    reason : str
        One sentence with the numbers behind the verdict.
    details : dict
        Further numbers (per ensemble or per ρ).
    rho_systematic : float
        The ρ definition's systematic on ``value``: the largest change of ``value`` over the
        alternative definitions (NaN for a claim that tests no ρ position).
    rho_definition : dict
        Per alternative definition (``"½ d_w out"``, ...): ``{"verdict", "value"}``; empty
        for a claim that tests no ρ position.
    knife_edge : bool
        The verdict's decisive number lies on the boundary that would change it
        (:func:`forcetopo.reproduce.verdicts.knife_edge`).
    margin : dict
        The recorded margin nearest its boundary, relative to its tolerance: ``distance``,
        ``tolerance``, ``what`` (empty if the rule recorded none).
    """

    id: str
    figure: str
    statement: str
    measured: str = ""
    value: float = math.nan
    error: float = math.nan
    ensembles: list[str] = field(default_factory=list)
    verdict: str = NOT_YET
    reason: str = ""
    details: dict[str, Any] = field(default_factory=dict)
    rho_systematic: float = math.nan
    rho_definition: dict[str, Any] = field(default_factory=dict)
    knife_edge: bool = False
    margin: dict[str, Any] = field(default_factory=dict)

    @property
    def depends_on_rho_definition(self) -> bool | None:
        """True if an alternative definition that reaches the data gives another verdict;
        None for a claim that tests no ρ position."""
        if not self.rho_definition:
            return None
        return any(a["verdict"] != self.verdict for a in self.rho_definition.values()
                   if a.get("verdict") not in (None, "not reached"))


class Missing(Exception):
    """Data a claim needs is too short or undetermined: ``not yet`` with this reason."""


class NotReached(Missing):
    """A packing fraction the claim reads is outside the snapshots (with this definition)."""


class NotTested(Exception):
    """The export holds no data for the claim (an ensemble, a sweep): ``not tested``."""


def finite(*values: float) -> bool:
    return all(v is not None and math.isfinite(v) for v in values)


def pm(value: float, error: float, digits: int = 3) -> str:
    if not finite(value):
        return "n/a"
    if not finite(error) or error == 0:
        return f"{value:.{digits}f}"
    return f"{value:.{digits}f} ± {error:.{digits}f}"


def se(summary, name: str) -> np.ndarray:
    """Standard error of the ensemble mean: std / sqrt(count)."""
    std = np.asarray(summary.std[name], dtype=np.float64)
    count = np.asarray(summary.count[name], dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return std / np.sqrt(count)


def key(summary, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Mean and s.e. of a quantity; :class:`NotTested` if the summary lacks it."""
    if name not in summary.mean:
        raise NotTested(f"the summaries hold no {name}")
    return np.asarray(summary.mean[name], dtype=np.float64), se(summary, name)


def thr_index(summary, fbar: float) -> int:
    t = np.asarray(summary.thresholds)
    return int(np.argmin(np.abs(t - fbar)))


def rho_index(grid: np.ndarray, rho: float) -> int:
    """Index of the snapshot at ``rho`` in ``grid``; :class:`NotReached` if none is within
    :data:`RHO_TOLERANCE` (or half the local spacing)."""
    grid = np.asarray(grid, dtype=np.float64)
    if grid.size == 0:
        raise Missing("an empty summary")
    p = int(np.argmin(np.abs(grid - rho)))
    spacing = float(np.median(np.diff(grid))) if grid.size > 1 else 0.0
    if abs(grid[p] - rho) > max(RHO_TOLERANCE, 0.51 * spacing):
        raise NotReached(f"no snapshot at rho={rho:g}")
    return p


def _v_init(entry) -> float:
    config = entry.summary.parameters.get("config", {}) or {}
    return float(config.get("v_init", math.nan))


class ClaimContext:
    """The ensembles of a reproduction as the claim rows see them.

    Parameters
    ----------
    sources : FigureSources
    root : Path, optional
        Ensembles are named relative to it.
    shift : float, optional
        Evaluate with each wall's reference line moved out by this many wall diameters
        (:mod:`forcetopo.reproduce.rho_definition`); None: forcetopo's definition.

    The v_init ensembles are the non-sweep ensembles whose ``v_init`` differs from that of
    the main ensembles (forcetopo's default ``v_init``, or the most common one if no
    ensemble has the default); :attr:`sources` holds the others.
    """

    def __init__(self, sources, root: Path | None = None, *, shift: float | None = None,
                 _split=None, _geometry=None):
        from ..figures.sources import FigureSources

        self.all_sources = sources
        self.root = root
        self.shift = shift
        self.margins: list = []
        if _split is None:
            _split = self._split(sources.entries)
        self.main, self.vinit = _split
        self.sources = FigureSources(list(self.main))
        self._geometry = {} if _geometry is None else _geometry

    @staticmethod
    def _split(entries):
        from .. import defaults

        values = [_v_init(e) for e in entries if e.sweep is None]
        base = float(defaults.SIMULATION["v_init"])
        if not any(math.isclose(v, base, rel_tol=1e-9) for v in values if finite(v)):
            finite_values = [v for v in values if finite(v)]
            base = max(set(finite_values), key=finite_values.count) if finite_values else math.nan
        main, other = [], []
        for e in entries:
            v = _v_init(e)
            if e.sweep is None and finite(v, base) and not math.isclose(v, base, rel_tol=1e-9):
                other.append(e)
            else:
                main.append(e)
        return main, other

    def shifted(self, shift: float) -> "ClaimContext":
        """The same ensembles with another ρ definition."""
        return ClaimContext(self.all_sources, self.root, shift=shift,
                            _split=(self.main, self.vinit), _geometry=self._geometry)

    # names and look-ups

    def name(self, entry) -> str:
        if self.root is not None:
            try:
                return Path(entry.path).resolve().relative_to(self.root.resolve()).as_posix()
            except ValueError:
                pass
        return str(entry.path)

    def system(self, preset: str):
        """The main ensemble of a system; :class:`NotTested` if the export has none."""
        entry = self.sources.system(preset)
        if entry is None:
            raise NotTested(f"no {preset} ensemble in this export")
        return entry

    def systems(self, presets) -> list:
        """The main ensembles of those of ``presets`` the export holds."""
        return [e for e in (self.sources.system(p) for p in presets) if e is not None]

    def sizes(self) -> list:
        """poly-kinetic main ensembles at the system's vc, one per N, sorted by N."""
        base = self.sources.system("poly-kinetic")
        if base is None:
            return []
        found = {}
        for e in self.sources.sizes():
            if math.isclose(e.vc, base.vc, rel_tol=1e-9) and e.n not in found:
                found[e.n] = e
        return [found[n] for n in sorted(found)]

    def vinit_pair(self, preset: str):
        """(main, v_init) ensembles of a system, or None if either is missing."""
        main = self.sources.system(preset)
        other = [e for e in self.vinit if e.preset == preset and main is not None
                 and e.n == main.n]
        return (main, other[0]) if main is not None and other else None

    # the ρ definition

    def geometry(self, entry) -> Geometry:
        k = str(entry.path)
        if k not in self._geometry:
            self._geometry[k] = geometry_of(entry)
        return self._geometry[k]

    def to_rho(self, entry, rho):
        """forcetopo's ρ of ``entry`` in the context's definition."""
        if self.shift is None:
            return rho
        return shifted_rho(rho, self.geometry(entry), self.shift)

    def grid(self, entry) -> np.ndarray:
        """The snapshots' ρ targets in the context's definition."""
        return np.asarray(self.to_rho(entry, np.asarray(entry.summary.rho_target,
                                                        dtype=np.float64)), dtype=np.float64)

    def index(self, entry, rho: float) -> int:
        """Index of the snapshot at ``rho`` (context's definition); NotReached if none."""
        return rho_index(self.grid(entry), rho)

    def rho_c(self, entry, which: str) -> tuple[float, float]:
        """ρ_c (``"b0"`` or ``"z"``) and half its 68 % bootstrap interval, in the context's
        definition (NaN error without an interval)."""
        value, lo, hi = entry.rho_c.get(which, (math.nan, math.nan, math.nan))
        err = 0.5 * (hi - lo) if finite(lo, hi) else math.nan
        value, err = float(value), float(err)
        if self.shift is None or not finite(value):
            return value, err
        g = self.geometry(entry)
        return float(shifted_rho(value, g, self.shift)), shifted_error(value, err, g,
                                                                       self.shift)

    def rho_systematic(self, entry, rho: float) -> float:
        """The ρ definition's systematic on a packing fraction ``rho`` of ``entry``: the
        largest change of it over the alternative definitions (NaN if ``rho`` is NaN)."""
        if not finite(rho):
            return math.nan
        g = self.geometry(entry)
        return max(abs(shifted_rho(rho, g, s) - rho) for s in RHO_SHIFTS)


def evaluate_one(ctx: ClaimContext, claim: Claim, evaluate: Callable) -> list:
    """Run one evaluator; a NotTested or Missing becomes the verdict. Returns the margins."""
    ctx.margins = []
    try:
        evaluate(ctx, claim)
    except NotTested as exc:
        claim.verdict = NOT_TESTED
        claim.measured = claim.measured or "n/a"
        claim.reason = f"not tested here ({exc})."
        return []
    except Missing as exc:
        claim.verdict = NOT_YET
        claim.measured = claim.measured or "n/a"
        claim.reason = f"data missing: {exc}."
        claim.details["not_reached"] = isinstance(exc, NotReached)
    return list(ctx.margins)
