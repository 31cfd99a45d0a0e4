"""active_set against the cascade reference and closed forms, family by family."""

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, Level, solve, validate_levels, validate_stacked
from dynstack.hqp._hcod_kernels import UPDATE_MIN_HARD_ROWS
from dynstack.hqp.active_set import solve_active_set

from .generators import (
    KINDS,
    assert_same_violations,
    ROBOT_44,
    ROBOT_94,
    random_hierarchy,
    robot_like_hierarchy,
)


def truncated_pinv(M, threshold):
    """Pseudo-inverse keeping the singular values above an absolute threshold."""
    U, s, Vt = np.linalg.svd(M, full_matrices=False)
    keep = s > threshold
    return (Vt[keep].T / s[keep]) @ U[:, keep].T


def recursive_null_space_solution(levels, threshold=1e-9):
    """Closed form of an equality-only hierarchy: x_k = x_{k-1} + (A_k P)⁺ (b_k - A_k x_{k-1}),
    P ← P - (A_k P)⁺ A_k P, starting from x = 0, P = I (minimum-norm at every level)."""
    n = levels[0].n_cols
    x, P = np.zeros(n), np.eye(n)
    for level in levels:
        AP = level.A @ P
        AP_pinv = truncated_pinv(AP, threshold * max(1.0, np.abs(level.A).max()))
        x = x + AP_pinv @ (level.upper - level.A @ x)
        P = P - AP_pinv @ AP
    return x


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("n", [2, 5, 10])
def test_equality_only_matches_recursive_null_space(seed, n):
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, n + 1, 4)
    levels = random_hierarchy(rng, n, sizes, kind="equality")
    solution = solve(levels)
    x_ref = recursive_null_space_solution(levels)
    assert solution.status == HQPStatus.OPTIMAL
    for level, w in zip(levels, solution.violations):
        np.testing.assert_allclose(w, level.violation(x_ref), atol=1e-8)
    np.testing.assert_allclose(solution.x, x_ref, atol=1e-8)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(5))
def test_small_families_match_cascade(kind, seed):
    rng = np.random.default_rng(1000 + seed)
    n = int(rng.integers(2, 11))
    sizes = rng.integers(1, n + 2, int(rng.integers(1, 5)))
    levels = random_hierarchy(rng, n, sizes, kind=kind)
    assert_same_violations(solve(levels), solve(levels, solver="cascade"), levels)


@pytest.mark.parametrize(
    "kind, shape",
    [(kind, ROBOT_44) for kind in ("mixed", "inequality_only", "scaled", "rank_deficient")]
    + [(kind, ROBOT_94) for kind in ("mixed", "inequality_only", "rank_deficient")],
    ids=lambda value: value if isinstance(value, str) else f"n{value[0]}",
)
def test_robot_sized_random_matches_cascade(kind, shape):
    """(n = 94 with rows scaled 1e-3..1e3 is left out: ProxQP, the reference, stalls on it.)"""
    n, sizes = shape
    levels = random_hierarchy(np.random.default_rng(7), n, sizes, kind=kind)
    assert_same_violations(solve(levels), solve(levels, solver="cascade"), levels)


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("shape", [ROBOT_44, ROBOT_94], ids=["n44", "n94"])
def test_robot_like_matches_cascade(seed, shape):
    n, sizes = shape
    levels = robot_like_hierarchy(np.random.default_rng(seed), n, sizes)
    assert_same_violations(solve(levels), solve(levels, solver="cascade"), levels)


def test_min_norm_is_the_minimum_norm_optimum():
    """One equality row in 3D, an inactive box: x is the projection of 0 on the plane."""
    a = np.array([[1.0, 2.0, 2.0]])
    levels = [Level(a, [3.0], [3.0]), Level(np.eye(3), -np.full(3, 10.0), np.full(3, 10.0))]
    np.testing.assert_allclose(solve(levels).x, a[0] / 3.0, atol=1e-12)


def test_min_norm_with_active_inequality():
    """x1 + x2 = 2 with x1 <= 0.5: min ||x|| on the optimal set is (0.5, 1.5)."""
    levels = [
        Level([[1.0, 0.0]], [-np.inf], [0.5]),
        Level([[1.0, 1.0]], [2.0], [2.0]),
    ]
    np.testing.assert_allclose(solve(levels).x, [0.5, 1.5], atol=1e-12)
    np.testing.assert_allclose(solve(levels, solver="cascade").x, [0.5, 1.5], atol=1e-7)


PARTIAL_44 = (44, (8, 12, 6, 3, 6))
PARTIAL_94 = (94, (38, 12, 8, 6, 6, 3))
"""Robot-sized hierarchies with fewer rows than columns: freedom is left for min ||x||."""
MIN_NORM_CASES = {
    # on rows scaled 1e-3..1e3 the cascade's own min-norm QP is not accurate (ProxQP's
    # ||x|| came out 2.6 % above active_set's on one): left out
    "mixed n44": lambda: random_hierarchy(np.random.default_rng(7), *PARTIAL_44, kind="mixed"),
    "inequalities n44": lambda: random_hierarchy(np.random.default_rng(8), *PARTIAL_44,
                                                 kind="inequality_only"),
    "rank deficient n94": lambda: random_hierarchy(np.random.default_rng(7), *ROBOT_94,
                                                   kind="rank_deficient"),
    "mixed n94": lambda: random_hierarchy(np.random.default_rng(9), *PARTIAL_94, kind="mixed"),
    "robot-like n44": lambda: robot_like_hierarchy(np.random.default_rng(1), *PARTIAL_44),
}
_CASCADE_X = {}


