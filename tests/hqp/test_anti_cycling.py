"""Degenerate working sets: the active set must not cycle on zero-length steps.

The fixture is one control cycle of the waist scenario with the explicit HQP formulation
(double support, degenerate force bounds): before the anti-cycling fix a hard row dependent
on the factored ones was dropped from the working set, re-added by the ratio test at a zero
step, dropped again, ... until the iteration cap.
"""

from pathlib import Path

import numpy as np

from dynstack.hqp import HQPStatus, Level, solve

from .generators import assert_same_violations

DATA = Path(__file__).parent / "data" / "waist_hqp_degenerate_forces.npz"


def load_levels():
    data = np.load(DATA)
    names = list(data["names"])
    return [
        Level(data[f"A{k}"], data[f"lower{k}"], data[f"upper{k}"], name=str(name))
        for k, name in enumerate(names)
    ]


def test_degenerate_forces_no_cycling():
    levels = load_levels()
    solution = solve(levels, solver="active_set")
    assert solution.status == HQPStatus.OPTIMAL
    assert solution.iterations < 100
    assert_same_violations(solution, solve(levels, solver="cascade"), levels, rtol=1e-6)


def test_degenerate_forces_warm_restart():
    levels = load_levels()
    cold = solve(levels, solver="active_set")
    warm = solve(levels, solver="active_set", warm_start=cold.active_set)
    assert warm.status == HQPStatus.OPTIMAL
    assert warm.iterations == 0
    np.testing.assert_allclose(warm.level_costs, cold.level_costs, rtol=1e-9, atol=1e-9)
