"""DRIVER DOCSTRING PLACEHOLDER"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import (apply_q_in_place, apply_qt_in_place,
                                      apply_reflectors_right, axpy, dot, pivoted_lq,
                                      rows_times, solve_lower, solve_lower_transposed,
                                      unmanaged, workspace_matrix)
from dynstack.hqp._factor_kernels import (basis_times_null, from_x, independent_hard_rows,
                                          min_norm_least_squares, to_x, trailing_columns)
from dynstack.hqp._update_kernels import (start_updated_factor, update_level_factor,
                                          updated_hard_gradient, updated_moving_rows_times,
                                          updated_step)
from dynstack.hqp._working_set_kernels import (AT_LOWER, AT_UPPER, EQUALITY, FIXED, HARD,
                                               INACTIVE, drop_rows_off_bound, guess_sides,
                                               hard_candidates, moving_rows_times,
                                               squared_violation, target_violated_rows)


STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
STATUS_NUMERICAL_FAILURE = 2


STATUS_DEGRADED = 3
"""A level's final violation is worse than its optimum (see :data:`DEGRADATION_TOLERANCE`)."""


DEGRADATION_TOLERANCE = 1e-6
"""The final check of :func:`solve_hierarchy`: level k's violation norm at the returned x may
exceed the optimum found at its own level by at most this × (that optimum + the rows'
scale, sqrt(Σ_i max(||a_i||, 1)²)), else the status is :data:`STATUS_DEGRADED`. The lower
levels keep a level's rows in their intervals up to the feasibility tolerance
(1e-10 max(||a_i||, 1)), so a sound solve stays far below it. It
catches a search that lost a higher level (one arm_step problem, 206 rows on 50 columns:
hard rows found dependent just below the rank threshold drifted off their bounds in the
min-norm level, the factor then moved x back through its tiny diagonal, and the force
level ended 9e11 off its optimum with the status OPTIMAL;
``tests/hqp/test_degraded_level.py``)."""


DIRECTION_THRESHOLD = 1e-12
"""|a_i p| below this × ||a_i|| ||p|| means the step does not move row i (it cannot block)."""


ROUNDOFF = 1e-13
"""A soft row of the working set leaves it when its residual has the wrong sign beyond
this × ||a_i|| (1 + ||x||∞), a bound on the round-off of a_i x (about 500 eps). The
primal tolerance (1e-10 ||a_i||) was used before: on rows scaled 1e-3..1e3 a row kept
with a wrong-signed residual below it pulled the optimum off by factors of 3 to 12."""


UPDATE_AFTER_STEPS = 1
"""After this many active-set changes in a level, its hard rows' factor is updated rather
than refactored (module docstring); the passes of a warm start's trials do not count."""


UPDATE_MIN_HARD_ROWS = 8
"""... and only if the level has at least this many hard rows in its working set (the
default of :func:`solve_hierarchy`'s ``update_min_hard_rows``): the switch (C = Z Q
formed, the soft rows projected on it) costs about one refactorisation, more than the
updates save on a few hard rows (waist RED, cold, updating from any size: the last level,
2 hard rows and 32 soft ones, took the p90 from 74 to 90 µs)."""


M_VECTORS = 13
"""Float vectors of m entries in the workspace (see :func:`carve_floats`)."""


N_VECTORS = 15
"""Float vectors of n entries."""


MN_MATRICES = 4
"""Flat matrices of m n entries: rows of A (A_S, hard or fixed rows), their projection,
the transposed block of :func:`full_column_rank_least_squares`, the soft rows' projection
on Z_eff kept for the level's fix (:func:`solve_hierarchy`)."""


NN_MATRICES = 10
"""Flat matrices of n² entries: Z and the next Z, reflectors of the soft, fixed and hard
rows, W of the hard rows, the pending reflectors, the 3 scratch blocks of
:func:`basis_times_null`."""


UPDATE_FLOATS_N = 3
"""The updated factor's workspace (:func:`updated_factor_views`), after the others: two n²
matrices (the basis C, the triangle L), an m n one (the soft rows projected on C) and this
many n-vectors."""


