"""A degenerate working set met in Exp. C's triple contact (explicit HQP, friction pyramids
on three contacts): more hard rows were kept as independent than the remaining space
holds. The solver used to index past its reflectors (memory corruption under numba, a
ZeroDivisionError or an abort); it must return a flagged, finite answer instead."""

from pathlib import Path

import numpy as np

from dynstack.hqp import HQPStatus, Level, solve

DATA = Path(__file__).parent / "data" / "arm_step_hqp_degenerate.npz"


def test_degenerate_working_set_is_flagged_not_crashed():
    data = np.load(DATA)
    n_levels = int(data["n_levels"])
    levels = [Level(data[f"A{k}"], data[f"lower{k}"], data[f"upper{k}"]) for k in range(n_levels)]
    solution = solve(levels, solver="active_set")
    assert np.isfinite(solution.x).all()
    assert solution.status in (HQPStatus.OPTIMAL, HQPStatus.NUMERICAL_FAILURE)
