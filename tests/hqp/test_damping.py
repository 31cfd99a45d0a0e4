"""Damped levels: level k minimises ||w_k||² + λ_k² ||x||² over the points that keep the
higher levels optimal (dynstack.hqp.level).

References: the closed form of damped least squares (one level, and one level under an
equality level through an explicit null-space basis), and the cascade of QPs (ProxQP with
the λ² I term) on random hierarchies with inequalities.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from dynstack.hqp import Level, solve, solve_stacked
from .generators import random_hierarchy


def damped_solution(A, b, damping):
    """argmin ||A x - b||² + λ² ||x||² (the closed form Aᵀ (A Aᵀ + λ² I)⁻¹ b)."""
    return A.T @ np.linalg.solve(A @ A.T + damping**2 * np.eye(A.shape[0]), b)


def nearly_singular_rows(rng, m, n, gap=1e-7):
    """Rows of which the last two differ by ``gap``: one singular value ~ gap."""
    A = rng.standard_normal((m, n))
    A[-1] = A[-2] + gap * rng.standard_normal(n)
    return A


@pytest.mark.parametrize("damping", [0.05, 0.3, 2.0])
def test_one_damped_level_is_damped_least_squares(damping):
    rng = np.random.default_rng(3)
    A = nearly_singular_rows(rng, 5, 9)
    b = rng.standard_normal(5)
    solution = solve([Level(A, b, b, damping=damping)])
    expected = damped_solution(A, b, damping)
    np.testing.assert_allclose(solution.x, expected, rtol=1e-9, atol=1e-10)
    assert np.linalg.norm(solution.x) <= np.linalg.norm(b) / (2 * damping) * (1 + 1e-12)
    undamped = solve([Level(A, b, b)])
    assert np.linalg.norm(undamped.x) > 1e5  # what damping is for: ~ 1 / gap


def test_a_damped_level_under_an_equality_level():
    """x = x₀ + Z y, x₀ = A₀⁺ b₀ (orthogonal to Z, the null space of A₀), y the damped
    least squares of A₁ Z y = b₁ − A₁ x₀: ||x||² = ||x₀||² + ||y||²."""
    rng = np.random.default_rng(5)
    n = 10
    A0, b0 = rng.standard_normal((3, n)), rng.standard_normal(3)
    A1, b1 = nearly_singular_rows(rng, 4, n), rng.standard_normal(4)
    damping = 0.1
    solution = solve([Level(A0, b0, b0), Level(A1, b1, b1, damping=damping)])
    x0 = np.linalg.pinv(A0) @ b0
    Z = scipy.linalg.null_space(A0)
    expected = x0 + Z @ damped_solution(A1 @ Z, b1 - A1 @ x0, damping)
    np.testing.assert_allclose(solution.x, expected, rtol=1e-8, atol=1e-9)
    np.testing.assert_allclose(A0 @ solution.x, b0, atol=1e-10)  # the higher level is kept


@pytest.mark.parametrize("seed", range(12))
def test_damped_hierarchies_agree_with_the_cascade(seed):
    """Random hierarchies with inequalities, some levels damped: the same x as the
    cascade of QPs (unique: a damped level's objective is strictly convex; the last
    freedom goes to min ||x||), and so the same violations."""
    rng = np.random.default_rng(100 + seed)
    kind = ("mixed", "inequality_only", "one_sided", "equality")[seed % 4]
    levels = random_hierarchy(rng, 12, (4, 5, 3, 4), kind=kind)
    for k, level in enumerate(levels):
        level.damping = float(rng.choice([0.0, 0.1, 0.5])) if k != seed % 4 else 0.3
    solution = solve(levels, solver="active_set")
    reference = solve(levels, solver="cascade")
    assert solution.status.name == "OPTIMAL" and reference.status.name == "OPTIMAL"
    np.testing.assert_allclose(solution.x, reference.x, atol=2e-6)
    for mine, theirs in zip(solution.violations, reference.violations):
        np.testing.assert_allclose(np.linalg.norm(mine), np.linalg.norm(theirs), atol=2e-6)


@pytest.mark.parametrize("update_min_hard_rows", [1, 10**6])
def test_a_damped_level_with_many_hard_rows(update_min_hard_rows):
    """A damped level under an inequality level with many rows (the updated factor is
    not used for a damped level, whatever ``update_min_hard_rows``)."""
    rng = np.random.default_rng(11)
    n = 14
    levels = random_hierarchy(rng, n, (16, 6), kind="inequality_only")
    target = 3.0 * rng.standard_normal(6)
    levels[1] = Level(levels[1].A, target, target, damping=0.2)
    solution = solve(levels, update_min_hard_rows=update_min_hard_rows)
    reference = solve(levels, solver="cascade")
    np.testing.assert_allclose(solution.x, reference.x, atol=2e-6)


def test_warm_start_gives_the_cold_answer():
    rng = np.random.default_rng(8)
    levels = random_hierarchy(rng, 12, (4, 5, 3), kind="mixed")
    levels[1].damping = 0.2
    cold = solve(levels)
    warm = solve(levels, warm_start=cold.active_set)
    np.testing.assert_allclose(warm.x, cold.x, atol=1e-10)


def test_zero_damping_is_the_strict_hierarchy():
    rng = np.random.default_rng(9)
    levels = random_hierarchy(rng, 10, (3, 4, 3), kind="mixed")
    strict = solve(levels)
    for level in levels:
        level.damping = 0.0
    stacked = np.vstack([level.A for level in levels])
    ends = np.cumsum([0] + [level.n_rows for level in levels])
    zeros = solve_stacked(stacked, np.concatenate([lv.lower for lv in levels]),
                          np.concatenate([lv.upper for lv in levels]), ends,
                          damping=np.zeros(len(levels)))
    np.testing.assert_array_equal(zeros.x, strict.x)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf")])
def test_a_bad_damping_is_named(bad):
    rng = np.random.default_rng(1)
    A, b = rng.standard_normal((2, 4)), rng.standard_normal(2)
    with pytest.raises(ValueError, match=r"level 1 \('hands'\): damping"):
        solve([Level(A, b, b, name="feet"), Level(A, b, b, name="hands", damping=bad)])
    with pytest.raises(ValueError, match="level 0"):
        solve_stacked(A, b, b, [0, 2], damping=[bad])
    with pytest.raises(ValueError, match="2 values for 1 levels"):
        solve_stacked(A, b, b, [0, 2], damping=[0.1, 0.2])


def test_daqp_refuses_a_damped_level():
    pytest.importorskip("daqp")
    A, b = np.eye(3), np.ones(3)
    with pytest.raises(ValueError, match="daqp solver has no damped levels"):
        solve([Level(A, b, b, damping=0.1)], solver="daqp")
