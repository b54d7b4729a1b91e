"""The budgets' expected cost (forcetopo.reproduce.plan.expected_core_seconds, budget_lines)
and the one cost model of a realization against the measured N = 40,000 numbers."""

import pytest

from forcetopo.ensemble import heartbeat
from forcetopo.ensemble.heartbeat import expected_seconds
from forcetopo.reproduce.plan import BUDGETS, Budget, budget_lines, expected_core_seconds

#: Measured by ``benchmarks/paper_size.py`` (docs/benchmarks.md, "The paper's size"): a full
#: compression 0.60 -> 0.90 at vc = 2.5e-5 costs 120.8x at N = 40,000 what it costs at
#: N = 2000 in the same run, the measures of a dense snapshot 223x; the model is to match
#: them within 10 %.
COMPRESSION_RATIO_40000 = 120.8
MEASURES_RATIO_40000 = 223.0
TOLERANCE = 0.10

#: CPU seconds of one realization of each system (poly-static, poly-kinetic, mono-static,
#: mono-kinetic) run end to end by ``benchmarks/cost_model.py`` (docs/benchmarks.md, "The
#: ensembles' cost model"): at the paper's N = 2000, vc = 2.5e-5 and at N = 1000, vc = 1e-4.
#: The model is to match their median within 15 % at both points.
MEASURED_PAPER_POINT = (289.6, 269.6, 252.9, 269.9)
MEASURED_N1000 = (27.9, 28.5, 29.2, 28.7)
MEASURED_TOLERANCE = 0.15


def _parts(n, vc):
    """(simulation, measures) of the model [s]: the measures do not depend on vc."""
    a, b = expected_seconds({"n": n, "vc": vc}), expected_seconds({"n": n, "vc": vc / 2})
    simulation = b - a
    return simulation, a - simulation


def test_expected_core_seconds_by_hand():
    one = Budget("one", n=1000, vc=1e-4, realizations=1, sweep_realizations=1, size_n=1000,
                 size_realizations=1, description="")
    # 4 systems + 4 mu + 3 rp + 1 size = 12 realizations of COST_N1000 of simulation and
    # MEASURES_N1000 of measures
    cost, measures = heartbeat.COST_N1000, heartbeat.MEASURES_N1000
    assert expected_core_seconds(one) == pytest.approx(12 * (cost + measures))
    slow = Budget("slow", n=4000, vc=2.5e-5, realizations=1, sweep_realizations=0,
                  size_n=4000, size_realizations=0, description="")
    # 4 realizations, each (4000/1000)**1.5 = 8 times as many disk-steps, 4 times slower
    # walls, a particle-step 2**0.1 dearer than at N = 2000; measures * 2**1.3 * 2**1.8
    one_slow = cost * 8 * 4 * 2 ** 0.1 + measures * 2 ** 1.3 * 2 ** 1.8
    assert expected_core_seconds(slow) == pytest.approx(4 * one_slow)


def test_the_model_matches_the_measured_paper_size_within_its_tolerance():
    sim_2000, meas_2000 = _parts(2000, 2.5e-5)
    sim_40000, meas_40000 = _parts(40000, 2.5e-5)
    assert sim_40000 / sim_2000 == pytest.approx(COMPRESSION_RATIO_40000, rel=TOLERANCE)
    assert meas_40000 / meas_2000 == pytest.approx(MEASURES_RATIO_40000, rel=TOLERANCE)
    # below N = 2000 the model is the one calibrated on the machine budget's run
    assert _parts(1000, 1e-4) == pytest.approx((heartbeat.COST_N1000, heartbeat.MEASURES_N1000))


def test_the_model_matches_the_realizations_run_end_to_end():
    import statistics

    for (n, vc), measured in (((2000, 2.5e-5), MEASURED_PAPER_POINT),
                              ((1000, 1e-4), MEASURED_N1000)):
        model = expected_seconds({"n": n, "vc": vc})
        assert model == pytest.approx(statistics.median(measured), rel=MEASURED_TOLERANCE), n


def test_budget_lines_state_the_sizes_and_time():
    lines = budget_lines(BUDGETS["machine"], 2)
    text = "\n".join(lines)
    assert lines[0].startswith("budget machine:")
    assert "N = 1000" in text and "vc = 0.0001" in text and "16 ensembles (148 realizations)" in text
    minutes = expected_core_seconds(BUDGETS["machine"]) / 2 / 60
    assert f"{minutes:.0f} min wall time on 2 workers" in text


def test_paper_point_runs_two_systems_at_the_papers_n_and_vc():
    from forcetopo.reproduce.plan import plan_ensembles

    plan = plan_ensembles(BUDGETS["paper-point"], "out")
    assert [(p.role, p.out.as_posix()) for p in plan] == [
        ("system", "out/systems/poly-kinetic"), ("system", "out/systems/poly-static")]
    for p in plan:
        (config,) = p.configs()
        assert (config.n, config.vc, p.realizations) == (2000, 2.5e-5, 10)


def test_vinit_ensembles_differ_from_their_system_only_in_v_init():
    from forcetopo.reproduce.plan import VINIT_SECOND, plan_ensembles

    plan = plan_ensembles(BUDGETS["machine"], "out")
    systems = {p.preset: p.configs()[0] for p in plan if p.role == "system"}
    vinit = [p for p in plan if p.role == "vinit"]
    assert sorted(p.preset for p in vinit) == sorted(systems)
    for p in vinit:
        (config,) = p.configs()
        assert config.v_init == VINIT_SECOND != systems[p.preset].v_init
        assert config.replace(v_init=systems[p.preset].v_init) == systems[p.preset]


def test_vinit_ensembles_get_their_own_rho_c_role():
    from forcetopo.reproduce.uncertainty import ensemble_role

    rows = ensemble_role("vinit/mono-static", {"config": {"preset": "mono-static", "v_init": 0.01}})
    assert rows == [("vinit", "v_init", 0.01)]
