"""How well a solved photo fits, in numbers and warnings a user can judge it by
(``forcetopo solve``'s summary and ``solve.json``; ``docs/solve.md``, "Outputs").

:func:`fit_report` reads a :class:`~forcetopo.photo.solve.packing_fit.ForceSolution`: the distribution of
the per-disk ``R²`` (median, quartiles, 10th and 90th percentiles, how many disks below
:data:`POOR_FIT_R2`), the disks flagged by flag, and one warning per problem:

- a poor fit: the median ``R²`` below :data:`POOR_FIT_R2` (the model explains less than half
  of the intensity variance of a typical disk);
- flagged disks (``z0``, ``z1``, ``failed``, ``nonconverged``): their forces are not fitted
  or not determined by the photo;
- too few disks: fewer than :data:`MIN_LOADED_DISKS` disks with two or more contacts (the
  disks whose forces the fit determines), too few for the ``R²`` distribution or a force
  distribution to say much;
- disks without fringe signal (flag ``nofringe``, ``ForceSolution.no_signal``): fitted as
  unloaded. Their ``R²`` is that of their background alone, a number about the texture of
  the material, not about the fit; it stays in the distribution over all disks (``r2``)
  and is left out of the one over the disks with signal (``r2_signal``), both reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

__all__ = ["POOR_FIT_R2", "MIN_LOADED_DISKS", "FIT_FLAGS", "SolveWarning", "FitReport",
           "fit_report"]

#: A median per-disk ``R²`` below this is a poor fit (warned), and disks below it are
#: counted [1].
POOR_FIT_R2 = 0.5

#: Fewer disks than this with two or more contacts are too few to judge a solve by (warned):
#: with 9 or fewer, each quartile of ``R²`` is two disks or fewer and one disk is over 10 %
#: of ``F/<F>``'s distribution.
MIN_LOADED_DISKS = 10

#: The per-disk flags counted (``disks.csv``'s ``flags``; ``stopped``: not fitted because the
#: solve was interrupted).
FIT_FLAGS = ("z0", "z1", "failed", "nonconverged", "stopped", "nofringe")

#: What a flag means, in the warning on flagged disks.
_FLAG_MEANINGS = {"z0": "no contact", "z1": "one contact, its force undetermined",
                  "failed": "fit failed", "nonconverged": "fit not converged",
                  "stopped": "not fitted",
                  "nofringe": "no fringe signal, fitted unloaded"}


class SolveWarning(UserWarning):
    """A solved photo that a user should not take at face value: a poor fit, flagged disks,
    too few disks (:func:`fit_report`)."""


@dataclass(frozen=True)
class FitReport:
    """The quality of a solved photo.

    Attributes
    ----------
    n_disks : int
        Disks of the photo.
    n_fitted : int
        Disks with a finite ``R²`` (the distribution is over these).
    n_loaded : int
        Disks with two or more contacts.
    r2 : dict of str to float
        ``median``, ``q25``, ``q75``, ``p10``, ``p90`` of the per-disk ``R²`` [1] (NaN when
        no disk has one).
    n_below : int
        Disks with ``R² <`` :data:`POOR_FIT_R2`.
    flags : dict of str to int
        Disks carrying each flag of :data:`FIT_FLAGS` (a disk may carry two).
    n_flagged : int
        Disks with any flag.
    warnings : tuple of str
        One sentence per problem (empty: none found).
    n_no_signal : int
        Disks without fringe signal (flag ``nofringe``), fitted as unloaded.
    r2_signal : dict of str to float
        As ``r2``, over the fitted disks with fringe signal (the same as ``r2`` when
        ``n_no_signal`` is 0).
    n_signal : int
        Disks in ``r2_signal``.
    """

    n_disks: int
    n_fitted: int
    n_loaded: int
    r2: dict
    n_below: int
    flags: dict
    n_flagged: int
    warnings: tuple = field(default_factory=tuple)
    n_no_signal: int = 0
    r2_signal: dict = field(default_factory=dict)
    n_signal: int = 0

    def as_dict(self) -> dict:
        """The report as ``solve.json`` records it (key ``fit``; NaN as ``None``)."""
        def num(v):
            return float(v) if math.isfinite(v) else None
        return {"n_disks": self.n_disks, "n_fitted": self.n_fitted,
                "n_loaded": self.n_loaded,
                "r2": {k: num(v) for k, v in self.r2.items()},
                "r2_below": {"threshold": POOR_FIT_R2, "count": self.n_below},
                "flags": dict(self.flags), "n_flagged": self.n_flagged,
                "n_no_signal": self.n_no_signal, "n_signal": self.n_signal,
                "r2_signal": {k: num(v) for k, v in self.r2_signal.items()},
                "warnings": list(self.warnings)}

    def summary_line(self) -> str:
        """The ``R²`` distribution in one line, as ``forcetopo solve`` prints it."""
        r = self.r2
        if not self.n_fitted:
            return "R^2: no disk fitted"

        def f(v):
            return f"{v:.3f}"
        line = (f"R^2 median {f(r['median'])}, quartiles [{f(r['q25'])}, {f(r['q75'])}], "
                f"10th-90th percentiles [{f(r['p10'])}, {f(r['p90'])}] over {self.n_fitted} "
                f"disks, {self.n_below} below {POOR_FIT_R2:g}")
        if self.n_no_signal:
            s = self.r2_signal
            line += (f"; over the {self.n_signal} disks with fringe signal: median "
                     f"{f(s['median'])}, quartiles [{f(s['q25'])}, {f(s['q75'])}] "
                     f"({self.n_no_signal} without, fitted unloaded)")
        return line


def _split_flags(flags) -> list[list[str]]:
    return [[p for p in str(f).split(";") if p] for f in flags]


def fit_report(solution) -> FitReport:
    """The ``R²`` distribution, the flags and the warnings of a solved photo.

    Parameters
    ----------
    solution : ForceSolution
        Of :func:`forcetopo.photo.solve.packing_fit.solve_packing` (its ``r2``, ``z`` and ``flags``).

    Returns
    -------
    FitReport

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> s = SimpleNamespace(r2=np.array([0.2, 0.3, 0.4]), z=np.array([3, 3, 1]),
    ...                     flags=["", "", "z1"])
    >>> r = fit_report(s)
    >>> r.r2["median"], r.flags["z1"], len(r.warnings)
    (0.3, 1, 3)
    """
    r2 = np.asarray(solution.r2, dtype=float).ravel()
    z = np.asarray(solution.z).ravel()
    per_disk = _split_flags(solution.flags)
    n = int(r2.size)
    finite = r2[np.isfinite(r2)]
    dist = _distribution(finite)
    counts = {name: sum(name in fl for fl in per_disk) for name in FIT_FLAGS}
    no_signal = np.array(["nofringe" in fl for fl in per_disk], dtype=bool)
    with_signal = r2[np.isfinite(r2) & ~no_signal] if n else finite
    signal_dist = _distribution(with_signal)
    # the judgement of the fit is on the disks whose fringes there are to fit
    judged, judged_dist = (with_signal, signal_dist) if no_signal.any() else (finite, dist)
    n_below = int(np.sum(finite < POOR_FIT_R2))
    n_below_judged = int(np.sum(judged < POOR_FIT_R2))
    n_flagged = sum(bool(fl) for fl in per_disk)
    n_loaded = int(np.sum(z >= 2))
    messages = []
    if judged.size and judged_dist["median"] < POOR_FIT_R2:
        which = " of the disks with fringe signal" if no_signal.any() else ""
        messages.append(
            f"poor fit: median R^2{which} {judged_dist['median']:.2f} < {POOR_FIT_R2:g} "
            f"({n_below_judged} of {judged.size} disks below {POOR_FIT_R2:g}); the fitted "
            "fringes do not match the photo: check fsigma=, m_per_px=, field=, blur=, "
            "fit_gain= and the contacts, and look at residual.png")
    elif not finite.size and n:
        messages.append("no disk was fitted (no R^2): nothing to judge the forces by")
    if no_signal.any():
        messages.append(
            f"{int(no_signal.sum())} of {n} disks show no fringe signal (flag nofringe): "
            "fitted unloaded, their contacts at zero force; their R^2 (of the background "
            f"alone) is left out of the median over the disks with signal, "
            f"{signal_dist['median']:.2f} over {with_signal.size} (all disks: "
            f"{dist['median']:.2f}); to fit them freely, turn the rule off "
            "(SolveOptions.fringe_signal, --no-fringe-signal)")
    warned = [name for name in FIT_FLAGS if name not in ("stopped", "nofringe")
              and counts[name]]
    if warned:
        flagged = sum(any(f in warned for f in fl) for fl in per_disk)
        parts = ", ".join(f"{name} {counts[name]} ({_FLAG_MEANINGS[name]})" for name in warned)
        messages.append(f"{flagged} of {n} disks flagged: {parts}; their forces are not "
                        "determined by the photo (disks.csv, column flags)")
    if n_loaded < MIN_LOADED_DISKS:
        messages.append(f"only {n_loaded} of {n} disks have 2 or more contacts (fewer than "
                        f"{MIN_LOADED_DISKS}): too few to judge the fit or the force "
                        "distribution by; check the disks and the contacts")
    return FitReport(n_disks=n, n_fitted=int(finite.size), n_loaded=n_loaded, r2=dist,
                     n_below=n_below, flags=counts, n_flagged=int(n_flagged),
                     warnings=tuple(messages), n_no_signal=int(no_signal.sum()),
                     r2_signal=signal_dist, n_signal=int(with_signal.size))


def _distribution(values: np.ndarray) -> dict:
    """``median``, ``q25``, ``q75``, ``p10``, ``p90`` of ``values`` (NaN when empty)."""
    if values.size:
        q = np.percentile(values, [50, 25, 75, 10, 90])
        return {k: float(v) for k, v in zip(("median", "q25", "q75", "p10", "p90"), q)}
    return dict.fromkeys(("median", "q25", "q75", "p10", "p90"), math.nan)
