"""DAQP backend (where its semantics match ours) and warm start of active_set."""

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, Level, solve

from .generators import ROBOT_44, assert_same_violations, random_hierarchy, robot_like_sequence


@pytest.mark.parametrize("seed", range(5))
def test_daqp_matches_on_unit_rows(seed):
    """With unit-norm rows DAQP's row normalisation changes nothing: same violations."""
    levels = random_hierarchy(np.random.default_rng(seed), 8, [4, 5, 6, 8], kind="mixed")
    unit = []
    for level in levels:
        norm = np.linalg.norm(level.A, axis=1)
        unit.append(Level(level.A / norm[:, None], level.lower / norm, level.upper / norm))
    assert_same_violations(solve(unit, solver="daqp"), solve(unit), unit, rtol=1e-5)


def test_daqp_weights_rows_differently():
    """A conflicting level with unequal row norms: DAQP minimises Σ (w_i/||a_i||)², not Σ w_i²."""
    levels = [Level([[1.0]], [-np.inf], [100.0]), Level([[1.0], [10.0]], [1.0, 0.0], [1.0, 0.0])]
    ours, theirs = solve(levels), solve(levels, solver="daqp")
    np.testing.assert_allclose(ours.x, [1.0 / 101.0], atol=1e-9)  # argmin (x-1)² + (10x)²
    np.testing.assert_allclose(theirs.x, [0.5], atol=1e-6)  # argmin (x-1)² + x²


def test_warm_start_same_answer_fewer_iterations():
    n, sizes = ROBOT_44
    previous = None
    cold_total = warm_total = 0
    for levels in robot_like_sequence(3, n, sizes, steps=15):
        cold = solve(levels)
        warm = solve(levels, warm_start=previous)
        assert warm.status == HQPStatus.OPTIMAL
        assert_same_violations(warm, cold, levels, rtol=1e-8)
        previous = warm.active_set
        cold_total += cold.iterations
        warm_total += warm.iterations
    assert warm_total < 0.3 * cold_total


def test_warm_start_of_another_shape_is_ignored():
    small = random_hierarchy(np.random.default_rng(0), 4, [2, 3], kind="mixed")
    other = random_hierarchy(np.random.default_rng(1), 4, [3, 3], kind="mixed")
    assert_same_violations(solve(other, warm_start=solve(small).active_set), solve(other), other)


@pytest.mark.parametrize("relaxed", [(0.0, 5.0), (-np.inf, 5.0), (0.0, np.inf)])
def test_warm_start_releases_a_former_equality_whose_bounds_opened(relaxed):
    """A row that was an equality at the last call and is now an interval is not kept
    pinned by the warm start: the level below gets what a cold solve gives it."""
    first = Level(np.array([[1.0, 0.0]]), [1.0], [1.0], name="was equality")
    second = Level(np.eye(2), [3.0, 2.0], [3.0, 2.0], name="below")
    before = solve([first, second])
    np.testing.assert_allclose(before.x, [1.0, 2.0], atol=1e-12)
    opened = Level(np.array([[1.0, 0.0]]), [relaxed[0]], [relaxed[1]], name="was equality")
    warm = solve([opened, second], warm_start=before.active_set)
    cold = solve([opened, second])
    assert warm.status == HQPStatus.OPTIMAL
    np.testing.assert_allclose(cold.x, [3.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-12)


def test_warm_start_on_a_fading_level_captured_in_a_controller():
    """The problem of a cycle where a level's equality rows had become intervals (a level
    fading out): warm from the previous cycle, the posture level's violation was 3.386
    against 3.3016 cold and by the cascade."""
    from pathlib import Path

    data = np.load(Path(__file__).parent / "data" / "fading_level_warm.npz")
    from dynstack.hqp import solve_stacked
    from dynstack.hqp.active_set import ActiveSet

    ends = data["ends"]
    warm = ActiveSet((tuple(int(e) for e in ends), bool(data["min_norm"])),
                     data["warm_activity"])
    args = (data["A"], data["lower"], data["upper"], ends)
    warm_solution = solve_stacked(*args, warm_start=warm)
    cascade = solve_stacked(*args, solver="cascade")
    assert warm_solution.status == HQPStatus.OPTIMAL
    np.testing.assert_allclose([np.linalg.norm(v) for v in warm_solution.violations],
                               [np.linalg.norm(v) for v in cascade.violations], atol=1e-6)
