"""Warm starts that ran to the iteration cap where a cold start needs a few dozen changes.

Both problems are control cycles of arm_step (RED) with a TorqueLimits level after the
joint limits, many torque and joint-limit rows saturated at once; each data file holds
the levels and the warm start (the previous cycle's working sets).

* t = 0.670 s (147 rows × 44, levels [40 32 32 3 3 2 3 32]), a cycle: one hard row of the
  force level released with a wrong-signed multiplier in the min-norm level, re-added by
  the ratio test at a zero step, released again, ... (2010 changes; cold 35). Fixed in the
  kernel: the row is kept after its second zero-step return.
* t = 3.758 s (148 rows × 44, levels [40 32 6 32 3 3 32]), a stall: about 80 hard rows on
  44 columns, most of them passive, block one after the other at small steps in the
  damping level (2020 changes; cold 44). The warm start is abandoned for a cold start
  after ``WARM_BUDGET`` (m + n) changes.
"""

from pathlib import Path

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, Level, solve
from dynstack.hqp._hcod_kernels import UPDATE_MIN_HARD_ROWS
from dynstack.hqp.active_set import WARM_BUDGET, ActiveSet

NEVER = 10**9
"""update_min_hard_rows that keeps every level on the refactoring path."""

DATA = Path(__file__).parent / "data"
CYCLING = DATA / "arm_step_torque_limits_warm_cycling.npz"
STALLING = DATA / "arm_step_torque_limits_warm_stall.npz"


def load(path=CYCLING):
    data = np.load(path)
    names = [str(name) for name in data["names"]]
    levels = [Level(data[f"A{k}"], data[f"lower{k}"], data[f"upper{k}"], name=name)
              for k, name in enumerate(names)]
    ends = np.cumsum([0] + [level.n_rows for level in levels])
    warm = ActiveSet((tuple(int(e) for e in ends), True), data["warm_activity"])
    return levels, warm


@pytest.mark.parametrize("update_min_hard_rows", [UPDATE_MIN_HARD_ROWS, NEVER])
def test_warm_start_from_the_previous_cycle_terminates(update_min_hard_rows):
    """With the updated factor the search takes another path and terminates; with the
    refactoring path alone it cycled until the released row was kept (module docstring
    of the kernels)."""
    levels, warm = load()
    cold = solve(levels, solver="active_set", update_min_hard_rows=update_min_hard_rows)
    assert cold.status == HQPStatus.OPTIMAL
    started = solve(levels, solver="active_set", warm_start=warm,
                    update_min_hard_rows=update_min_hard_rows)
    assert started.status == HQPStatus.OPTIMAL
    assert started.iterations < 200
    np.testing.assert_allclose(started.level_costs, cold.level_costs, rtol=1e-7, atol=1e-9)


def test_a_stalling_warm_start_is_abandoned_for_a_cold_start():
    levels, warm = load(STALLING)
    cold = solve(levels, solver="active_set")
    assert cold.status == HQPStatus.OPTIMAL and not cold.info["warm_abandoned"]
    started = solve(levels, solver="active_set", warm_start=warm)
    assert started.status == HQPStatus.OPTIMAL
    assert started.info["warm_abandoned"]
    m = sum(level.n_rows for level in levels)
    n = levels[0].n_cols
    assert started.iterations <= WARM_BUDGET * (m + n) + cold.iterations
    np.testing.assert_allclose(started.x, cold.x, atol=1e-12)


def test_the_warm_budget_leaves_converging_warm_starts_alone():
    levels, _ = load(STALLING)
    cold = solve(levels, solver="active_set")
    warm = solve(levels, solver="active_set", warm_start=cold.active_set)
    assert warm.status == HQPStatus.OPTIMAL and not warm.info["warm_abandoned"]
    assert warm.iterations < cold.iterations  # a few changes on this degenerate problem
    np.testing.assert_allclose(warm.level_costs, cold.level_costs, rtol=1e-7, atol=1e-9)
