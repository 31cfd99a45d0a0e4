"""A warm start that cycled: the problem of one control cycle where ``active_set`` warm
started from the previous cycle's active set reached the iteration cap (2010 changes)
while a cold start needs 35.

Captured from arm_step (RED) with a TorqueLimits level after the joint limits, at
t = 0.670 s (147 rows × 44, levels [40 32 32 3 3 2 3 32]): many torque and joint-limit
rows saturated at once. The data holds the levels and the warm start's working sets.
The cycle: one hard row of the force level released with a wrong-signed multiplier in the
min-norm level, re-added by the ratio test at a zero step, released again, ...
"""

from pathlib import Path

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, Level, solve
from dynstack.hqp._hcod_kernels import UPDATE_MIN_HARD_ROWS
from dynstack.hqp.active_set import ActiveSet

NEVER = 10**9
"""update_min_hard_rows that keeps every level on the refactoring path."""

DATA = Path(__file__).parent / "data" / "arm_step_torque_limits_warm_cycling.npz"


def load():
    data = np.load(DATA)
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
