"""The ``active_set`` backend's solve: the level driver (numba, nopython, cached).

The hierarchy is solved level after level (the cascade form of the lexicographic primal
active set of Escande, Mansard and Wieber, IJRR 2014). Before level k:

* x is optimal for levels 0..k-1;
* Z_eff is an orthonormal basis of the null space of the *fixed* rows, the rows of higher
  levels pinned at their value (equalities, and inequalities violated at their level's
  optimum); it is kept as Z (formed) times the pending reflectors of the fixes since,
  Z_eff = Z Q_p[:, rank_p:], formed when enough rows are to be projected on it;
* the other rows of higher levels are *hard*: kept in the relaxed interval
  [min(l_i, a_i x*), max(u_i, a_i x*)], they may not get worse than at their own level.

As a level's optimal violation is unique, these constraints are exactly the points that
keep every higher level optimal. Level k is then a primal active-set search on

.. math:: \\min_x \\tfrac12 \\sum_{i \\in k} \\operatorname{dist}(a_i x, [l_i, u_i])^2
          \\quad \\text{s.t. fixed rows pinned, hard rows in their intervals.}

Its working set holds soft rows S of level k with a target b_i (a bound, or the equality
value) and hard rows H at one bound. Each pass solves the equality-constrained least
squares (eHQP step) p = B y, y = argmin ||A_S B y - (b_S - A_S x)|| of min norm,
B = Z_eff ker(A_H Z_eff), with rank-revealing Householder factorisations (a pivot of norm
below ``rank_threshold`` × the block's scale counts as zero), then takes the longest step
α ≤ 1 that keeps the other rows in their intervals, and after a full step checks the
dual: a soft row whose residual has the wrong sign, or a hard row whose multiplier has,
leaves the working set. A level ends when neither happens; its pinned rows join the fixed
set (Z_eff ← Z_eff ker(A_F Z_eff)), the others become hard rows. With ``min_norm`` one
more level of rows I x = 0 (never stored) spends the last freedom on min ||x||.

Damping: a level k with λ_k > 0 minimises ||w_k||² + λ_k² ||x||² over the same set (the
points that keep the higher levels optimal): its step solves the damped least squares
(:func:`dynstack.hqp._factor_kernels.damped_least_squares`) on the refactoring path, its
dual check adds λ_k² x to the gradient. The optimum is unique; the level's rows are then
pinned at the values it reached, so the lower levels see the same null space as without
damping, and a damped level gives up violation for a smaller x (not strictly
lexicographic: a deviation the caller asks for, to bound x where a level is nearly
singular).

The stages of a pass are the functions of :mod:`dynstack.hqp._stage_kernels`, inlined
into :func:`solve_hierarchy`; its state travels in the named structures of
:mod:`dynstack.hqp._solver_state`. Within a level, after its first change, the hard rows'
factor of a level with many hard rows is updated rather than refactored
(:mod:`dynstack.hqp._update_kernels`); a refactorisation reuses the leading rows of the
last one on the same basis (:func:`dynstack.hqp._factor_kernels.independent_hard_rows`).

Anti-cycling: rows of the working set whose projection depends on the factored ones stay
in it as *passive* rows (no multiplier; dropping them let the ratio test re-add them at
zero steps forever), and a row released and re-added at a zero step twice is kept for the
level (:func:`dynstack.hqp._stage_kernels.ratio_test_and_step`).

Warm start (guess and verify): each level starts from the previous call's working set,
first without the rows x is off, then whole; an accepted guess takes its full step and
goes through the same dual check as any step, so the answer is the cold one.

The kernel allocates nothing: it works in the arrays of :func:`make_workspace`, made once
per problem shape by the caller, and writes the caller's output arrays.
"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import norm, row_norms, rows_times, unmanaged
from dynstack.hqp._forward_copies import StageDriverCompiler
from dynstack.hqp._solver_state import (STATUS_DEGRADED, STATUS_ITERATION_LIMIT,  # noqa: F401
                                        STATUS_NUMERICAL_FAILURE, STATUS_OPTIMAL, Counters,
                                        Problem, Settings, carve, initial_basis,
                                        make_workspace, no_hard_rows, no_soft_factor)
from dynstack.hqp._stage_kernels import (dual_check, hard_rows, level_fix, null_basis,
                                         ratio_test_and_step, record_level, search_direction,
                                         start_level, warm_trial, working_set)

DEGRADATION_TOLERANCE = 1e-6
"""The final check of :func:`solve_hierarchy`: level k's violation norm at the returned x may
exceed the optimum found at its own level by at most this × (that optimum + the rows'
scale, sqrt(Σ_i max(||a_i||, 1)²)), else the status is :data:`STATUS_DEGRADED`. A sound
solve stays far below it (the lower levels keep a level's rows in their intervals up to
the feasibility tolerance); it catches a search that lost a higher level through a tiny
diagonal of a nearly dependent factor (``tests/hqp/test_degraded_level.py``)."""


UPDATE_MIN_HARD_ROWS = 8
"""The default of :func:`solve_hierarchy`'s ``update_min_hard_rows``: a level's hard rows'
factor is updated only if it has at least this many hard rows in its working set (the
switch, C = Z Q formed and the soft rows projected on it, costs about one
refactorisation, more than the updates save on a few rows)."""


@njit(cache=True)
def default_iteration_cap(m, n):
    """The default cap on a solve's active-set changes, for m rows and n columns."""
    return 10 * (m + n) + 100


