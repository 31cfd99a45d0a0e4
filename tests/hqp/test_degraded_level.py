"""A solve must never return OPTIMAL with a higher level lost: the kernel's final check.

The problem is a control cycle of arm_step (RED, triple contact; 206 rows on 50 columns,
levels [61 32 32 9 3 37 32]) from a variant of the scenario's motion (hand yaw -1.9 rad),
found by the team working on that motion: the controller reported OPTIMAL with a
normal force of -2747 N. On the default path (the hard rows' factor updated from 8 rows
on) the min-norm level's hard rows found dependent just below the rank threshold drift
off their bounds, the factor then moves x back through its tiny diagonal, and the force
level ends 9e11 off its optimum. The kernel now compares each level's final violation
with its optimum (``DEGRADATION_TOLERANCE``) and the backend solves again on the
refactoring path.
"""

from pathlib import Path

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, Level, solve, validate_levels
from dynstack.hqp import _hcod_kernels as kernels
from dynstack.hqp.active_set import RANK_THRESHOLD

from .generators import assert_same_violations

DATA = Path(__file__).parent / "data" / "arm_step_update_path_lost_level.npz"


LOSING_NOISE = (4, 1e-12)
"""(seed, relative size) of the noise on A that makes the update path lose the force level
with the current kernel: the stored problem itself did until the factorisations skipped
zero columns (a change of round-off), as do about 1 in 3 of its copies with 1e-10 noise."""


def load(noise=None):
    """The stored levels; with ``noise`` = (seed, size), A × (1 + size × N(0, 1))."""
    data = np.load(DATA)
    rng = np.random.default_rng(noise[0]) if noise else None
    levels = []
    for k, name in enumerate(data["names"]):
        A = data[f"A{k}"]
        if noise:
            A = A * (1.0 + noise[1] * rng.standard_normal(A.shape))
        levels.append(Level(A, data[f"lower{k}"], data[f"upper{k}"], name=str(name)))
    return levels


def kernel_solve(levels, update_min_hard_rows):
    """The kernel alone (no retry): (status, x, the final and the at-level norms)."""
    problem = validate_levels(levels)
    A, lower, upper, ends = problem.A, problem.lower, problem.upper, problem.ends
    m, n = A.shape
    x, w, norms = np.empty(n), np.empty(m), np.empty(len(levels))
    activity = np.empty((len(levels) + 1, m), dtype=np.int8)
    _, status, _ = kernels.solve_hierarchy(
        A, lower, upper, ends, np.zeros((1, 1), dtype=np.int8), False, RANK_THRESHOLD, 1e-10,
        1e-10, 10 * (m + n) + 100, True, update_min_hard_rows, np.zeros(len(levels)), x, w,
        activity,
        *kernels.make_workspace(m, n), norms,
    )
    final = np.array([np.linalg.norm(w[a:b]) for a, b in zip(ends[:-1], ends[1:])])
    return status, x, final, norms


def test_the_returned_solution_keeps_every_level_optimal():
    levels = load()
    solution = solve(levels, solver="active_set")
    reference = solve(levels, solver="cascade")
    assert_same_violations(solution, reference, levels)
    assert np.linalg.norm(solution.x) < 1e3  # |x| was 9e11


def test_the_final_check_catches_the_lost_level_and_the_backend_solves_again():
    """On the update path this copy of the problem loses the force level (if a change of
    the search makes it pass, the check is no longer exercised here: find another noise
    seed that makes it fail, :data:`LOSING_NOISE`)."""
    levels = load(LOSING_NOISE)
    status, x, final, at_level = kernel_solve(levels, kernels.UPDATE_MIN_HARD_ROWS)
    assert status == kernels.STATUS_DEGRADED
    assert final[0] > 1e3 * (1.0 + at_level[0])  # lost by far (2e5 with the current round-off)
    solution = solve(levels, solver="active_set")
    assert solution.info["degraded_retry"]
    assert solution.status == HQPStatus.OPTIMAL
    assert_same_violations(solution, solve(levels, solver="cascade"), levels)


@pytest.mark.parametrize("update_min_hard_rows", [1, 10**9])
def test_at_level_norms_are_the_final_ones_on_a_sound_solve(update_min_hard_rows):
    """The norms the check compares: equal (to round-off) when no level was lost, and
    equal to the cascade reference's optimal violations."""
    levels = load()
    status, _, final, at_level = kernel_solve(levels, update_min_hard_rows)
    assert status == kernels.STATUS_OPTIMAL
    np.testing.assert_allclose(final, at_level, rtol=1e-9, atol=1e-9)
    reference = solve(levels, solver="cascade")
    expected = [np.linalg.norm(w) for w in reference.violations]
    np.testing.assert_allclose(at_level, expected, rtol=1e-6, atol=1e-6)