INT_VECTORS = 7
"""int64 vectors of m entries: candidates, soft rows, pivoted-LQ permutation, kept rows,
the order of the updated factor's rows, the soft rows it has projected, the candidates of
the last refactorisation of the hard rows (:func:`independent_hard_rows`)."""


SIDE_VECTORS = 3
"""int8 vectors of m entries: role, side, state in the updated factor."""


FLAG_VECTORS = 4
"""bool vectors of m entries: passive, late, kept (the anti-cycling flags), the scratch
flags of :func:`hard_candidates`."""


def make_workspace(m, n):
    """The working arrays of :func:`solve_hierarchy` for an (m, n) problem: allocated once
    and reused by every call of that shape (the kernel allocates nothing). Returns
    (floats, ints, sides, flags)."""
    floats = np.empty(M_VECTORS * m + N_VECTORS * n + MN_MATRICES * m * n + NN_MATRICES * n * n
                      + UPDATE_FLOATS_N * n + m * n + 2 * n * n)
    return (floats, np.empty((INT_VECTORS, m), dtype=np.int64),
            np.empty((SIDE_VECTORS, m), dtype=np.int8), np.empty((FLAG_VECTORS, m), dtype=np.bool_))


@njit(cache=True)
def carve_floats(floats, m, n):
    """Views (m vectors, n vectors, m n matrices, n² matrices, and the flat workspace of the
    updated factor, carved by :func:`updated_factor_views`) of the flat float workspace."""
    start = 0
    vectors_m = floats[: M_VECTORS * m].reshape((M_VECTORS, m))
    start += M_VECTORS * m
    vectors_n = floats[start : start + N_VECTORS * n].reshape((N_VECTORS, n))
    start += N_VECTORS * n
    matrices_mn = floats[start : start + MN_MATRICES * m * n].reshape((MN_MATRICES, m * n))
    start += MN_MATRICES * m * n
    matrices_nn = floats[start : start + NN_MATRICES * n * n].reshape((NN_MATRICES, n * n))
    start += NN_MATRICES * n * n
    update_floats = floats[start:]
    return vectors_m, vectors_n, matrices_mn, matrices_nn, update_floats


@njit(cache=True)
def default_iteration_cap(m, n):
    """The default cap on a solve's active-set changes, for m rows and n columns."""
    return 10 * (m + n) + 100


@njit(cache=True)
def warm_iteration_budget(max_iterations, m, n, warm_budget):
    """The changes a warm-started solve may take (``warm_budget`` (m + n), at most the
    cap) before it restarts cold with what is left."""
    return min(max_iterations, int(warm_budget) * (m + n))


