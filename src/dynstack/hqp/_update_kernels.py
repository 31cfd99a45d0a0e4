"""Updates of the hard rows' factor within a level's search (numba, nopython, cached).

The updated factor is held explicitly: C = Z Q (r columns, stored as the rows of
``basis``) with A_H C = [L 0], L lower triangular in the order the rows joined, and the
soft rows projected on it, A_S C; B = C[:, n_hard:]. A hard row joining the working set
costs one reflector (:func:`append_hard_row`), one leaving a sweep of Givens rotations
(:func:`remove_hard_row`), against a refactorisation of every hard row. The rank test is
the refactoring path's (:func:`dynstack.hqp._factor_kernels.independent_hard_rows`), so
that from an empty factor both keep the same rows in the same order. No periodic
refactorisation: CᵀC = I and A_H C = [L 0] hold to round-off over thousands of updates
(``tests/hqp/test_factor_updates.py``).
"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import (axpy, compact_wy, dot, householder, matrix_view,
                                      solve_lower)
from dynstack.hqp._factor_kernels import min_norm_least_squares
from dynstack.hqp._working_set_kernels import AT_UPPER, HARD, INACTIVE


NOT_FACTORED = 0
FACTORED = 1


DEPENDENT = 2
"""States of a hard row of the working set in the updated factor of a level (see
:func:`append_hard_row`): not in it, factored (a row of L), or dependent on the factored
rows (a passive row: in the working set, not factored)."""


@njit(cache=True, fastmath=True)
def start_basis(Z, identity, basis):
    """basis[:r] ← Zᵀ, the columns of Z as rows (the identity when ``identity``): the
    updated factor of no hard row. Returns that (r, n) view."""
    n, r = Z.shape
    out = basis[:r]
    if identity:
        out[:] = 0.0
        for q in range(r):
            out[q, q] = 1.0
    else:
        for j in range(r):
            column = out[j]
            for q in range(n):
                column[q] = Z[q, j]
    return out


@njit(cache=True)
def reflected_basis(Z, identity, V, beta, count, basis_buffer, scratch):
    """(Z Q)ᵀ as the rows of the (r, n) view of ``basis_buffer`` returned, for the reflectors
    Q = H_0 ⋯ H_{count-1} of :func:`independent_hard_rows` (Z = I when ``identity``): the
    updated factor's starting point, by the compact WY form of Q (:func:`compact_wy`),
    (Z Q)ᵀ = Zᵀ - Yᵀ (Tᵀ (Y Zᵀ)), three matrix products (Tᵀ, triangular, multiplied as a
    full matrix: 87 µs instead of 115 with a triangular loop at count = 69, n = 94;
    ``scratch``: 3 flat n² buffers); count ≥ 1."""
    n, r = Z.shape
    Y, T = compact_wy(V, beta, count, r, scratch[0], scratch[1], scratch[2])
    M = matrix_view(scratch[2], count, n)  # the Gram matrix is not needed any more
    if identity:
        M[:] = Y
    else:
        np.dot(Y, Z.T, M)
    TM = basis_buffer[:count]  # free until the basis is written below
    np.dot(T.T, M, TM)
    product = matrix_view(scratch[1], r, n)  # T is not needed any more
    np.dot(Y.T, TM, product)
    basis = start_basis(Z, identity, basis_buffer)
    for j in range(r):
        axpy(-1.0, product[j], basis[j])
    return basis


@njit(cache=True, fastmath=True)
def append_hard_row(a, limit, basis, L, count, soft_rows, coordinates, reflector, combination):
    """Append the hard row ``a`` to the updated factor of ``count`` hard rows, if it is
    independent of them; returns whether it was.

    The factor is C = Z Q (stored as its columns, the rows of ``basis`` (r, n)) with
    A_H C = [L 0], L (count × count) lower triangular in the rows of ``L``, and the soft
    rows of the level projected on it, ``soft_rows`` = A_S C (n_soft, r). The new row's
    coordinates w = a C (``coordinates``) give L's new row w[:count]; its remaining part
    w[count:] (orthogonal to the factored rows) is independent when its norm exceeds
    ``limit`` (rank_threshold × max(||a||, 1), the test of :func:`independent_hard_rows`):
    one Householder reflector H (vector in ``reflector``) maps it onto e_0 × the new
    diagonal (of magnitude ||w[count:]||), and C[:, count:] ← C[:, count:] H, on the basis rows (through ``combination``, n) and
    on the columns count: of the soft rows. Else nothing changes."""
    r = basis.shape[0]
    if count == r:
        return False
    w = coordinates[:r]
    for j in range(r):
        w[j] = dot(basis[j], a)
    tail = w[count:]
    length = np.sqrt(dot(tail, tail))
    if not length > limit:
        return False
    v = reflector[: r - count]
    v[:] = tail
    beta, head = householder(v, length)
    row = L[count]
    row[:count] = w[:count]
    row[count] = -head
    d = combination[: basis.shape[1]]
    d[:] = 0.0
    for q in range(r - count):
        axpy(v[q], basis[count + q], d)
    for q in range(r - count):
        axpy(-beta * v[q], d, basis[count + q])
    for c in range(soft_rows.shape[0]):
        projected = soft_rows[c, count:]
        axpy(-beta * dot(projected, v), v, projected)
    return True


@njit(cache=True, fastmath=True)
def remove_hard_row(position, L, count, order, basis, soft_rows):
    """Delete row ``position`` of the updated factor of ``count`` hard rows (see
    :func:`append_hard_row`) and restore the triangle: the rows below move up, each with one
    entry right of the diagonal, zeroed by a Givens rotation of columns (i, i + 1) of C,
    i = position .. count - 2, applied to L, to the basis rows and to the soft rows. Column
    count - 1 of C joins the null-space part. The diagonals only grow (|L'[i, i]| ≥
    |L[i + 1, i + 1]|): the remaining rows stay above the rank threshold. ``order`` (the
    factored row of each row of L) loses the entry too."""
    for i in range(position, count - 1):
        L[i, : i + 2] = L[i + 1, : i + 2]
        order[i] = order[i + 1]
    n = basis.shape[1]
    for i in range(position, count - 1):
        a, b = L[i, i], L[i, i + 1]
        if b == 0.0:
            continue
        rho = np.sqrt(a * a + b * b)
        c, s = a / rho, b / rho
        for k in range(i + 1, count - 1):
            left, right = L[k, i], L[k, i + 1]
            L[k, i] = c * left + s * right
            L[k, i + 1] = c * right - s * left
        L[i, i] = rho
        L[i, i + 1] = 0.0
        first, second = basis[i], basis[i + 1]
        for q in range(n):
            left, right = first[q], second[q]
            first[q] = c * left + s * right
            second[q] = c * right - s * left
        for k in range(soft_rows.shape[0]):
            row = soft_rows[k]
            left, right = row[i], row[i + 1]
            row[i] = c * left + s * right
            row[i + 1] = c * right - s * left


@njit(cache=True)
def project_rows(A, rows, basis, rows_buffer, out):
    """A[rows] C, the rows projected on C (see :func:`append_hard_row`), one matrix product
    (A[rows] copied into the flat ``rows_buffer``). Returns that (len(rows), r) view of the
    flat ``out``."""
    selected = matrix_view(rows_buffer, rows.shape[0], A.shape[1])
    for c in range(rows.shape[0]):
        selected[c] = A[rows[c]]
    projected = matrix_view(out, rows.shape[0], basis.shape[0])
    if rows.shape[0] > 0:
        np.dot(selected, basis.T, projected)
    return projected


@njit(cache=True, fastmath=True)
def basis_combination(basis, start, coefficients, out):
    """out[:n] ← Σ_j coefficients[j] basis[start + j] (C times coordinates). Returns that
    view of out."""
    result = out[: basis.shape[1]]
    result[:] = 0.0
    for j in range(coefficients.shape[0]):
        axpy(coefficients[j], basis[start + j], result)
    return result


@njit(cache=True, fastmath=True)
def basis_coordinates(basis, start, stop, g, out):
    """out[j - start] ← basis[j] · g for j in start..stop-1 (Cᵀ g on those columns). Returns
    that view of out."""
    result = out[: stop - start]
    for j in range(start, stop):
        result[j - start] = dot(basis[j], g)
    return result


@njit(cache=True)
def update_hard_factor(A, role, side, candidates, count, hard_state, order, n_factored,
                       row_norm, rank_threshold, basis, L, soft_rows, coordinates, reflector,
                       combination):
    """Bring the updated factor of a level (see :func:`append_hard_row`) of ``n_factored``
    rows to the hard rows of the working set ``candidates[:count]``: the factored rows that
    left it are removed (:func:`remove_hard_row`), then the candidates not in the factor
    are appended in their order (:func:`append_hard_row`), and after a removal the
    dependent ones are tried again (the space they depended on may have shrunk). A
    candidate below the rank threshold becomes ``DEPENDENT`` (passive). ``hard_state``
    (per row) and ``order`` (the row of each row of L) follow. Returns the new n_factored.
    From an empty factor (:func:`start_basis`, every state ``NOT_FACTORED``) this is the
    factorisation of :func:`independent_hard_rows`: the same rows kept, the same order."""
    removed = False
    c = 0
    while c < n_factored:
        i = order[c]
        if role[i] == HARD and side[i] != INACTIVE:
            c += 1
            continue
        remove_hard_row(c, L, n_factored, order, basis, soft_rows)
        n_factored -= 1
        hard_state[i] = NOT_FACTORED
        removed = True
    for i in range(hard_state.shape[0]):
        if hard_state[i] == DEPENDENT and (role[i] != HARD or side[i] == INACTIVE):
            hard_state[i] = NOT_FACTORED
    for c in range(count):
        i = candidates[c]
        state = hard_state[i]
        if state == FACTORED or (state == DEPENDENT and not removed):
            continue
        limit = rank_threshold * max(row_norm[i], 1.0)
        if append_hard_row(A[i], limit, basis, L, n_factored, soft_rows, coordinates,
                           reflector, combination):
            order[n_factored] = i
            n_factored += 1
            hard_state[i] = FACTORED
        else:
            hard_state[i] = DEPENDENT
    return n_factored


@njit(cache=True)
def updated_factor_views(update_floats, m, n, r, n_soft):
    """Views of the updated factor in its flat workspace (``update_floats``, see
    :func:`carve_floats`): the basis C as rows (r, n), the triangle L (rows of n), the soft
    rows projected on C (n_soft, r), 3 n-vectors (a row's coordinates, a reflector, a
    combination of basis rows). Carved where they are used: :func:`solve_hierarchy` holds
    only the flat workspace and the counts."""
    basis = update_floats[: r * n].reshape((r, n))
    L = update_floats[n * n : 2 * n * n].reshape((n, n))
    soft_rows = update_floats[2 * n * n : 2 * n * n + n_soft * r].reshape((n_soft, r))
    start = 2 * n * n + m * n
    vectors = update_floats[start : start + 3 * n].reshape((3, n))
    return basis, L, soft_rows, vectors


@njit(cache=True)
def start_updated_factor(Z, identity, hard, W_h, V_h, beta_h, passive, first, sides, ints,
                         update_floats, m, scratch):
    """The updated factor of a level (see :func:`append_hard_row`) from its last refactored
    step: the rows ``hard`` kept by :func:`independent_hard_rows` (W_h, V_h, beta_h) on Z,
    the basis that step used (its Z_eff, formed since), the ``passive`` ones dependent.
    L ← the triangle of W_h, the factor's row order (``ints[4]``) ← hard, the rows' states
    (``sides[2]``, rows 0..first-1), and C = Z Q (:func:`reflected_basis`). Returns the
    number of factored rows."""
    n, r = Z.shape
    _, L, _, _ = updated_factor_views(update_floats, m, n, r, 0)
    hard_state, order = sides[2], ints[4]
    n_factored = hard.shape[0]
    for i in range(first):
        hard_state[i] = DEPENDENT if passive[i] else NOT_FACTORED
    for c in range(n_factored):
        hard_state[hard[c]] = FACTORED
        order[c] = hard[c]
        L[c, : c + 1] = W_h[c, : c + 1]
    basis_buffer = update_floats[: n * n].reshape((n, n))
    if n_factored == 0:
        start_basis(Z, identity, basis_buffer)
    else:
        reflected_basis(Z, identity, V_h, beta_h, n_factored, basis_buffer, scratch)
    return n_factored


@njit(cache=True)
def update_level_factor(A, role, side, S, candidates, count, first, n_factored, n_projected,
                        r, row_norm, rank_threshold, passive, rows_buffer, sides, ints,
                        update_floats):
    """One step's update of a level's factor (C with r columns): the hard rows by
    :func:`update_hard_factor`; the soft rows ``S`` updated with them if they are the rows
    last projected (``ints[5, :n_projected]``), else projected again afterwards
    (:func:`project_rows`). Sets ``passive`` of the rows 0..first-1 (the dependent ones).
    Returns (n_factored, n_projected, the factored rows in the order of L, L)."""
    m, n = A.shape
    projected_soft = ints[5]
    n_soft = S.shape[0]
    same_soft = n_projected == n_soft
    for c in range(n_soft if same_soft else 0):
        if projected_soft[c] != S[c]:
            same_soft = False
            break
    # when S changed, there is nothing to update: it is projected below, on the new basis
    basis, L, soft_rows, vectors = updated_factor_views(update_floats, m, n, r,
                                                        n_soft if same_soft else 0)
    hard_state, order = sides[2], ints[4]
    n_factored = update_hard_factor(
        A, role, side, candidates, count, hard_state[:first], order, n_factored, row_norm,
        rank_threshold, basis, L, soft_rows, vectors[0], vectors[1], vectors[2],
    )
    if not same_soft:
        project_rows(A, S, basis, rows_buffer, update_floats[2 * n * n :])
        projected_soft[:n_soft] = S
        n_projected = n_soft
    for i in range(first):
        passive[i] = hard_state[i] == DEPENDENT
    return n_factored, n_projected, order[:n_factored], L


@njit(cache=True)
def updated_hard_gradient(update_floats, m, r, n_hard, gradient, out):
    """C[:, :n_hard]ᵀ gradient (the right-hand side of the hard rows' multipliers, L is the
    triangle), on the updated factor. Returns that view of out."""
    basis, _, _, _ = updated_factor_views(update_floats, m, gradient.shape[0], r, 0)
    return basis_coordinates(basis, 0, n_hard, gradient, out)


@njit(cache=True)
def updated_step(update_floats, r, A, S, target, Ax, x, gap, any_gap, L, norm_level,
                 soft_scale, rank_threshold, u_buffer, shifted, coordinates_buffer, t_buffer,
                 G_buffer, soft_V_buffer, soft_beta_buffer, y_buffer, perm_buffer, ls_scratch,
                 T_buffer, p_buffer, offset_buffer):
    """The step of a level on the updated factor (C with r columns, B = C[:, n_hard:]):
    offset = C[:, :n_hard] u with L u = gap (A_H C[:, :n_hard] = L, A_H (x + p) = bound_H),
    0 without gap; then p = offset - B Bᵀ (x + offset) on the min-norm level, p = offset +
    B y with y = G⁺ (b_S - A_S (x + offset)) and a level with soft rows S (G = A_S B, the
    columns n_hard: of the soft rows projected on C, refactored by
    :func:`min_norm_least_squares`: small when many hard rows are factored), else p =
    offset. One call for the whole step: with these branches inline, the refactoring path
    of :func:`solve_hierarchy` took 1.06 × the time of the code without updates on the
    waist RED problems, 0.99 to 1.01 × with the call (the layout of that function is
    sensitive, see :func:`guess_sides`). Returns (p, offset)."""
    m, n = A.shape
    n_hard, n_soft = gap.shape[0], S.shape[0]
    basis, _, soft_rows, _ = updated_factor_views(update_floats, m, n, r, n_soft)
    offset = offset_buffer[:n]
    offset[:] = 0.0
    if any_gap:
        u = solve_lower(L, n_hard, gap, u_buffer)
        basis_combination(basis, 0, u, offset)
    p = p_buffer[:n]
    if norm_level:
        for q in range(n):
            shifted[q] = x[q] + offset[q]
        w = basis_coordinates(basis, n_hard, r, shifted, coordinates_buffer)
        basis_combination(basis, n_hard, w, p)
        for q in range(n):
            p[q] = offset[q] - p[q]
    elif n_soft > 0:
        t = t_buffer[:n_soft]
        G = matrix_view(G_buffer, n_soft, r - n_hard)
        for c in range(n_soft):
            t[c] = target[c] - Ax[S[c]]
            if any_gap:
                t[c] -= dot(A[S[c]], offset)
            G[c] = soft_rows[c, n_hard:]
        y, _, _, _ = min_norm_least_squares(G, t, soft_scale, rank_threshold, soft_V_buffer,
                                            soft_beta_buffer, y_buffer, perm_buffer,
                                            ls_scratch, T_buffer)
        basis_combination(basis, n_hard, y, p)
        axpy(1.0, offset, p)
    else:
        p[:] = offset
    return p, offset


@njit(cache=True, fastmath=True)
def updated_moving_rows_times(A, first, last, role, hard_state, side, hard_lower, hard_upper,
                              Ax, tolerance, p, out):
    """:func:`moving_rows_times` on the updated factor: a factored hard row moves by its gap,
    A_i p = bound_i - A_i x beyond the tolerance, else 0 (A_H p = L u = gap, see
    :func:`updated_step`), without a product: n_hard row products saved per step (about
    70 on levels 7 to 9 of the n = 94 benchmark)."""
    result = out[:last]
    for i in range(first):
        if role[i] != HARD:
            result[i] = 0.0
        elif hard_state[i] == FACTORED:
            bound = hard_upper[i] if side[i] == AT_UPPER else hard_lower[i]
            result[i] = bound - Ax[i] if abs(bound - Ax[i]) > tolerance[i] else 0.0
        else:
            result[i] = dot(A[i], p)
    for i in range(first, last):
        result[i] = dot(A[i], p)
    return result