@njit(cache=True)
def warm_iteration_budget(max_iterations, m, n, warm_budget):
    """The changes a warm-started solve may take (``warm_budget`` (m + n), at most the
    cap) before it restarts cold with what is left."""
    return min(max_iterations, int(warm_budget) * (m + n))


@njit(cache=True, pipeline_class=StageDriverCompiler)
def solve_hierarchy(
    A,
    lower,
    upper,
    ends,
    warm_activity,
    use_warm,
    rank_threshold,
    feasibility_tolerance,
    dual_tolerance,
    max_iterations,
    min_norm,
    update_min_hard_rows,
    damping,
    x,
    violations,
    activity,
    floats,
    ints,
    sides,
    flags,
    level_norms,
):
    """Solve the stacked hierarchy (module docstring).

    ``min_norm``: after the levels of ``ends``, one more level spends the last freedom on
    min ||x||: the rows I x = 0, never stored (its step is the projection of -x on the
    current basis B, its gradient x). ``update_min_hard_rows``: a level's hard rows' factor
    is updated, not refactored, after its first change if it has at least this many hard
    rows in its working set (:data:`UPDATE_MIN_HARD_ROWS`; 1 updates from any size, more
    than m never; a damped level refactors). ``damping`` (levels of ``ends``,): λ_k ≥ 0;
    a level with λ_k > 0 minimises ||w_k||² + λ_k² ||x||² instead of ||w_k||² (module
    docstring). ``floats, ints, sides, flags``: the workspace of
    :func:`make_workspace` for A's shape (overwritten).

    Outputs, written in place (the caller allocates them: arrays made here cost more to
    hand to Python than the whole of a small level): x (n,), violations (m,) the signed row
    violations at x, activity (levels (+1 with min_norm), m) int8 the working-set side of
    row i at the end of level k (±1 at upper/lower, 2 equality, 0 inactive), the warm
    start of the next call, level_norms (levels of ``ends``,) the violation norm of each
    level at the end of its own search (its optimum; set for the levels solved).

    Final check: an OPTIMAL solve whose x leaves a level worse than its optimum beyond
    :data:`DEGRADATION_TOLERANCE` returns :data:`STATUS_DEGRADED` instead.

    Returns (iterations, status, trial_failures).

    Cost: the row values Ax of the rows of levels 0..k are kept by Ax += α A p (one product
    with those rows per step; a level's rows get their values from x when it starts); a
    level with no row in its working set and no hard row to move to (p = 0) costs no
    factorisation and no product.
    """
    m, n = A.shape
    # the caller's arrays, alive during the call, as unmanaged views (:func:`unmanaged`)
    A, lower, upper, ends = unmanaged(A), unmanaged(lower), unmanaged(upper), unmanaged(ends)
    warm_activity, x, violations = unmanaged(warm_activity), unmanaged(x), unmanaged(violations)
    activity, level_norms = unmanaged(activity), unmanaged(level_norms)
    problem, ws = start_solve(A, lower, upper, ends, min_norm, feasibility_tolerance,
                              unmanaged(floats), unmanaged(ints), unmanaged(sides),
                              unmanaged(flags), x, activity)
    settings = Settings(rank_threshold, dual_tolerance, max_iterations, min_norm,
                        update_min_hard_rows, unmanaged(damping))
    basis, h, soft = initial_basis(ws, n), no_hard_rows(ws, n), no_soft_factor(ws, n)
    counters = Counters(0, 0, STATUS_OPTIMAL, -1)
    solved = 0  # levels of ends whose optimum is in level_norms
    for k in range(problem.n_levels):
        level, trial, counters, h = start_level(problem, settings, ws, warm_activity,
                                                use_warm, k, counters, h)
        passes = 0
        while True:
            passes += 1
            rows = working_set(problem, ws, level, trial, h)
            basis, h = null_basis(problem, ws, level, rows, passes, trial, basis, h)
            h = hard_rows(problem, settings, ws, level, rows, counters, basis, h)
            step, soft = search_direction(problem, settings, ws, level, rows, basis, h, soft)
            accepted = False
            if trial > 0:
                trial, counters, accepted = warm_trial(problem, ws, warm_activity, level,
                                                       step, trial, counters)
                if not accepted:
                    continue
            counters, changed = ratio_test_and_step(problem, settings, ws, level, step,
                                                    accepted, counters)
            if not changed:
                counters, changed = dual_check(problem, settings, ws, level, rows, basis, h,
                                               counters)
            if not changed or counters.status != STATUS_OPTIMAL:
                break
        solved = record_level(problem, ws, level, activity, level_norms, counters, solved)
        if counters.status != STATUS_OPTIMAL or k == problem.n_levels - 1:
            break  # nothing below the last level: its rows need no fixing
        basis, h = level_fix(problem, settings, ws, level, rows, soft, basis, h)
    status = finish(problem, ws, violations, level_norms, counters.status, solved)
    return counters.iterations, status, counters.trial_failures


