"""What ``forcetopo reproduce`` runs at each budget: the ensembles behind the paper's figures.

The paper (Kondic et al., EPL 97, 54001, 2012) uses four systems (rp = 0.2 or 0 with kinetic or
static friction), a sweep of the friction coefficient mu = 0, 0.1, 0.2, 0.4 (static friction,
rp = 0.2) and of the polydispersity rp = 0.1, 0.3, 0.4 (static friction, mu = 0.5) for the
rho_c study, and a check that B0/N does not depend on N. A budget fixes N, the realizations
and the wall speed vc of each; everything else is the preset's (``docs/model.md``).

Layout under the output directory::

    systems/poly-kinetic/  systems/poly-static/  systems/mono-static/  systems/mono-kinetic/
    mu/mu=0.0/ ... mu/mu=0.4/        (a sweep; mu = 0.5 is systems/poly-static)
    rp/rp=0.1/ ... rp/rp=0.4/        (a sweep; rp = 0.2 is systems/poly-static)
    size/n=N2/                       (poly-kinetic at a second size; N1 is systems/poly-kinetic)
    vinit/<preset>/                  (each system again at a second initial velocity spread)

A budget may run fewer systems and leave out the sweeps, the size check or the v_init test
(``paper-point``: the paper's N and vc for two systems, set against the convergence study).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..ensemble.heartbeat import COST_N1000, expected_seconds  # noqa: F401 (COST_N1000: public)
from ..errors import InputError

__all__ = ["Budget", "BUDGETS", "PlannedEnsemble", "SYSTEMS", "MU_VALUES", "RP_VALUES",
           "VINIT_SECOND",
           "plan_ensembles", "budget_by_name", "expected_core_seconds", "budget_lines"]

#: The four systems of the paper's figures 2-6, as ``forcetopo simulate`` presets.
SYSTEMS = ("poly-kinetic", "poly-static", "mono-static", "mono-kinetic")

#: Friction coefficients of the rho_c study besides the default 0.5 (static friction, rp 0.2).
MU_VALUES = (0.0, 0.1, 0.2, 0.4)

#: Polydispersities of the rho_c study besides the default 0.2 (static friction, mu 0.5).
RP_VALUES = (0.1, 0.3, 0.4)

#: The second initial velocity spread of the v_init test [d_ave / tau_c]: ten times the
#: default (1e-3, ``docs/model.md``). The paper states no initial velocities; its results are
#: to be independent of them.
VINIT_SECOND = 1e-2


@dataclass(frozen=True)
class Budget:
    """Sizes of one reproduction.

    Attributes
    ----------
    name : str
    n : int
        Disks in the four systems and the sweeps.
    vc : float
        Wall speed [d_ave / tau_c] (the paper: 2.5e-5).
    realizations : int
        Realizations of each of the four systems.
    sweep_realizations : int
        Realizations of each mu and rp value.
    size_n : int
        The second system size of the N check (poly-kinetic).
    size_realizations : int
        Realizations at ``size_n`` (0: no size check).
    description : str
        What the budget is for, one line.
    systems : tuple of str
        The systems run (a subset of :data:`SYSTEMS`).
    sweeps : bool
        Whether the mu and rp sweeps of the rho_c study run.
    vinit_realizations : int
        Realizations of each system at ``v_init =`` :data:`VINIT_SECOND` (0: no v_init test).
    """

    name: str
    n: int
    vc: float
    realizations: int
    sweep_realizations: int
    size_n: int
    size_realizations: int
    description: str
    systems: tuple = SYSTEMS
    sweeps: bool = True
    vinit_realizations: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


#: The budgets. ``machine`` is sized for this project's 2-core machine: about 46 min of wall
#: time when the machine is quiet (N=1000 at vc=1e-4 costs ~40 s per realization per core,
#: N=2000 ~100 s; docs/reproduction.md has the measured figure), so it fits 90 min with room
#: for a shared, noisy machine.
BUDGETS: dict[str, Budget] = {
    "quick": Budget("quick", n=150, vc=4e-4, realizations=2, sweep_realizations=2,
                    size_n=300, size_realizations=2,
                    description="a smoke run of every step, minutes on 2 cores; "
                    "the numbers are not meant to be physics"),
    "machine": Budget("machine", n=1000, vc=1e-4, realizations=12, sweep_realizations=10,
                      size_n=2000, size_realizations=6, vinit_realizations=6,
                      description="what a 2-core machine finishes in at most 90 min"),
    "paper": Budget("paper", n=2000, vc=2.5e-5, realizations=20, sweep_realizations=20,
                    size_n=40000, size_realizations=20,
                    description="the paper's sizes (N = 2000 and 40,000, 20 realizations, "
                    "vc = 2.5e-5); for a cluster (--scheduler)", vinit_realizations=10),
    "paper-point": Budget("paper-point", n=2000, vc=2.5e-5, realizations=10,
                          sweep_realizations=0, size_n=2000, size_realizations=0,
                          systems=("poly-kinetic", "poly-static"), sweeps=False,
                          description="the paper's N and vc run directly for two systems, "
                          "against the convergence study's extrapolation"),
}


def budget_by_name(name: str) -> Budget:
    """The budget called ``name``; an InputError naming the choices otherwise."""
    try:
        return BUDGETS[name]
    except KeyError:
        raise InputError(f"unknown budget {name!r}; choose one of "
                         f"{', '.join(BUDGETS)}") from None


@dataclass(frozen=True)
class PlannedEnsemble:
    """One ensemble (or sweep) of a reproduction.

    Attributes
    ----------
    role : str
        ``"system"``, ``"mu"``, ``"rp"``, ``"size"`` or ``"vinit"``.
    out : Path
        Its directory (a sweep directory for ``mu`` and ``rp``).
    preset : str
    overrides : dict
        Config fields set on top of the preset (``n``, ``vc``, and the size check's ``n``).
    realizations : int
    sweep_key : str or None
    sweep_values : tuple
    """

    role: str
    out: Path
    preset: str
    overrides: dict = field(default_factory=dict)
    realizations: int = 1
    sweep_key: str | None = None
    sweep_values: tuple = ()

    def configs(self) -> tuple:
        """The SimulationConfig of the ensemble, or one per swept value."""
        from ..simulate.config import build_config

        if self.sweep_key is None:
            return (build_config(preset=self.preset, overrides=dict(self.overrides)),)
        return tuple(build_config(preset=self.preset,
                                  overrides={**self.overrides, self.sweep_key: v})
                     for v in self.sweep_values)


def plan_ensembles(budget: Budget, out: str | Path) -> list[PlannedEnsemble]:
    """Every ensemble of a reproduction at ``budget`` under ``out``, in the order of the paper."""
    out = Path(out)
    base = {"n": budget.n, "vc": budget.vc}
    plan = [PlannedEnsemble("system", out / "systems" / name, name, dict(base),
                            budget.realizations) for name in budget.systems]
    if budget.sweeps:
        plan.append(PlannedEnsemble("mu", out / "mu", "poly-static", dict(base),
                                    budget.sweep_realizations, "mu", MU_VALUES))
        plan.append(PlannedEnsemble("rp", out / "rp", "poly-static", dict(base),
                                    budget.sweep_realizations, "rp", RP_VALUES))
    if budget.size_realizations:
        plan.append(PlannedEnsemble("size", out / "size" / f"n={budget.size_n}",
                                    "poly-kinetic", {"n": budget.size_n, "vc": budget.vc},
                                    budget.size_realizations))
    if budget.vinit_realizations:
        plan.extend(PlannedEnsemble("vinit", out / "vinit" / name, name,
                                    {**base, "v_init": VINIT_SECOND},
                                    budget.vinit_realizations) for name in budget.systems)
    return plan


#: Cost model of one realization (simulation + measures) [core seconds]: the one of
#: :func:`forcetopo.ensemble.heartbeat.expected_seconds` (times STATIC_FACTOR for static
#: friction), calibrated on one realization of each of the four systems run end to end on
#: an otherwise idle core (``benchmarks/cost_model.py``): at the paper's N = 2000 and
#: vc = 2.5e-5 the static systems took 253 and 290 s of CPU, the kinetic ones 270 and 270 s,
#: and at N = 1000, vc = 1e-4 28-29 s either way, so the friction law changes the cost by
#: less than the runs scatter. The exponent 1.5: N disks over a compression distance
#: proportional to the box side sqrt(N) at a fixed wall speed; above N = 2000 a
#: particle-step costs more, and the measures grow faster than N
#: (``benchmarks/paper_size.py``: N = 40,000 against N = 2000 in the same run).
STATIC_FACTOR = 1.0


def _realization_seconds(n: int, vc: float, static: bool) -> float:
    return expected_seconds({"n": n, "vc": vc}) * (STATIC_FACTOR if static else 1.0)


def expected_core_seconds(budget: Budget) -> float:
    """Rough total cost of a budget's realizations [core seconds] (see :data:`COST_N1000`).

    Divide by the number of workers for the wall time of a pool that stays busy.
    """
    total = 0.0
    for p in plan_ensembles(budget, Path(".")):
        static = p.preset.endswith("-static")
        count = len(p.sweep_values) if p.sweep_key else 1
        total += count * p.realizations * _realization_seconds(
            int(p.overrides.get("n", budget.n)), float(p.overrides.get("vc", budget.vc)), static)
    return total


def budget_lines(budget: Budget, workers: int) -> list[str]:
    """What a budget runs, in a few lines (for ``forcetopo reproduce``'s start message)."""
    plan = plan_ensembles(budget, Path("."))
    count = sum((len(p.sweep_values) if p.sweep_key else 1) * p.realizations for p in plan)
    ensembles = sum(len(p.sweep_values) if p.sweep_key else 1 for p in plan)
    core = expected_core_seconds(budget)
    wall = core / max(1, workers)
    parts = [f"{len(budget.systems)} system{'s' if len(budget.systems) != 1 else ''}"]
    counts = [f"{budget.realizations} per system"]
    if budget.sweeps:
        parts += [f"mu = {', '.join(f'{v:g}' for v in MU_VALUES)}",
                  f"rp = {', '.join(f'{v:g}' for v in RP_VALUES)}"]
        counts.append(f"{budget.sweep_realizations} per mu/rp value")
    if budget.size_realizations:
        parts.append(f"N = {budget.size_n}")
        counts.append(f"{budget.size_realizations} at N = {budget.size_n}")
    if budget.vinit_realizations:
        parts.append(f"v_init = {VINIT_SECOND:g}")
        counts.append(f"{budget.vinit_realizations} per system at v_init = {VINIT_SECOND:g}")
    size = f" (size check N = {budget.size_n})" if budget.size_realizations else ""
    return [
        f"budget {budget.name}: {budget.description}",
        f"  N = {budget.n}{size}, vc = {budget.vc:g} d_ave/tau_c, realizations: "
        + ", ".join(counts),
        f"  {ensembles} ensembles ({count} realizations): " + ", ".join(parts),
        f"  expected: about {_duration(core)} of simulation, {_duration(wall)} wall time on "
        f"{workers} worker{'s' if workers != 1 else ''} (a rough model of idle "
        "cores: a shared machine takes longer; finished realizations are skipped)",
    ]


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"
