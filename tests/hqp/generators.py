"""Seeded random hierarchies for the hqp tests and benchmark."""

from __future__ import annotations

import numpy as np

from dynstack.hqp import HQPStatus, Level

ROBOT_44 = (44, (8, 32, 6, 6, 3, 6, 38))
ROBOT_94 = (94, (38, 12, 8, 32, 6, 6, 3, 6, 38, 32))

KINDS = (
    "equality",
    "mixed",
    "rank_deficient",
    "conflicting",
    "duplicated",
    "inequality_only",
    "one_sided",
    "scaled",
)


def random_rows(rng, m, n, rank=None):
    """(m, n) Gaussian rows, of the given rank if asked."""
    if rank is None or rank >= min(m, n):
        return rng.standard_normal((m, n))
    return rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n))


def random_bounds(rng, m, kind):
    """Bounds of one level: equalities, two-sided boxes, one-sided, or a mix."""
    centre = rng.standard_normal(m) * 2.0
    half_width = rng.uniform(0.0, 1.5, m)
    lower, upper = centre - half_width, centre + half_width
    if kind == "equality":
        return centre.copy(), centre.copy()
    choice = rng.integers(0, 4, m)
    if kind in ("inequality_only", "one_sided"):
        choice = rng.integers(1, 4, m) if kind == "inequality_only" else rng.integers(2, 4, m)
    lower[choice == 0] = upper[choice == 0] = centre[choice == 0]
    lower[choice == 2] = -np.inf
    upper[choice == 3] = np.inf
    return lower, upper


def random_hierarchy(rng, n, sizes, kind="mixed"):
    """A hierarchy of len(sizes) levels on n variables, of the family ``kind`` (KINDS)."""
    levels = []
    for k, m in enumerate(sizes):
        rank = None
        if kind == "rank_deficient":
            rank = max(1, min(m, n) // 2)
        A = random_rows(rng, m, n, rank)
        if kind == "conflicting":
            A = random_rows(rng, m + n // 2, n)
        if kind == "duplicated" and A.shape[0] > 1:
            A[-1] = A[0] if rng.random() < 0.5 else 2.0 * A[0]
        if kind == "scaled":
            A *= 10.0 ** rng.uniform(-3, 3, (A.shape[0], 1))
        bound_kind = "equality" if kind == "equality" else kind
        lower, upper = random_bounds(rng, A.shape[0], bound_kind)
        if kind == "duplicated" and A.shape[0] > 1 and rng.random() < 0.5:
            lower[-1], upper[-1] = lower[0] + 0.5, upper[0] + 0.5
        if kind == "scaled":
            scale = np.linalg.norm(A, axis=1)
            lower, upper = lower * scale, upper * scale
        levels.append(Level(A, lower, upper, name=f"L{k}"))
    return levels


def robot_like_hierarchy(rng, n, sizes, drift=None, t=0.0):
    """A whole-body-control-like hierarchy: the first levels are inequalities (force
    lower bounds, then two-sided limits), the middle ones equality tasks, the last a
    damping level (rows = identity-like, target 0).

    With ``drift`` (a dict of perturbation directions from :func:`robot_like_drift`), the
    problem at time t is the base problem moved along the drift: a slowly changing
    sequence as in a control loop.
    """
    base_rng = np.random.default_rng(rng.integers(2**32)) if drift is None else drift["rng"]
    levels = []
    n_inequality_levels = 2 if len(sizes) <= 7 else 4
    for k, m in enumerate(sizes):
        A = base_rng.standard_normal((m, n))
        if k == len(sizes) - 1 or (k == 1 and m >= 30):
            A = np.eye(n)[base_rng.permutation(n)[:m]] if m <= n else base_rng.standard_normal((m, n))
        centre = base_rng.standard_normal(m)
        if drift is not None:
            A = A + t * drift["A"][k]
            centre = centre + t * drift["b"][k]
        if k == len(sizes) - 1:
            lower = upper = np.zeros(m)
        elif k < n_inequality_levels and k % 2 == 0:
            lower, upper = centre - 0.3, np.full(m, np.inf)
        elif k < n_inequality_levels:
            lower, upper = centre - 0.5, centre + 0.5
        else:
            lower = upper = 3.0 * centre
        levels.append(Level(A, lower, upper, name=f"L{k}"))
    return levels


def robot_like_sequence(seed, n, sizes, steps, rate=1e-3):
    """``steps`` robot-like problems, each a small move of the previous one."""
    rng = np.random.default_rng(seed)
    drift = {
        "rng": None,
        "A": [rng.standard_normal((m, n)) for m in sizes],
        "b": [rng.standard_normal(m) for m in sizes],
    }
    problems = []
    for step in range(steps):
        drift["rng"] = np.random.default_rng(seed)
        problems.append(robot_like_hierarchy(rng, n, sizes, drift=drift, t=rate * step))
    return problems



def assert_same_violations(solution, reference, levels, rtol=1e-6):
    """Level-by-level agreement of the (unique) optimal violations."""
    assert solution.status == HQPStatus.OPTIMAL, solution.status
    assert reference.status == HQPStatus.OPTIMAL, reference.status
    for k, (level, w, w_ref) in enumerate(zip(levels, solution.violations, reference.violations)):
        scale = 1.0 + np.max(np.abs(level.A @ reference.x), initial=0.0)
        np.testing.assert_allclose(
            w, w_ref, rtol=0, atol=rtol * scale, err_msg=f"level {k} ({level.name})"
        )
