"""When to take snapshots: the packing-fraction schedule under prescribed wall motion.

Every wall moves inward by ``vc * dt`` per step, so the inner box after ``s`` steps is
``(Lx0 - 2 u) x (Ly0 - 2 u)`` with ``u = vc * dt * s`` and the packing fraction
``rho(s) = A / ((Lx0 - 2u)(Ly0 - 2u))`` is known in advance; the step at which each target is
reached is computed exactly instead of being searched for during the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from .config import SimulationConfig

__all__ = [
    "Event",
    "disk_area",
    "inner_size",
    "packing_fraction_at",
    "step_reaching",
    "rho_targets",
    "build_events",
]


@dataclass(frozen=True)
class Event:
    """One snapshot to take.

    Attributes
    ----------
    step : int
        Step at which the snapshot is taken.
    kind : str
        ``"rho"`` (a packing-fraction target), ``"every"`` (every-K-steps) or ``"end"`` (end of
        a run of fixed length).
    rho_target : float
        The target packing fraction (NaN unless ``kind == "rho"``).
    window_start : int
        First step of the force-averaging window: the force is averaged over steps
        ``window_start + 1 ... step`` (``step - window_start`` steps).
    """

    step: int
    kind: str
    rho_target: float
    window_start: int

    @property
    def exposure_steps(self) -> int:
        """Number of steps the force of this snapshot is averaged over."""
        return self.step - self.window_start


def disk_area(radii: np.ndarray) -> float:
    """Total area ``sum(pi r**2)`` of the bulk disks [d_ave**2]."""
    return float(np.sum(np.pi * np.asarray(radii, dtype=np.float64) ** 2))


def inner_size(walls: np.ndarray) -> tuple[float, float]:
    """Width and height between the walls' inner tangent lines (centre lines minus 1) [d_ave]."""
    x_left, x_right, y_bottom, y_top = (float(v) for v in walls)
    return x_right - x_left - 1.0, y_top - y_bottom - 1.0


def packing_fraction_at(step: int, *, walls0: np.ndarray, area: float, vc: float, dt: float) -> float:
    """Packing fraction after ``step`` steps of walls starting at ``walls0`` moving in at ``vc``."""
    lx, ly = inner_size(walls0)
    u = vc * dt * step
    return area / ((lx - 2.0 * u) * (ly - 2.0 * u))


def step_reaching(rho: float, *, walls0: np.ndarray, area: float, vc: float, dt: float) -> int:
    """First step at which the packing fraction is at least ``rho`` (0 if it already is).

    Solves ``(Lx - 2u)(Ly - 2u) = A / rho`` for the smaller root
    ``u = ((Lx + Ly) - sqrt((Lx - Ly)**2 + 4 A / rho)) / 4`` and rounds ``u / (vc dt)`` up.
    """
    lx, ly = inner_size(walls0)
    if area / (lx * ly) >= rho:
        return 0
    if vc <= 0.0:
        raise InputError("vc=0: fixed walls never reach a packing-fraction target; give --steps")
    u = ((lx + ly) - math.sqrt((lx - ly) ** 2 + 4.0 * area / rho)) / 4.0
    step = max(0, math.ceil(u / (vc * dt)))
    kw = dict(walls0=walls0, area=area, vc=vc, dt=dt)
    while step > 0 and packing_fraction_at(step - 1, **kw) >= rho:
        step -= 1
    while packing_fraction_at(step, **kw) < rho:
        step += 1
    return step


def rho_targets(config: SimulationConfig) -> np.ndarray:
    """Targets ``rho_min, rho_min + rho_step, ..., rho_max`` (inclusive, rounded to 1e-9)."""
    count = int(math.floor((config.rho_max - config.rho_min) / config.rho_step + 1e-9)) + 1
    return np.round(config.rho_min + config.rho_step * np.arange(count), 9)


def build_events(
    config: SimulationConfig, *, walls0: np.ndarray | None, area: float, moving: bool
) -> list[Event]:
    """Every snapshot of a run, in order, with its force-averaging window.

    Parameters
    ----------
    config : SimulationConfig
        Uses ``rho_min/rho_max/rho_step``, ``every_steps``, ``steps``, ``exposure``, ``vc``, ``dt``.
    walls0 : (4,) ndarray or None
        Wall centre lines at step 0 (None for an open box).
    area : float
        Total disk area [d_ave**2].
    moving : bool
        Whether the walls move (walls present and ``vc > 0``): only then do packing-fraction
        targets apply.

    Returns
    -------
    list of Event
        Sorted by step. Packing-fraction targets already reached at step 0 are skipped. The run
        ends at ``config.steps`` if given (with an ``"end"`` snapshot there unless another
        falls on it), else at the last packing-fraction target. A packing-fraction window never
        reaches back before the previous packing-fraction snapshot; an every-K or end window
        never before the previous snapshot of any kind, and one that falls inside a
        packing-fraction window shares that window's start (one accumulator serves both), so
        extra snapshots never shorten the exposure of the packing-fraction ones.

    Raises
    ------
    InputError
        If the run has no end: no packing-fraction target applies and ``steps`` is 0.
    """
    by_step: dict[int, tuple[str, float]] = {}
    if moving:
        assert walls0 is not None
        for rho in rho_targets(config):
            step = step_reaching(float(rho), walls0=walls0, area=area, vc=config.vc, dt=config.dt)
            if step > 0 and step not in by_step:
                by_step[step] = ("rho", float(rho))
    if config.steps > 0:
        end = config.steps
    elif moving:
        if not by_step:
            raise InputError(
                f"every packing-fraction target (up to rho_max={config.rho_max}) is already "
                "reached at the start; raise --rho-max or give --steps"
            )
        end = max(by_step)
    else:
        why = "an open box (--walls none)" if walls0 is None else "fixed walls (vc=0)"
        raise InputError(f"{why} has no packing-fraction targets; give the run length with --steps K")
    by_step = {s: v for s, v in by_step.items() if s <= end}
    if config.every_steps > 0:
        for step in range(config.every_steps, end + 1, config.every_steps):
            by_step.setdefault(step, ("every", math.nan))
    by_step.setdefault(end, ("end", math.nan))
    steps = sorted(by_step)
    # packing-fraction windows first: cut only by the previous packing-fraction snapshot
    rho_windows = []
    previous = 0
    for step in steps:
        if by_step[step][0] == "rho":
            rho_windows.append((max(previous, step - config.exposure), step))
            previous = step
    events = []
    previous = 0
    for step in steps:
        kind, rho = by_step[step]
        if kind == "rho":
            start = next(ws for ws, stop in rho_windows if stop == step)
        else:
            start = max(previous, step - config.exposure)
            # inside a packing-fraction window: share its start (the accumulator is not reset)
            start = next((ws for ws, stop in rho_windows if ws < step < stop), start)
        events.append(Event(step=step, kind=kind, rho_target=rho, window_start=start))
        previous = step
    return events
