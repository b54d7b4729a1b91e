"""The budgets' expected cost (forcetopo.reproduce.plan.expected_core_seconds, budget_lines)."""

import pytest

from forcetopo.reproduce.plan import BUDGETS, Budget, budget_lines, expected_core_seconds


def test_expected_core_seconds_by_hand():
    one = Budget("one", n=1000, vc=1e-4, realizations=1, sweep_realizations=1, size_n=1000,
                 size_realizations=1, description="")
    # 4 systems + 4 mu + 3 rp + 1 size = 12 realizations of 40 s
    assert expected_core_seconds(one) == pytest.approx(12 * 40.0)
    slow = Budget("slow", n=4000, vc=2.5e-5, realizations=1, sweep_realizations=0,
                  size_n=4000, size_realizations=0, description="")
    # 4 realizations, each (4000/1000)**1.5 = 8 times as many disk-steps, 4 times slower walls
    assert expected_core_seconds(slow) == pytest.approx(4 * 40.0 * 8 * 4)


def test_budget_lines_state_the_sizes_and_time():
    lines = budget_lines(BUDGETS["machine"], 2)
    text = "\n".join(lines)
    assert lines[0].startswith("budget machine:")
    assert "N = 1000" in text and "vc = 0.0001" in text and "12 ensembles (124 realizations)" in text
    assert "45 min wall time on 2 workers" in text