@pytest.mark.parametrize("update_min_hard_rows", [1, UPDATE_MIN_HARD_ROWS, 10**9],
                         ids=["updates from 1 row", "default", "refactoring"])
@pytest.mark.parametrize("case", list(MIN_NORM_CASES))
def test_min_norm_point_matches_the_cascade(case, update_min_hard_rows):
    """The last freedom goes to min ||x||: a strictly convex objective on the optimal set,
    so x itself is unique and every path of the search must find the cascade's."""
    levels = MIN_NORM_CASES[case]()
    if case not in _CASCADE_X:
        reference = solve(levels, solver="cascade")
        assert reference.status == HQPStatus.OPTIMAL
        _CASCADE_X[case] = reference.x
    solution = solve_active_set(validate_levels(levels), update_min_hard_rows=update_min_hard_rows)
    assert solution.status == HQPStatus.OPTIMAL
    x_ref = _CASCADE_X[case]
    np.testing.assert_allclose(solution.x, x_ref, atol=1e-6 * (1.0 + np.abs(x_ref).max()))


def test_conflicting_level_keeps_higher_level_exact():
    """Level 0: x <= 1; level 1: x = 3 cannot be met, violation 2 and level 0 exact."""
    levels = [Level([[1.0]], [-np.inf], [1.0]), Level([[1.0]], [3.0], [3.0])]
    solution = solve(levels)
    np.testing.assert_allclose(solution.x, [1.0])
    np.testing.assert_allclose(solution.violations[1], [-2.0])


def test_iteration_limit_is_reported():
    levels = random_hierarchy(np.random.default_rng(3), 10, [12, 8, 8], kind="inequality_only")
    capped = solve(levels, max_iterations=1)
    assert capped.status == HQPStatus.ITERATION_LIMIT
    assert np.all(np.isfinite(capped.x))
    assert solve(levels).status == HQPStatus.OPTIMAL


@pytest.mark.parametrize("kind", KINDS)
def test_reused_workspace_keeps_no_state_between_solves(kind):
    """The kernel's working arrays are allocated once per shape and reused: a problem
    solved again after another one of the same shape (cold and warm) gets the very same
    answer, bit for bit."""
    rng = np.random.default_rng(7)
    sizes = [3, 4, 2]
    first, second = (random_hierarchy(rng, 6, sizes, kind) for _ in range(2))
    cold = solve(first)
    warm = solve(first, warm_start=cold.active_set)
    solve(second)
    solve(second, warm_start=cold.active_set)
    for again, before in ((solve(first), cold), (solve(first, warm_start=cold.active_set), warm)):
        np.testing.assert_array_equal(again.x, before.x)
        for w_again, w_before in zip(again.violations, before.violations):
            np.testing.assert_array_equal(w_again, w_before)
        np.testing.assert_array_equal(again.active_set.activity, before.active_set.activity)
        assert again.iterations == before.iterations


def test_reused_workspace_robot_sized():
    """Same on the robot-sized hierarchy (n = 44), whose levels fix rows (Z is formed)."""
    rng = np.random.default_rng(3)
    first, second = (robot_like_hierarchy(rng, *ROBOT_44) for _ in range(2))
    before = solve(first)
    solve(second)
    again = solve(first)
    np.testing.assert_array_equal(again.x, before.x)
    np.testing.assert_array_equal(again.active_set.activity, before.active_set.activity)


@pytest.mark.parametrize("seed, n, sizes", [(327, 4, [2, 5, 3]), (719, 5, [6, 2, 5])])
def test_badly_scaled_soft_rows_released_at_round_off(seed, n, sizes):
    """Rows scaled 1e-3..1e3 where a soft row of the working set had a wrong-signed
    residual below the primal tolerance (1e-10 ||a_i||) but a pull |r_i| ||a_i|| on the
    optimum as large as the other rows': kept, it left level 1 (seed 327) 12 times and
    level 0 (seed 719) 3 times above the cascade's optimum."""
    levels = random_hierarchy(np.random.default_rng(seed), n, sizes, kind="scaled")
    ours, reference = solve(levels), solve(levels, solver="cascade")
    assert ours.status == HQPStatus.OPTIMAL
    for mine, theirs in zip(ours.violations, reference.violations):
        mine_cost, their_cost = float(mine @ mine), float(theirs @ theirs)
        assert mine_cost <= their_cost * (1 + 1e-6) + 1e-12
        if their_cost > mine_cost * (1 + 1e-6) + 1e-12:
            break  # the reference relaxed this level: the levels below are not comparable


def test_strided_bounds_give_the_same_solution():
    """Bounds that are strided views (``validate_stacked`` keeps the caller's arrays): the
    kernel, which reads its arrays in C order, gets them contiguous."""
    rng = np.random.default_rng(4)
    A = rng.standard_normal((6, 9))
    bounds = np.sort(rng.standard_normal((6, 2)), axis=1)  # columns: lower, upper
    lower, upper = bounds[:, 0], bounds[:, 1]
    assert not lower.flags.c_contiguous
    ends = np.array([0, 3, 6])
    reference = solve_active_set(validate_stacked(A, lower.copy(), upper.copy(), ends))
    solution = solve_active_set(validate_stacked(A, lower, upper, ends))
    assert solution.status == reference.status == HQPStatus.OPTIMAL
    assert np.array_equal(solution.x, reference.x)