@njit(inline="always")
def start_solve(A, lower, upper, ends, min_norm, feasibility_tolerance, floats, ints, sides,
                flags, x, activity):
    """The :class:`Problem` and the :class:`Workspace` of a solve, in their starting state:
    x = 0, every row pending and out of the working set, no flag set."""
    m, n = A.shape
    n_real = ends.shape[0] - 1
    ws = carve(x, floats, ints, sides, flags, m, n)
    vectors_m = floats[: 2 * m]
    row_norm, tolerance = row_norms(A, vectors_m[:m]), vectors_m[m:]
    for i in range(m):
        tolerance[i] = feasibility_tolerance * max(row_norm[i], 1.0)
    x[:] = 0.0
    ws.Ax[:] = 0.0
    ws.zero_Ap[:] = 0.0
    ws.zero_p[:] = 0.0
    ws.role[:] = 0
    ws.side[:] = 0
    ws.hard_lower[:] = lower
    ws.hard_upper[:] = upper
    activity[:] = 0
    ws.passive[:] = False
    ws.late[:] = False
    ws.kept[:] = False
    problem = Problem(A, lower, upper, ends, row_norm, tolerance, n_real,
                      n_real + 1 if min_norm else n_real)
    return problem, ws


@njit(inline="always")
def finish(problem, ws, violations, level_norms, status, solved):
    """The signed row violations at x from fresh row values, NUMERICAL_FAILURE for a
    non-finite x, and the final check (:data:`DEGRADATION_TOLERANCE`). Returns the status."""
    A, lower, upper, ends, m = problem.A, problem.lower, problem.upper, problem.ends, problem.A.shape[0]
    for v in ws.x:
        if not np.isfinite(v):
            status = STATUS_NUMERICAL_FAILURE
    values = rows_times(A, 0, m, ws.x, ws.Ax)
    violations[:] = 0.0
    for i in range(m):
        if values[i] > upper[i]:
            violations[i] = values[i] - upper[i]
        elif values[i] < lower[i]:
            violations[i] = values[i] - lower[i]
    for k in range(solved if status == STATUS_OPTIMAL else 0):
        final = norm(violations[ends[k] : ends[k + 1]])
        scale = 0.0
        for i in range(ends[k], ends[k + 1]):
            scale += max(problem.row_norm[i], 1.0) ** 2
        allowed = DEGRADATION_TOLERANCE * (level_norms[k] + np.sqrt(scale))
        if final > level_norms[k] + allowed:
            status = STATUS_DEGRADED
            break
    return status