@njit(cache=True)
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
    than m never). ``floats, ints, sides, flags``: the workspace of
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
    n_real = ends.shape[0] - 1
    n_levels = n_real + 1 if min_norm else n_real
    # the caller's arrays, alive during the call, as unmanaged views (:func:`unmanaged`)
    A, lower, upper, ends = unmanaged(A), unmanaged(lower), unmanaged(upper), unmanaged(ends)
    warm_activity, x, violations = unmanaged(warm_activity), unmanaged(x), unmanaged(violations)
    activity, level_norms = unmanaged(activity), unmanaged(level_norms)
    floats, ints = unmanaged(floats), unmanaged(ints)
    sides, flags = unmanaged(sides), unmanaged(flags)
    vectors_m, vectors_n, matrices_mn, matrices_nn, update_floats = carve_floats(floats, m, n)
    row_norm, tolerance, Ax = vectors_m[0], vectors_m[1], vectors_m[2]
    hard_lower, hard_upper = vectors_m[3], vectors_m[4]
    target, t_buffer, Ap_buffer, zero_Ap = vectors_m[5], vectors_m[6], vectors_m[7], vectors_m[8]
    ls_scratch = vectors_m[9:13]  # of min_norm_least_squares
    p_buffer, offset_buffer, zero_p, y_buffer = vectors_n[0], vectors_n[1], vectors_n[2], vectors_n[3]
    z_buffer, scratch, from_buffer = vectors_n[4], vectors_n[5], vectors_n[6]
    shifted, gradient, mu_buffer, gap_buffer = vectors_n[7], vectors_n[8], vectors_n[9], vectors_n[10]
    soft_beta_buffer, fix_beta_buffer, hard_beta_buffer = vectors_n[11], vectors_n[12], vectors_n[13]
    pending_beta_buffer = vectors_n[14]
    rows_buffer, projected_buffer, T_buffer = matrices_mn[0], matrices_mn[1], matrices_mn[2]
    kept_projection_buffer = matrices_mn[3]
    z_buffers = (matrices_nn[0], matrices_nn[1])
    soft_V_buffer, fix_V_buffer = matrices_nn[2], matrices_nn[3]
    hard_W_buffer, hard_V_buffer, pending_V_buffer = matrices_nn[4], matrices_nn[5], matrices_nn[6]
    wy_scratch = matrices_nn[7:10]
    candidates, soft, perm_buffer, kept_buffer = ints[0], ints[1], ints[2], ints[3]
    previous_candidates = ints[6]
    role, side = sides[0], sides[1]
    passive, late, kept, listed = flags[0], flags[1], flags[2], flags[3]

    for i in range(m):
        row_norm[i] = np.sqrt(dot(A[i], A[i]))
        tolerance[i] = feasibility_tolerance * max(row_norm[i], 1.0)
    x[:] = 0.0
    Ax[:] = 0.0
    zero_Ap[:] = 0.0
    zero_p[:] = 0.0
    z_current = 0
    Z = workspace_matrix(z_buffers[0], n, n)  # not filled: read only once formed (identity False)
    identity = True  # Z is still I (no fix formed yet): products with it skipped
    role[:] = 0
    side[:] = 0
    hard_lower[:] = lower
    hard_upper[:] = upper
    activity[:] = 0
    iterations = 0
    trial_failures = 0
    status = STATUS_OPTIMAL
    solved = 0  # levels of ends whose optimum is in level_norms
    passive[:] = False
    late[:] = False
    kept[:] = False
    released = -1
    soft_V = workspace_matrix(soft_V_buffer, 0, n)
    soft_beta = soft_beta_buffer[:0]
    soft_rank = 0
    # Z_eff = Z Q_p[:, pending_rank:]: the fixes since Z was last formed, kept as one
    # sequence of reflectors (each fix's acting after the columns of the previous ones)
    pending_V = workspace_matrix(pending_V_buffer, 0, n)
    pending_beta = pending_beta_buffer[:0]
    pending_rank = 0
    reusable = False
    n_soft = 0
    # the updated factor of the hard rows of a level (module docstring)
    updating = False
    n_factored = 0
    n_projected = 0
    # the hard rows' factor of the last step (independent_hard_rows)
    hard = candidates[:0]
    W_h = workspace_matrix(hard_W_buffer, 0, n)
    V_h = workspace_matrix(hard_V_buffer, 0, n)
    beta_h = hard_beta_buffer[:0]
    # the candidates of the last independent_hard_rows call, factored on the current
    # basis (0: none); its factor's leading rows are reused by the next call (levels
    # without fixed rows, the passes of a level on the refactoring path)
    n_previous = 0
    n_previous_kept = 0

    for k in range(n_levels):
        norm_level = min_norm and k == n_real
        first = ends[k] if k < n_real else m
        last = ends[k + 1] if k < n_real else m
        late[:] = False
        kept[:] = False
        updating = False
        level_start = iterations
        if last > first:  # rows below the level are not kept current
            rows_times(A, first, last, x, Ax[first:last])
        released = -1
        # warm start: trial 2 = the guess without the rows x is off, 1 = the whole
        # guess, 0 = the primal search
        trial = 0
        if use_warm:
            guess_sides(warm_activity[k], first, last, lower, upper, role, side)
            trial = 1
            if drop_rows_off_bound(side, role, Ax, lower, upper, hard_lower, hard_upper,
                                   tolerance, first, last,
                                   warm_activity[warm_activity.shape[0] - 1]) > 0:
                trial = 2
        else:
            for i in range(first, last):
                side[i] = EQUALITY if lower[i] == upper[i] else INACTIVE
            target_violated_rows(Ax, lower, upper, tolerance, first, last, side)

        passes = 0
        while True:
            passes += 1
            kept_projection = 0  # rows of A_S Z_eff this pass keeps for the fix (none yet)
            n_soft = 0
            soft_scale = 1.0
            for i in range(first, last):
                if side[i] != INACTIVE:
                    soft[n_soft] = i
                    target[n_soft] = lower[i] if side[i] == AT_LOWER else upper[i]
                    soft_scale = max(soft_scale, row_norm[i])
                    n_soft += 1
            S = soft[:n_soft]
            count = hard_candidates(role, side, late, first, previous_candidates,
                                    n_previous if trial > 0 else 0, listed, candidates)
            rows_now = n_soft + count
            next_rows = ends[k + 2] - ends[k + 1] if k + 2 < ends.shape[0] else 0
            if pending_rank > 0 and (passes > 1 or (k < n_real - 1 or trial == 0) and (
                    2 * rows_now >= n or (rows_now >= next_rows
                                          and 2 * (rows_now + next_rows) >= n))):
                # many rows to project, here or here and in the next level (unless that one
                # is larger: it forms Z_eff itself, its fixes folded in), or a second step
                # of the level: form Z_eff (one blocked product) rather than apply the
                # pending reflectors to each row. Not on a warm trial of the last level:
                # its one step projects its rows only, the min-norm level vectors (warm
                # replays: waist 4-10 %, lotus 11 % faster; a cold search often takes more
                # steps there and forms Z_eff at once)
                z_current = 1 - z_current
                Z = basis_times_null(Z, identity, pending_V, pending_beta, pending_rank,
                                     z_buffers[z_current], wy_scratch)
                identity = False
                pending_rank = 0
                n_previous = 0  # a new basis: nothing factored on it yet
                pending_V = workspace_matrix(pending_V_buffer, 0, Z.shape[1])
                pending_beta = pending_beta_buffer[:0]
            if (not updating and iterations - level_start >= UPDATE_AFTER_STEPS
                    and count >= update_min_hard_rows):
                # after the level's first change, its hard rows' factor is updated (module
                # docstring), starting from the last step's; the Z_eff that step used is
                # formed above (pending_rank = 0)
                updating = True
                n_factored = start_updated_factor(
                    Z, identity, hard, W_h, V_h, beta_h, passive, first, sides, ints,
                    update_floats, m, wy_scratch,
                )
                n_projected = -1  # the soft rows are projected by the first update
            if updating:
                n_factored, n_projected, hard, W_h = update_level_factor(
                    A, role, side, S, candidates, count, first, n_factored, n_projected,
                    Z.shape[1], row_norm, rank_threshold, passive, rows_buffer, sides, ints,
                    update_floats,
                )
            else:
                if count == 0:
                    hard = candidates[:0]
                else:
                    hard, W_h, V_h, beta_h, n_previous = independent_hard_rows(
                        A, Z, identity, pending_V, pending_beta, pending_rank, candidates,
                        count, row_norm, rank_threshold, hard_W_buffer, hard_V_buffer,
                        hard_beta_buffer, kept_buffer, rows_buffer, projected_buffer,
                        previous_candidates, n_previous, n_previous_kept,
                    )
                    n_previous_kept = hard.shape[0]
                # rows of the working set whose projection depends on the kept ones stay in
                # it (passive: not factored, no multiplier); dropping them made the ratio
                # test re-add them at a zero step, forever (cycling on degenerate force
                # bounds)
                passive[:first] = False
                for c in range(count):
                    passive[candidates[c]] = True
                for c in range(hard.shape[0]):
                    passive[hard[c]] = False
            n_hard = hard.shape[0]
            offset = zero_p
            any_gap = False
            if n_hard > 0:
                # A_H (x + p) = bound_H: the offset is ~0 once x sits on the bounds, and the
                # whole move to the guessed working set on a warm-start trial.
                # (A_H Z) Q = W_h, W_h[:, :n_hard] = Rᵀ square; ZQ = Z Q = [range | B]
                # B = Z Q[:, n_hard:] is never formed: products with it go through the
                # n_hard reflectors on vectors and on the rows of A_S Z only
                gap = gap_buffer[:n_hard]
                for c in range(n_hard):
                    i = hard[c]
                    bound = hard_upper[i] if side[i] == AT_UPPER else hard_lower[i]
                    gap[c] = 0.0
                    if abs(bound - Ax[i]) > tolerance[i]:
                        gap[c] = bound - Ax[i]
                        any_gap = True
                if any_gap and not updating:
                    # (A_H Z) q = gap with q = Q [u; 0]: W_h[:n_hard, :n_hard] u = gap
                    z = z_buffer[: Z.shape[1] - pending_rank]
                    z[:] = 0.0
                    solve_lower(W_h, n_hard, gap, z)
                    apply_q_in_place(V_h, beta_h, n_hard, z)
                    offset = to_x(Z, identity, pending_V, pending_beta, pending_rank, z,
                                  scratch, offset_buffer)

            reusable = False
            moving = True
            if updating:
                p, offset = updated_step(
                    update_floats, Z.shape[1], A, S, target, Ax, x, gap_buffer[:n_hard],
                    any_gap, W_h, norm_level, soft_scale, rank_threshold, z_buffer, shifted,
                    from_buffer, t_buffer, projected_buffer, soft_V_buffer, soft_beta_buffer,
                    y_buffer, perm_buffer, ls_scratch, T_buffer, p_buffer, offset_buffer,
                )
                moving = norm_level or n_soft > 0 or any_gap
            elif norm_level and n_hard == 0:
                # the min-norm level, rows I x = 0: G = B with orthonormal columns, so
                # G⁺ t = Bᵀ t with t = -x; B = Z_eff = Z Q_p[:, rank_p:]
                w = from_x(Z, identity, pending_V, pending_beta, pending_rank, x, from_buffer)
                p = to_x(Z, identity, pending_V, pending_beta, pending_rank, w, scratch,
                         p_buffer)
                for q in range(n):
                    p[q] = -p[q]
            elif norm_level:
                # same with B = Z_eff Q[:, n_hard:]: B Bᵀ v = Z_eff Q E Eᵀ Qᵀ Z_effᵀ v
                for q in range(n):
                    shifted[q] = x[q] + offset[q]
                w = from_x(Z, identity, pending_V, pending_beta, pending_rank, shifted,
                           from_buffer)
                apply_qt_in_place(V_h, beta_h, n_hard, w)
                w[:n_hard] = 0.0
                apply_q_in_place(V_h, beta_h, n_hard, w)
                p = to_x(Z, identity, pending_V, pending_beta, pending_rank, w, scratch,
                         p_buffer)
                for q in range(n):
                    p[q] = offset[q] - p[q]
            elif n_soft == 0:
                p = offset  # min-norm solution of no row: y = 0
                moving = any_gap
            else:
                A_S = workspace_matrix(rows_buffer, n_soft, n)
                t = t_buffer[:n_soft]
                for c in range(n_soft):
                    A_S[c] = A[S[c]]
                    t[c] = target[c] - Ax[S[c]]
                    if any_gap:  # else the offset is 0
                        t[c] -= dot(A_S[c], offset)
                # G = A_S B, B = Z_eff Q_h[:, n_hard:], moved between the two row buffers
                in_rows = identity
                if identity:
                    G = A_S  # factored in place: A_S is not needed any more
                else:
                    G = workspace_matrix(projected_buffer, n_soft, Z.shape[1])
                    np.dot(A_S, Z, G)
                if pending_rank > 0:
                    apply_reflectors_right(G, pending_V, pending_beta, pending_rank)
                    G = trailing_columns(G, pending_rank,
                                         projected_buffer if in_rows else rows_buffer)
                    in_rows = not in_rows
                if n_hard > 0:
                    if k < n_levels - 1:
                        # A_S Z_eff is what the level's fix factors if its fixed rows are
                        # S: kept before the hard rows' reflectors change G (with no hard
                        # row the soft factor itself is reused, see reusable; the last
                        # level has no fix)
                        saved = workspace_matrix(kept_projection_buffer, n_soft, G.shape[1])
                        saved[:, :] = G
                        kept_projection = n_soft
                    apply_reflectors_right(G, V_h, beta_h, n_hard)
                    G = trailing_columns(G, n_hard, projected_buffer if in_rows else rows_buffer)
                y, soft_V, soft_beta, soft_rank = min_norm_least_squares(
                    G, t, soft_scale, rank_threshold, soft_V_buffer, soft_beta_buffer,
                    y_buffer, perm_buffer, ls_scratch, T_buffer,
                )
                if n_hard == 0:
                    p = to_x(Z, identity, pending_V, pending_beta, pending_rank, y, scratch,
                             p_buffer)
                else:
                    z = z_buffer[: Z.shape[1] - pending_rank]
                    z[:n_hard] = 0.0
                    z[n_hard:] = y
                    apply_q_in_place(V_h, beta_h, n_hard, z)
                    p = to_x(Z, identity, pending_V, pending_beta, pending_rank, z, scratch,
                             p_buffer)
                    for q in range(n):
                        p[q] += offset[q]
                # with no hard row B = Z and G = A_S Z: if the level ends here and its
                # pinned rows are exactly S, ker(A_F Z) is already factored
                reusable = n_hard == 0
            if moving and updating:
                Ap = updated_moving_rows_times(A, first, last, role, sides[2], side, hard_lower,
                                               hard_upper, Ax, tolerance, p, Ap_buffer)
                p_norm = np.sqrt(dot(p, p))
            elif moving:
                Ap = moving_rows_times(A, first, last, role, p, Ap_buffer)
                p_norm = np.sqrt(dot(p, p))
            else:
                Ap = zero_Ap[:last]
                p_norm = 0.0

            if trial > 0:
                # warm start: accept the guessed working set's solution if it is feasible
                # (the dual check below still verifies it), else try the whole guess, else
                # fall back to the primal search from x with the hard rows active at x
                feasible = True
                for i in range(last):
                    if (side[i] != INACTIVE and not passive[i]) or (i < first and role[i] != HARD):
                        continue
                    lo = hard_lower[i] if i < first else lower[i]
                    up = hard_upper[i] if i < first else upper[i]
                    value = Ax[i] + Ap[i]
                    if value > up + tolerance[i] or value < lo - tolerance[i]:
                        feasible = False
                        break
                if not feasible and trial == 2:
                    trial = 1
                    guess_sides(warm_activity[k], first, last, lower, upper, role, side)
                    continue
                trial = 0
                if not feasible:
                    trial_failures += 1
                    target_violated_rows(Ax, lower, upper, tolerance, first, last, side)
                    for i in range(first):
                        if role[i] == HARD and side[i] != INACTIVE:
                            bound = hard_upper[i] if side[i] == AT_UPPER else hard_lower[i]
                            if abs(Ax[i] - bound) > tolerance[i]:
                                side[i] = INACTIVE
                    continue
                accepted = True
            else:
                accepted = False

            alpha = 1.0
            blocking = -1
            blocking_side = INACTIVE
            # an accepted trial takes the full step; p = 0 blocks nothing
            for i in range(0 if accepted or p_norm == 0.0 else last):
                if (side[i] != INACTIVE and not passive[i]) or (i < first and role[i] != HARD):
                    continue
                lo = hard_lower[i] if i < first else lower[i]
                up = hard_upper[i] if i < first else upper[i]
                d = Ap[i]
                if abs(d) <= DIRECTION_THRESHOLD * row_norm[i] * p_norm:
                    continue
                if d > 0.0 and up < np.inf:
                    if passive[i] and Ax[i] >= up - tolerance[i]:
                        continue  # held at its bound by the rows it depends on
                    step = max((up - Ax[i]) / d, 0.0)
                    if step < alpha:
                        alpha, blocking, blocking_side = step, i, AT_UPPER
                elif d < 0.0 and lo > -np.inf:
                    if passive[i] and Ax[i] <= lo + tolerance[i]:
                        continue
                    step = max((lo - Ax[i]) / d, 0.0)
                    if step < alpha:
                        alpha, blocking, blocking_side = step, i, AT_LOWER

            if blocking >= 0:
                axpy(alpha, p, x)
                axpy(alpha, Ap, Ax[:last])
                side[blocking] = blocking_side
                if blocking == released and alpha == 0.0:
                    # anti-cycling: the row just released blocks at a zero step, so its
                    # multiplier was one of several (dependent rows): factor it after the
                    # others, it turns passive if it depends on them. If it does not and
                    # comes back at a zero step again, its multiplier (computed without the
                    # passive rows) is not to be trusted: it stays in the working set for
                    # the rest of the level (x has not moved: releasing it only cycled)
                    if late[blocking]:
                        kept[blocking] = True
                    late[blocking] = True
                released = -1
                iterations += 1
                if iterations >= max_iterations:
                    status = STATUS_ITERATION_LIMIT
                    break
                continue

            if p_norm > 0.0:
                axpy(1.0, p, x)
                axpy(1.0, Ap, Ax[:last])
            changed = False
            x_scale = 1.0
            for j in range(n):
                x_scale = max(x_scale, 1.0 + abs(x[j]))
            for c in range(n_soft):
                i = S[c]
                # the residual of a soft row held at a bound is its multiplier: a wrong sign
                # releases it. The test is at round-off level on a value recomputed from x,
                # not at the primal tolerance: the row's pull on the optimum is r_i ||a_i||,
                # which matters however small r_i is next to 1e-10 ||a_i|| (badly scaled rows)
                slack = ROUNDOFF * row_norm[i] * x_scale
                if side[i] == AT_UPPER and Ax[i] - upper[i] < -slack:
                    value = dot(A[i], x)
                    if value - upper[i] < -slack:
                        Ax[i] = value
                        side[i] = AT_LOWER if value < lower[i] - tolerance[i] else INACTIVE
                        changed = True
                elif side[i] == AT_LOWER and Ax[i] - lower[i] > slack:
                    value = dot(A[i], x)
                    if value - lower[i] > slack:
                        Ax[i] = value
                        side[i] = AT_UPPER if value > upper[i] + tolerance[i] else INACTIVE
                        changed = True
            if not changed and n_hard > 0 and (n_soft > 0 or norm_level):
                # gradient of the level's cost at x (x itself for the min-norm rows I x = 0);
                # with no soft row it is 0, so are the multipliers
                if norm_level:
                    gradient[:] = x
                else:
                    gradient[:] = 0.0
                    for c in range(n_soft):
                        axpy(Ax[S[c]] - target[c], A[S[c]], gradient)
                # (A_H Z)ᵀ μ = -Zᵀ gradient: R_h μ = -(Z Q_h[:, :n_hard])ᵀ gradient
                if updating:
                    projected = updated_hard_gradient(update_floats, m, Z.shape[1], n_hard,
                                                      gradient, from_buffer)
                else:
                    projected = from_x(Z, identity, pending_V, pending_beta, pending_rank,
                                       gradient, from_buffer)
                    apply_qt_in_place(V_h, beta_h, n_hard, projected)
                mu = mu_buffer[:n_hard]
                for c in range(n_hard):
                    mu[c] = -projected[c]
                solve_lower_transposed(W_h, n_hard, mu)
                threshold = dual_tolerance * (1.0 + np.sqrt(dot(gradient, gradient)))
                worst = -1
                worst_value = threshold
                for c in range(n_hard):
                    wrongness = -side[hard[c]] * mu[c]
                    if wrongness > worst_value and not kept[hard[c]]:
                        worst, worst_value = hard[c], wrongness
                released = -1
                if worst >= 0:
                    side[worst] = INACTIVE
                    released = worst
                    changed = True
            if changed:
                iterations += 1
                if iterations >= max_iterations:
                    status = STATUS_ITERATION_LIMIT
                    break
                continue
            break

        for i in range(last):
            if role[i] != FIXED:
                activity[k, i] = side[i]
        if status == STATUS_OPTIMAL and k < n_real:
            level_norms[k] = np.sqrt(squared_violation(Ax, lower, upper, first, last))
            solved = k + 1
        if status != STATUS_OPTIMAL or k == n_levels - 1:
            break  # nothing below the last level: its rows need no fixing

        n_fixed = 0
        fixed_scale = 1.0
        for i in range(first, last):
            violation = 0.0
            if Ax[i] > upper[i]:
                violation = Ax[i] - upper[i]
            elif Ax[i] < lower[i]:
                violation = Ax[i] - lower[i]
            if side[i] == EQUALITY or (side[i] != INACTIVE and abs(violation) > tolerance[i]):
                role[i] = FIXED
                side[i] = INACTIVE
                candidates[n_fixed] = i
                fixed_scale = max(fixed_scale, row_norm[i])
                n_fixed += 1
            else:
                role[i] = HARD
                hard_lower[i] = min(lower[i], Ax[i])
                hard_upper[i] = max(upper[i], Ax[i])
        fixed_are_soft = n_fixed == n_soft  # the fixed rows are the last step's S
        if fixed_are_soft:
            for c in range(n_fixed):
                if candidates[c] != soft[c]:
                    fixed_are_soft = False
                    break
        fix_rank = 0
        if reusable and fixed_are_soft:
            fix_V, fix_beta, fix_rank = soft_V, soft_beta, soft_rank
        elif n_fixed > 0 and Z.shape[1] > pending_rank:
            if fixed_are_soft and kept_projection == n_fixed:
                # their projection A_S Z_eff, kept by the last step (on the same basis:
                # Z_eff changes only at the start of a pass)
                projected_rows = workspace_matrix(kept_projection_buffer, n_fixed,
                                                  Z.shape[1] - pending_rank)
            else:
                fixed_rows = workspace_matrix(rows_buffer, n_fixed, n)
                for c in range(n_fixed):
                    fixed_rows[c] = A[candidates[c]]
                projected_rows = fixed_rows
                if not identity:
                    projected_rows = workspace_matrix(projected_buffer, n_fixed, Z.shape[1])
                    np.dot(fixed_rows, Z, projected_rows)
                if pending_rank > 0:
                    apply_reflectors_right(projected_rows, pending_V, pending_beta,
                                           pending_rank)
                    projected_rows = trailing_columns(
                        projected_rows, pending_rank,
                        projected_buffer if identity else rows_buffer
                    )
            _, fix_V, fix_beta, _, fix_rank = pivoted_lq(
                projected_rows, fixed_scale, rank_threshold, fix_V_buffer, fix_beta_buffer,
                perm_buffer, ls_scratch[0], ls_scratch[1], T_buffer, ls_scratch[2],
            )
        if fix_rank > 0:
            # Z_eff ← Z_eff Q[:, rank:]: the fix's reflectors join the pending ones (Z is
            # formed when a level has many rows to project, see above)
            pending_V = workspace_matrix(pending_V_buffer, pending_rank + fix_rank, Z.shape[1])
            for j in range(fix_rank):
                row = pending_rank + j
                pending_V[row, row:] = fix_V[j, j:]
                pending_beta_buffer[row] = fix_beta[j]
            pending_rank += fix_rank
            pending_beta = pending_beta_buffer[:pending_rank]
            n_previous = 0
    for v in x:
        if not np.isfinite(v):
            status = STATUS_NUMERICAL_FAILURE
    # the reported violations from fresh row values, not the running ones
    values = rows_times(A, 0, m, x, Ax)
    violations[:] = 0.0
    for i in range(m):
        if values[i] > upper[i]:
            violations[i] = values[i] - upper[i]
        elif values[i] < lower[i]:
            violations[i] = values[i] - lower[i]
    for k in range(solved if status == STATUS_OPTIMAL else 0):
        level_violations = violations[ends[k] : ends[k + 1]]
        final = np.sqrt(dot(level_violations, level_violations))
        scale = 0.0
        for i in range(ends[k], ends[k + 1]):
            scale += max(row_norm[i], 1.0) ** 2
        allowed = DEGRADATION_TOLERANCE * (level_norms[k] + np.sqrt(scale))
        if final > level_norms[k] + allowed:
            status = STATUS_DEGRADED
            break
    return iterations, status, trial_failures
