"""The snapshot schedule: exact steps at which prescribed walls reach each packing fraction."""

import math

import numpy as np
import pytest

from forcetopo.errors import InputError
from forcetopo.simulate.config import SimulationConfig
from forcetopo.simulate.schedule import (
    build_events,
    packing_fraction_at,
    rho_targets,
    step_reaching,
)


def test_default_targets():
    t = rho_targets(SimulationConfig())
    assert len(t) == 57 and t[0] == 0.62 and t[-1] == 0.90
    assert np.allclose(np.diff(t), 0.005)


@pytest.mark.parametrize("seed", range(5))
def test_step_reaching_is_the_first_step_at_or_above_target(seed):
    rng = np.random.default_rng(seed)
    lx, ly = rng.uniform(10, 60, size=2)
    walls0 = np.array([-0.5, lx + 0.5, 2.0, 2.0 + ly + 1.0])
    area = 0.6 * lx * ly
    vc, dt = rng.uniform(1e-5, 1e-3), 0.02
    kw = dict(walls0=walls0, area=area, vc=vc, dt=dt)
    for rho in (0.62, 0.7385, 0.9):
        s = step_reaching(rho, **kw)
        assert packing_fraction_at(s, **kw) >= rho > packing_fraction_at(s - 1, **kw)
    assert step_reaching(0.55, **kw) == 0


def test_square_box_closed_form():
    # square box of side L: rho(s) = A / (L - 2 vc dt s)**2, so s = (L - sqrt(A/rho)) / (2 vc dt)
    L, area, vc, dt = 40.0, 0.6 * 1600.0, 2.5e-5, 0.02
    walls0 = np.array([-0.5, L + 0.5, -0.5, L + 0.5])
    exact = (L - math.sqrt(area / 0.9)) / (2 * vc * dt)
    assert step_reaching(0.9, walls0=walls0, area=area, vc=vc, dt=dt) == math.ceil(exact)


def test_events_windows_and_merging():
    cfg = SimulationConfig(vc=1e-3, rho_max=0.64, exposure=450, every_steps=1000)
    walls0 = np.array([-0.5, 30.5, -0.5, 30.5])
    events = build_events(cfg, walls0=walls0, area=0.6 * 900, moving=True)
    steps = [e.step for e in events]
    assert steps == sorted(set(steps))
    rho_events = [e for e in events if e.kind == "rho"]
    assert [e.rho_target for e in rho_events] == [0.62, 0.625, 0.63, 0.635, 0.64]
    assert events[-1].kind == "rho" and events[-1].rho_target == 0.64
    every = [e.step for e in events if e.kind == "every"]
    assert all(s % 1000 == 0 for s in every) and every
    # windows of packing-fraction snapshots are cut only by the previous such snapshot
    previous = 0
    for e in rho_events:
        assert e.window_start == max(previous, e.step - 450)
        previous = e.step
    for i, e in enumerate(events):
        assert 0 < e.exposure_steps <= 450
        if e.kind != "rho":
            inside = [r for r in rho_events if r.window_start < e.step < r.step]
            if inside:  # shares the packing-fraction window's accumulator
                assert e.window_start == inside[0].window_start
            else:
                prev = events[i - 1].step if i else 0
                assert e.window_start == max(prev, e.step - 450)


def test_frequent_extra_snapshots_do_not_shorten_rho_exposures():
    cfg = SimulationConfig(vc=1e-4, rho_max=0.63, exposure=450, every_steps=100)
    walls0 = np.array([-0.5, 30.5, -0.5, 30.5])
    events = build_events(cfg, walls0=walls0, area=0.6 * 900, moving=True)
    rho_events = [e for e in events if e.kind == "rho"]
    assert [e.exposure_steps for e in rho_events] == [450, 450, 450]
    # consecutive windows either share a start or do not overlap: one accumulator suffices
    for a, b in zip(events, events[1:]):
        assert b.window_start == a.window_start or b.window_start >= a.step


def test_fixed_length_runs_end_with_a_snapshot():
    cfg = SimulationConfig(steps=1234, exposure=100)
    events = build_events(cfg, walls0=None, area=10.0, moving=False)
    assert [(e.step, e.kind, e.window_start) for e in events] == [(1234, "end", 1134)]
    # with moving walls, steps cuts the schedule short
    cfg = SimulationConfig(vc=1e-3, steps=3000)
    walls0 = np.array([-0.5, 30.5, -0.5, 30.5])
    events = build_events(cfg, walls0=walls0, area=0.6 * 900, moving=True)
    assert events[-1].step == 3000 and all(e.step <= 3000 for e in events)


def test_runs_without_an_end_are_refused():
    with pytest.raises(InputError, match=r"open box .* give the run length with --steps"):
        build_events(SimulationConfig(), walls0=None, area=1.0, moving=False)
    walls0 = np.array([-0.5, 10.5, -0.5, 10.5])
    with pytest.raises(InputError, match=r"fixed walls \(vc=0\) .*--steps"):
        build_events(SimulationConfig(vc=0.0), walls0=walls0, area=60.0, moving=False)
    with pytest.raises(InputError, match=r"already reached at the start; raise --rho-max"):
        build_events(SimulationConfig(), walls0=walls0, area=95.0, moving=True)
