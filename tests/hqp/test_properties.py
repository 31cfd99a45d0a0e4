"""Invariants of the strict hierarchy (hypothesis): higher levels never worse, KKT per level."""

from pathlib import Path

import numpy as np
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from dynstack.hqp import HQPStatus, Level, solve

from .generators import KINDS, random_hierarchy

problems = st.builds(
    lambda seed, n, n_levels, kind: random_hierarchy(
        np.random.default_rng(seed), n, np.random.default_rng(seed + 1).integers(1, n + 2, n_levels),
        kind=kind,
    ),
    st.integers(0, 2**31), st.integers(2, 8), st.integers(1, 4), st.sampled_from(KINDS),
)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(problems)
def test_lower_levels_never_change_higher_levels(levels):
    """The violation of level j is the same whether or not the levels below j exist."""
    full = solve(levels)
    assert full.status == HQPStatus.OPTIMAL
    for j in range(len(levels) - 1):
        truncated = solve(levels[: j + 1])
        scale = 1.0 + np.abs(levels[j].A @ truncated.x).max()
        np.testing.assert_allclose(full.violations[j], truncated.violations[j], atol=1e-7 * scale)


@settings(max_examples=40, deadline=None, derandomize=True)
@given(problems)
def test_each_level_satisfies_kkt(levels):
    """Stationarity of level k: A_kᵀ w_k + Σ_{higher rows} λ_i a_i = 0 with λ_i free on pinned
    rows (equalities, violated rows), λ_i ≥ 0 on rows at their upper end, ≤ 0 at their lower
    end, 0 on rows strictly inside; checked by bounded least squares on λ."""
    solution = solve(levels)
    x = solution.x
    for k in range(1, len(levels)):
        gradient = levels[k].A.T @ solution.violations[k]
        columns, lower, upper = [], [], []
        for j in range(k):
            level, w = levels[j], solution.violations[j]
            value = level.A @ x
            tol = 1e-7 * (1.0 + np.abs(value))
            for i in range(level.n_rows):
                pinned = level.lower[i] == level.upper[i] or abs(w[i]) > tol[i]
                at_upper = value[i] >= level.upper[i] - tol[i]
                at_lower = value[i] <= level.lower[i] + tol[i]
                if pinned or (at_upper and at_lower):
                    columns.append(level.A[i]); lower.append(-np.inf); upper.append(np.inf)
                elif at_upper:
                    columns.append(level.A[i]); lower.append(0.0); upper.append(np.inf)
                elif at_lower:
                    columns.append(level.A[i]); lower.append(-np.inf); upper.append(0.0)
        scale = 1.0 + np.linalg.norm(gradient)
        if not columns:
            assert np.linalg.norm(gradient) <= 1e-7 * scale
            continue
        fit = scipy.optimize.lsq_linear(
            np.array(columns).T, -gradient, bounds=(lower, upper), method="bvls", tol=1e-12
        )
        assert np.linalg.norm(np.array(columns).T @ fit.x + gradient) <= 1e-6 * scale, k


def test_badly_scaled_example_reaches_the_cascade_optimum():
    data = np.load(Path(__file__).parent / "data" / "badly_scaled_suboptimal.npz")
    levels = [Level(data[f"A{k}"], data[f"lower{k}"], data[f"upper{k}"]) for k in range(2)]
    ours, reference = solve(levels, solver="active_set"), solve(levels, solver="cascade")
    for mine, theirs in zip(ours.violations, reference.violations):
        assert np.sum(mine**2) <= np.sum(theirs**2) * (1 + 1e-6) + 1e-12

