"""The stages of one level's search (:func:`dynstack.hqp._hcod_kernels.solve_hierarchy`).

Each stage is inlined into the driver (``inline='always'``: one compiled function, the
structures of :mod:`dynstack.hqp._solver_state` kept in registers, no call cost), in the
order of a pass: :func:`start_level` (and its warm guess), :func:`working_set`,
:func:`null_basis`, :func:`hard_rows`, :func:`search_direction`, :func:`warm_trial`,
:func:`ratio_test_and_step`, :func:`dual_check`; at the level's end
:func:`record_level` and :func:`level_fix`. A stage that changes a state structure
returns the new one; the arrays of the :class:`~dynstack.hqp._solver_state.Workspace`
are changed in place.
"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import (apply_q_in_place, apply_qt_in_place,
                                      apply_reflectors_right, axpy, dot, norm, pivoted_lq,
                                      rows_times, solve_lower, solve_lower_transposed,
                                      workspace_matrix)
from dynstack.hqp._factor_kernels import (basis_times_null, damped_least_squares, from_x,
                                          independent_hard_rows, min_norm_least_squares, to_x,
                                          trailing_columns)
from dynstack.hqp._solver_state import (STATUS_ITERATION_LIMIT, STATUS_OPTIMAL, Basis,
                                        Counters, HardRows, Level, SoftFactor, Step,
                                        WorkingSet, with_previous)
from dynstack.hqp._update_kernels import (start_updated_factor, update_level_factor,
                                          updated_hard_gradient, updated_moving_rows_times,
                                          updated_step)
from dynstack.hqp._working_set_kernels import (AT_LOWER, AT_UPPER, EQUALITY, FIXED, HARD,
                                               INACTIVE, drop_rows_off_bound, guess_sides,
                                               hard_candidates, moving_rows_times,
                                               squared_violation, target_violated_rows)

DIRECTION_THRESHOLD = 1e-12
"""|a_i p| below this × ||a_i|| ||p|| means the step does not move row i (it cannot block)."""


ROUNDOFF = 1e-13
"""A soft row of the working set leaves it when its residual has the wrong sign beyond
this × ||a_i|| (1 + ||x||∞), a bound on the round-off of a_i x (about 500 eps): its pull
on the optimum is r_i ||a_i||, which matters however small r_i is next to the primal
tolerance on badly scaled rows."""


UPDATE_AFTER_STEPS = 1
"""After this many active-set changes in a level, its hard rows' factor is updated rather
than refactored (:mod:`dynstack.hqp._update_kernels`); a warm trial's passes do not
count."""


@njit(inline="always")
def count_change(counters, max_iterations):
    """One more active-set change; the status turns ITERATION_LIMIT at the cap."""
    iterations = counters.iterations + 1
    status = STATUS_ITERATION_LIMIT if iterations >= max_iterations else counters.status
    return Counters(iterations, counters.trial_failures, status, counters.released)


@njit(inline="always")
def start_level(problem, settings, ws, warm_activity, use_warm, k, counters, h):
    """Level k's rows, their values Ax from x, and its first working set: the warm guess
    without the rows x is off (trial 2), the whole guess (1), or the rows x violates
    (0, the primal search). Returns (level, trial, counters, hard rows: not updating)."""
    A, lower, upper, ends = problem.A, problem.lower, problem.upper, problem.ends
    n_real, m = problem.n_real, A.shape[0]
    norm_level = settings.min_norm and k == n_real
    first = ends[k] if k < n_real else m
    last = ends[k + 1] if k < n_real else m
    ws.late[:] = False
    ws.kept[:] = False
    if last > first:  # rows below the level are not kept current
        rows_times(A, first, last, ws.x, ws.Ax[first:last])
    trial = 0
    side, role = ws.side, ws.role
    if use_warm:
        guess_sides(warm_activity[k], first, last, lower, upper, role, side)
        trial = 1
        if drop_rows_off_bound(side, role, ws.Ax, lower, upper, ws.hard_lower, ws.hard_upper,
                               problem.tolerance, first, last,
                               warm_activity[warm_activity.shape[0] - 1]) > 0:
            trial = 2
    else:
        for i in range(first, last):
            side[i] = EQUALITY if lower[i] == upper[i] else INACTIVE
        target_violated_rows(ws.Ax, lower, upper, problem.tolerance, first, last, side)
    counters = Counters(counters.iterations, counters.trial_failures, counters.status, -1)
    damping = settings.damping[k] ** 2 if k < n_real else 0.0
    return (Level(k, first, last, norm_level, counters.iterations, damping), trial, counters,
            with_previous(h, h.n_previous, False))


@njit(inline="always")
def working_set(problem, ws, level, trial, h):
    """The pass's soft rows S (their targets into ``ws.target``) and its hard candidates
    (into ``ws.candidates``; a warm trial lists the last factorisation's first)."""
    lower, upper, side = problem.lower, problem.upper, ws.side
    n_soft = 0
    soft_scale = 1.0
    for i in range(level.first, level.last):
        if side[i] != INACTIVE:
            ws.soft[n_soft] = i
            ws.target[n_soft] = lower[i] if side[i] == AT_LOWER else upper[i]
            soft_scale = max(soft_scale, problem.row_norm[i])
            n_soft += 1
    count = hard_candidates(ws.role, side, ws.late, level.first, ws.previous_candidates,
                            h.n_previous if trial > 0 else 0, ws.listed, ws.candidates)
    return WorkingSet(ws.soft[:n_soft], soft_scale, count)


@njit(inline="always")
def null_basis(problem, ws, level, rows, passes, trial, basis, h):
    """Z_eff formed (Z ← Z Q_p[:, pending_rank:], one blocked product) when the pending
    reflectors would be applied to many rows: at least n/2 here, or here and in the next
    level (unless that one is larger: it forms Z_eff itself), or on a second pass. Not on
    a warm trial of the last level (its one step projects its rows only). Returns
    (basis, hard rows)."""
    k, ends, n_real, n = level.k, problem.ends, problem.n_real, problem.A.shape[1]
    rows_now = rows.S.shape[0] + rows.count
    next_rows = ends[k + 2] - ends[k + 1] if k + 2 < ends.shape[0] else 0
    if basis.pending_rank > 0 and (passes > 1 or (k < n_real - 1 or trial == 0) and (
            2 * rows_now >= n or (rows_now >= next_rows
                                  and 2 * (rows_now + next_rows) >= n))):
        z_current = 1 - basis.z_current
        Z = basis_times_null(basis.Z, basis.identity, basis.pending_V, basis.pending_beta,
                             basis.pending_rank, ws.Z_buffers[z_current], ws.wy_scratch)
        basis = Basis(Z, False, z_current, workspace_matrix(ws.pending_V, 0, Z.shape[1]),
                      ws.pending_beta[:0], 0)
        h = with_previous(h, 0, h.updating)  # a new basis: nothing factored on it yet
    return basis, h


@njit(inline="always")
def hard_rows(problem, settings, ws, level, rows, counters, basis, h):
    """The factor of the pass's hard rows: refactored (:func:`independent_hard_rows`,
    reusing the leading rows of the last call on the same basis), or, from the level's
    first change on with at least ``update_min_hard_rows`` candidates, updated
    (:func:`update_level_factor`). Candidates not factored (their projection depends on
    the factored ones) are *passive*: they stay in the working set with no multiplier."""
    A, Z, count, first = problem.A, basis.Z, rows.count, level.first
    hard, W, V, beta = h.hard, h.W, h.V, h.beta
    updating, n_factored, n_projected = h.updating, h.n_factored, h.n_projected
    n_previous, n_previous_kept = h.n_previous, h.n_previous_kept
    if (not updating and counters.iterations - level.start >= UPDATE_AFTER_STEPS
            and count >= settings.update_min_hard_rows and level.damping == 0.0):
        # starts from the last step's factor; the Z_eff that step used is formed
        # (null_basis: a second pass)
        updating = True
        n_factored = start_updated_factor(
            Z, basis.identity, hard, W, V, beta, ws.passive, first, ws.sides, ws.ints,
            ws.update_floats, A.shape[0], ws.wy_scratch,
        )
        n_projected = -1  # the soft rows are projected by the first update
    if updating:
        n_factored, n_projected, hard, W = update_level_factor(
            A, ws.role, ws.side, rows.S, ws.candidates, count, first, n_factored,
            n_projected, Z.shape[1], problem.row_norm, settings.rank_threshold, ws.passive,
            ws.rows, ws.sides, ws.ints, ws.update_floats,
        )
    else:
        if count == 0:
            hard = ws.candidates[:0]
        else:
            hard, W, V, beta, n_previous = independent_hard_rows(
                A, Z, basis.identity, basis.pending_V, basis.pending_beta,
                basis.pending_rank, ws.candidates, count, problem.row_norm,
                settings.rank_threshold, ws.hard_W, ws.hard_V, ws.hard_beta, ws.kept_rows,
                ws.rows, ws.projected, ws.previous_candidates, n_previous, n_previous_kept,
            )
            n_previous_kept = hard.shape[0]
        passive = ws.passive
        passive[:first] = False
        for c in range(count):
            passive[ws.candidates[c]] = True
        for c in range(hard.shape[0]):
            passive[hard[c]] = False
    return HardRows(hard, W, V, beta, updating, n_factored, n_projected, n_previous,
                    n_previous_kept)


@njit(inline="always")
def hard_offset(problem, ws, basis, h):
    """The gap of each hard row to its bound (``ws.gap``; 0 within the tolerance) and, on
    the refactoring path, the offset q with (A_H Z_eff) q = gap, q = Z_eff Q [u; 0] (the
    whole move onto a warm guess; ~0 once x sits on the bounds). Returns
    (offset, any gap)."""
    hard, n_hard, Z = h.hard, h.hard.shape[0], basis.Z
    offset = ws.zero_p
    any_gap = False
    if n_hard > 0:
        gap = ws.gap[:n_hard]
        for c in range(n_hard):
            i = hard[c]
            bound = ws.hard_upper[i] if ws.side[i] == AT_UPPER else ws.hard_lower[i]
            gap[c] = 0.0
            if abs(bound - ws.Ax[i]) > problem.tolerance[i]:
                gap[c] = bound - ws.Ax[i]
                any_gap = True
        if any_gap and not h.updating:
            z = ws.z[: Z.shape[1] - basis.pending_rank]
            z[:] = 0.0
            solve_lower(h.W, n_hard, gap, z)
            apply_q_in_place(h.V, h.beta, n_hard, z)
            offset = to_x(Z, basis.identity, basis.pending_V, basis.pending_beta,
                          basis.pending_rank, z, ws.scratch, ws.offset)
    return offset, any_gap


@njit(inline="always")
def min_norm_step(ws, basis, h, offset):
    """The min-norm level's step (rows I x = 0): p = offset - B Bᵀ (x + offset), B = Z_eff
    Q[:, n_hard:] with orthonormal columns (G⁺ t = Bᵀ t with t = -x)."""
    Z, n_hard, n = basis.Z, h.hard.shape[0], ws.x.shape[0]
    V_p, beta_p, rank_p = basis.pending_V, basis.pending_beta, basis.pending_rank
    w = projected_start(ws, basis, h, offset)
    if n_hard == 0:  # the offset is 0
        p = to_x(Z, basis.identity, V_p, beta_p, rank_p, w, ws.scratch, ws.p)
        for q in range(n):
            p[q] = -p[q]
    else:
        w[:n_hard] = 0.0
        apply_q_in_place(h.V, h.beta, n_hard, w)
        p = to_x(Z, basis.identity, V_p, beta_p, rank_p, w, ws.scratch, ws.p)
        for q in range(n):
            p[q] = offset[q] - p[q]
    return p


@njit(inline="always")
def projected_start(ws, basis, h, offset):
    """Q_hᵀ Z_effᵀ (x + offset): the step's origin in the coordinates of the hard rows'
    factor on Z_eff, whose entries from n_hard on are Bᵀ (x + offset), B = Z_eff
    Q_h[:, n_hard:] (the min-norm level's pull, and a damped level's, towards x = 0)."""
    for q in range(ws.x.shape[0]):
        ws.shifted[q] = ws.x[q] + offset[q]
    w = from_x(basis.Z, basis.identity, basis.pending_V, basis.pending_beta,
               basis.pending_rank, ws.shifted, ws.from_x)
    if h.hard.shape[0] > 0:
        apply_qt_in_place(h.V, h.beta, h.hard.shape[0], w)
    return w


@njit(inline="always")
def soft_step(problem, settings, ws, level, rows, basis, h, offset, any_gap, soft):
    """The eHQP step of the soft rows: p = offset + B y, y = argmin ||G y - t|| of min
    norm, G = A_S B, t = b_S - A_S (x + offset), B = Z_eff Q_h[:, n_hard:] (never formed:
    G is A_S Z_eff through the hard rows' reflectors). Keeps A_S Z_eff for the level's fix
    when there are hard rows and a fix follows. Returns (p, soft factor)."""
    A, S, n, Z = problem.A, rows.S, problem.A.shape[1], basis.Z
    n_soft, n_hard, identity = S.shape[0], h.hard.shape[0], basis.identity
    kept_projection = 0
    A_S = workspace_matrix(ws.rows, n_soft, n)
    t = ws.t[:n_soft]
    for c in range(n_soft):
        A_S[c] = A[S[c]]
        t[c] = ws.target[c] - ws.Ax[S[c]]
        if any_gap:  # else the offset is 0
            t[c] -= dot(A_S[c], offset)
    # G = A_S B, moved between the two row buffers
    in_rows = identity
    if identity:
        G = A_S  # factored in place: A_S is not needed any more
    else:
        G = workspace_matrix(ws.projected, n_soft, Z.shape[1])
        np.dot(A_S, Z, G)
    if basis.pending_rank > 0:
        apply_reflectors_right(G, basis.pending_V, basis.pending_beta, basis.pending_rank)
        G = trailing_columns(G, basis.pending_rank, ws.projected if in_rows else ws.rows)
        in_rows = not in_rows
    if n_hard > 0:
        if level.k < problem.n_levels - 1:
            saved = workspace_matrix(ws.kept_projection, n_soft, G.shape[1])
            saved[:, :] = G
            kept_projection = n_soft
        apply_reflectors_right(G, h.V, h.beta, n_hard)
        G = trailing_columns(G, n_hard, ws.projected if in_rows else ws.rows)
    V_p, beta_p, rank_p = basis.pending_V, basis.pending_beta, basis.pending_rank
    if level.damping > 0.0:
        y, soft_V, soft_beta, soft_rank = damped_least_squares(
            G, t, projected_start(ws, basis, h, offset)[n_hard:], level.damping, rows.soft_scale,
            settings.rank_threshold, ws.soft_V, ws.soft_beta, ws.y, ws.perm, ws.ls_scratch,
            ws.T,
        )
    else:
        y, soft_V, soft_beta, soft_rank = min_norm_least_squares(
            G, t, rows.soft_scale, settings.rank_threshold, ws.soft_V, ws.soft_beta, ws.y,
            ws.perm, ws.ls_scratch, ws.T,
        )
    if n_hard == 0:
        p = to_x(Z, identity, V_p, beta_p, rank_p, y, ws.scratch, ws.p)
    else:
        z = ws.z[: Z.shape[1] - rank_p]
        z[:n_hard] = 0.0
        z[n_hard:] = y
        apply_q_in_place(h.V, h.beta, n_hard, z)
        p = to_x(Z, identity, V_p, beta_p, rank_p, z, ws.scratch, ws.p)
        for q in range(n):
            p[q] += offset[q]
    return p, SoftFactor(soft_V, soft_beta, soft_rank, n_hard == 0, kept_projection)


@njit(inline="always")
def search_direction(problem, settings, ws, level, rows, basis, h, soft):
    """The pass's step onto its working set (updated factor, min-norm level, no soft row,
    or :func:`soft_step`) and the products a_i p of the rows that move. Returns
    (step, soft factor: not reusable unless :func:`soft_step` made it so)."""
    A, first, last = problem.A, level.first, level.last
    n_soft, n_hard = rows.S.shape[0], h.hard.shape[0]
    offset, any_gap = hard_offset(problem, ws, basis, h)
    soft = SoftFactor(soft.V, soft.beta, soft.rank, False, 0)
    moving = True
    if h.updating:
        p, offset = updated_step(
            ws.update_floats, basis.Z.shape[1], A, rows.S, ws.target, ws.Ax, ws.x,
            ws.gap[:n_hard], any_gap, h.W, level.norm_level, rows.soft_scale,
            settings.rank_threshold, ws.z, ws.shifted, ws.from_x, ws.t, ws.projected,
            ws.soft_V, ws.soft_beta, ws.y, ws.perm, ws.ls_scratch, ws.T, ws.p, ws.offset,
        )
        moving = level.norm_level or n_soft > 0 or any_gap
    elif level.norm_level or (n_soft == 0 and level.damping > 0.0):
        p = min_norm_step(ws, basis, h, offset)  # damped, no soft row: argmin ||x + p||
    elif n_soft == 0:
        p = offset  # min-norm solution of no row: y = 0
        moving = any_gap
    else:
        p, soft = soft_step(problem, settings, ws, level, rows, basis, h, offset, any_gap,
                            soft)
    if moving and h.updating:
        Ap = updated_moving_rows_times(A, first, last, ws.role, ws.sides[2], ws.side,
                                       ws.hard_lower, ws.hard_upper, ws.Ax,
                                       problem.tolerance, p, ws.Ap)
        p_norm = norm(p)
    elif moving:
        Ap = moving_rows_times(A, first, last, ws.role, p, ws.Ap)
        p_norm = norm(p)
    else:
        Ap = ws.zero_Ap[:last]
        p_norm = 0.0
    return Step(p, Ap, p_norm), soft


@njit(inline="always")
def warm_trial(problem, ws, warm_activity, level, step, trial, counters):
    """A warm guess is accepted if its step keeps the rows outside the working set in
    their intervals (the dual check still verifies it); else the whole guess is tried
    (trial 2 → 1), else the primal search goes on from x with the rows x violates and the
    hard rows x is on. Returns (trial: now 0 or 1, counters, accepted)."""
    lower, upper, side, role = problem.lower, problem.upper, ws.side, ws.role
    first, last, Ax, Ap = level.first, level.last, ws.Ax, step.Ap
    feasible = True
    for i in range(last):
        if (side[i] != INACTIVE and not ws.passive[i]) or (i < first and role[i] != HARD):
            continue
        lo = ws.hard_lower[i] if i < first else lower[i]
        up = ws.hard_upper[i] if i < first else upper[i]
        value = Ax[i] + Ap[i]
        if value > up + problem.tolerance[i] or value < lo - problem.tolerance[i]:
            feasible = False
            break
    if not feasible and trial == 2:
        guess_sides(warm_activity[level.k], first, last, lower, upper, role, side)
        return 1, counters, False
    if not feasible:
        target_violated_rows(Ax, lower, upper, problem.tolerance, first, last, side)
        for i in range(first):
            if role[i] == HARD and side[i] != INACTIVE:
                bound = ws.hard_upper[i] if side[i] == AT_UPPER else ws.hard_lower[i]
                if abs(Ax[i] - bound) > problem.tolerance[i]:
                    side[i] = INACTIVE
        counters = Counters(counters.iterations, counters.trial_failures + 1,
                            counters.status, counters.released)
        return 0, counters, False
    return 0, counters, True


@njit(inline="always")
def ratio_test_and_step(problem, settings, ws, level, step, accepted, counters):
    """The longest step α ≤ 1 that keeps the rows outside the working set (and the passive
    ones off their bound) in their intervals; x and Ax move by α p. A blocking row joins
    the working set at the bound it hits (one change counted); a released row blocking
    at a zero step again is factored after the others (*late*), and *kept* for the level
    the second time (its multiplier, computed without the passive rows, cycled). An
    accepted warm trial takes the full step. Returns (counters, blocked)."""
    first, last, side, passive = level.first, level.last, ws.side, ws.passive
    Ax, Ap, p, p_norm = ws.Ax, step.Ap, step.p, step.p_norm
    alpha = 1.0
    blocking = -1
    blocking_side = INACTIVE
    for i in range(0 if accepted or p_norm == 0.0 else last):
        if (side[i] != INACTIVE and not passive[i]) or (i < first and ws.role[i] != HARD):
            continue
        lo = ws.hard_lower[i] if i < first else problem.lower[i]
        up = ws.hard_upper[i] if i < first else problem.upper[i]
        d = Ap[i]
        if abs(d) <= DIRECTION_THRESHOLD * problem.row_norm[i] * p_norm:
            continue
        if d > 0.0 and up < np.inf:
            if passive[i] and Ax[i] >= up - problem.tolerance[i]:
                continue  # held at its bound by the rows it depends on
            step_length = max((up - Ax[i]) / d, 0.0)
            if step_length < alpha:
                alpha, blocking, blocking_side = step_length, i, AT_UPPER
        elif d < 0.0 and lo > -np.inf:
            if passive[i] and Ax[i] <= lo + problem.tolerance[i]:
                continue
            step_length = max((lo - Ax[i]) / d, 0.0)
            if step_length < alpha:
                alpha, blocking, blocking_side = step_length, i, AT_LOWER
    if blocking >= 0:
        axpy(alpha, p, ws.x)
        axpy(alpha, Ap, Ax[:last])
        side[blocking] = blocking_side
        if blocking == counters.released and alpha == 0.0:
            if ws.late[blocking]:
                ws.kept[blocking] = True
            ws.late[blocking] = True
        counters = Counters(counters.iterations, counters.trial_failures, counters.status,
                            -1)
        return count_change(counters, settings.max_iterations), True
    if p_norm > 0.0:
        axpy(1.0, p, ws.x)
        axpy(1.0, Ap, Ax[:last])
    return counters, False


@njit(inline="always")
def release_soft_rows(problem, ws, rows):
    """After a full step: a soft row held at a bound whose residual (its multiplier) has
    the wrong sign beyond :data:`ROUNDOFF` leaves S (or moves to the other bound if it
    crossed the interval); the test is on a value recomputed from x. Returns whether one
    did."""
    A, lower, upper, S, side, Ax, x = (problem.A, problem.lower, problem.upper, rows.S,
                                       ws.side, ws.Ax, ws.x)
    changed = False
    x_scale = 1.0
    for j in range(x.shape[0]):
        x_scale = max(x_scale, 1.0 + abs(x[j]))
    for c in range(S.shape[0]):
        i = S[c]
        slack = ROUNDOFF * problem.row_norm[i] * x_scale
        if side[i] == AT_UPPER and Ax[i] - upper[i] < -slack:
            value = dot(A[i], x)
            if value - upper[i] < -slack:
                Ax[i] = value
                side[i] = AT_LOWER if value < lower[i] - problem.tolerance[i] else INACTIVE
                changed = True
        elif side[i] == AT_LOWER and Ax[i] - lower[i] > slack:
            value = dot(A[i], x)
            if value - lower[i] > slack:
                Ax[i] = value
                side[i] = AT_UPPER if value > upper[i] + problem.tolerance[i] else INACTIVE
                changed = True
    return changed


@njit(inline="always")
def dual_check(problem, settings, ws, level, rows, basis, h, counters):
    """The optimality check after a full step: soft rows with a wrong-signed residual leave
    (:func:`release_soft_rows`); else the hard row of most wrong-signed multiplier μ,
    (A_H Z_eff)ᵀ μ = -Z_effᵀ gradient (gradient Σ_S (a_i x - b_i) a_iᵀ, or x on the
    min-norm level; a damped level adds λ² x), beyond ``dual_tolerance`` (1 + ||gradient||)
    and not kept, leaves H.
    A change is counted. Returns (counters, changed)."""
    changed = release_soft_rows(problem, ws, rows)
    n_hard, S, hard = h.hard.shape[0], rows.S, h.hard
    released = counters.released
    if not changed and n_hard > 0 and (S.shape[0] > 0 or level.norm_level
                                         or level.damping > 0.0):
        gradient = ws.gradient
        if level.norm_level:
            gradient[:] = ws.x
        else:
            gradient[:] = 0.0
            for c in range(S.shape[0]):
                axpy(ws.Ax[S[c]] - ws.target[c], problem.A[S[c]], gradient)
            if level.damping > 0.0:
                axpy(level.damping, ws.x, gradient)
        # R_h μ = -(Z_eff Q_h[:, :n_hard])ᵀ gradient
        Z = basis.Z
        if h.updating:
            projected = updated_hard_gradient(ws.update_floats, problem.A.shape[0],
                                              Z.shape[1], n_hard, gradient, ws.from_x)
        else:
            projected = from_x(Z, basis.identity, basis.pending_V, basis.pending_beta,
                               basis.pending_rank, gradient, ws.from_x)
            apply_qt_in_place(h.V, h.beta, n_hard, projected)
        mu = ws.mu[:n_hard]
        for c in range(n_hard):
            mu[c] = -projected[c]
        solve_lower_transposed(h.W, n_hard, mu)
        threshold = settings.dual_tolerance * (1.0 + norm(gradient))
        worst = -1
        worst_value = threshold
        for c in range(n_hard):
            wrongness = -ws.side[hard[c]] * mu[c]
            if wrongness > worst_value and not ws.kept[hard[c]]:
                worst, worst_value = hard[c], wrongness
        released = -1
        if worst >= 0:
            ws.side[worst] = INACTIVE
            released = worst
            changed = True
    counters = Counters(counters.iterations, counters.trial_failures, counters.status,
                        released)
    if changed:
        counters = count_change(counters, settings.max_iterations)
    return counters, changed


@njit(inline="always")
def record_level(problem, ws, level, activity, level_norms, counters, solved):
    """The level's working set into ``activity[k]`` (the next call's warm start), its
    optimum into ``level_norms[k]`` if it was solved. Returns the levels solved."""
    k, last = level.k, level.last
    for i in range(last):
        if ws.role[i] != FIXED:
            activity[k, i] = ws.side[i]
    if counters.status == STATUS_OPTIMAL and k < problem.n_real:
        level_norms[k] = np.sqrt(squared_violation(ws.Ax, problem.lower, problem.upper,
                                                   level.first, last))
        solved = k + 1
    return solved


@njit(inline="always")
def pin_level_rows(problem, ws, level):
    """The level's rows at its optimum: equalities and rows violated beyond the tolerance
    while in the working set are *fixed* (listed in ``ws.candidates``), the others become
    hard rows in [min(l_i, a_i x), max(u_i, a_i x)]. Returns (fixed rows, their scale
    max(1, max ||a_i||))."""
    lower, upper, Ax, side, role = problem.lower, problem.upper, ws.Ax, ws.side, ws.role
    n_fixed = 0
    fixed_scale = 1.0
    for i in range(level.first, level.last):
        violation = 0.0
        if Ax[i] > upper[i]:
            violation = Ax[i] - upper[i]
        elif Ax[i] < lower[i]:
            violation = Ax[i] - lower[i]
        if side[i] == EQUALITY or (side[i] != INACTIVE and abs(violation) > problem.tolerance[i]):
            role[i] = FIXED
            side[i] = INACTIVE
            ws.candidates[n_fixed] = i
            fixed_scale = max(fixed_scale, problem.row_norm[i])
            n_fixed += 1
        else:
            role[i] = HARD
            ws.hard_lower[i] = min(lower[i], Ax[i])
            ws.hard_upper[i] = max(upper[i], Ax[i])
    return n_fixed, fixed_scale


@njit(inline="always")
def level_fix(problem, settings, ws, level, rows, soft, basis, h):
    """The fix after a level: Z_eff ← Z_eff ker(A_F Z_eff) for its fixed rows F
    (:func:`pin_level_rows`), from the last pass's soft factor when F = S and that pass
    had no hard row, or from A_S Z_eff kept by it, else from the rows projected afresh.
    The fix's reflectors join the pending ones (Z is formed by :func:`null_basis`).
    Returns (basis, hard rows)."""
    A, n = problem.A, problem.A.shape[1]
    Z, identity = basis.Z, basis.identity
    pending_V, pending_beta, pending_rank = (basis.pending_V, basis.pending_beta,
                                             basis.pending_rank)
    n_fixed, fixed_scale = pin_level_rows(problem, ws, level)
    S, candidates = rows.S, ws.candidates
    fixed_are_soft = n_fixed == S.shape[0]  # the fixed rows are the last step's S
    if fixed_are_soft:
        for c in range(n_fixed):
            if candidates[c] != S[c]:
                fixed_are_soft = False
                break
    fix_rank = 0
    if soft.reusable and fixed_are_soft:
        fix_V, fix_beta, fix_rank = soft.V, soft.beta, soft.rank
    elif n_fixed > 0 and Z.shape[1] > pending_rank:
        if fixed_are_soft and soft.kept_projection == n_fixed:
            # on the same basis: Z_eff changes only at the start of a pass
            projected_rows = workspace_matrix(ws.kept_projection, n_fixed,
                                              Z.shape[1] - pending_rank)
        else:
            fixed_rows = workspace_matrix(ws.rows, n_fixed, n)
            for c in range(n_fixed):
                fixed_rows[c] = A[candidates[c]]
            projected_rows = fixed_rows
            if not identity:
                projected_rows = workspace_matrix(ws.projected, n_fixed, Z.shape[1])
                np.dot(fixed_rows, Z, projected_rows)
            if pending_rank > 0:
                apply_reflectors_right(projected_rows, pending_V, pending_beta, pending_rank)
                projected_rows = trailing_columns(projected_rows, pending_rank,
                                                  ws.projected if identity else ws.rows)
        ls_scratch = ws.ls_scratch
        _, fix_V, fix_beta, _, fix_rank = pivoted_lq(
            projected_rows, fixed_scale, settings.rank_threshold, ws.fix_V, ws.fix_beta,
            ws.perm, ls_scratch[0], ls_scratch[1], ws.T, ls_scratch[2],
        )
    if fix_rank > 0:
        pending_V = workspace_matrix(ws.pending_V, pending_rank + fix_rank, Z.shape[1])
        for j in range(fix_rank):
            row = pending_rank + j
            pending_V[row, row:] = fix_V[j, j:]
            ws.pending_beta[row] = fix_beta[j]
        pending_rank += fix_rank
        basis = Basis(Z, identity, basis.z_current, pending_V,
                      ws.pending_beta[:pending_rank], pending_rank)
        h = with_previous(h, 0, h.updating)
    return basis, h
