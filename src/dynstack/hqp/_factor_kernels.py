"""Factorisations of the ``active_set`` solver (numba, nopython, cached).

The solver's blocks are factored by the row-pivoted Householder LQ of
:func:`dynstack._linalg_kernels.pivoted_lq` (the column-pivoted QR of the transposed
block), the Q factors kept as reflectors and never formed. This module holds what is
specific to the solver: the eHQP step's least squares on the soft block G = A_S B
(:func:`min_norm_least_squares`; damped: :func:`damped_least_squares`), the hard rows' sequential factor with its rank test
(:func:`independent_hard_rows`), and the products with the nested null-space basis
Z_eff = Z Q_p[:, rank_p:] (:func:`to_x`, :func:`from_x`, :func:`basis_times_null`).
"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import (TALL_RATIO, apply_q_in_place, apply_qt_in_place,
                                      apply_reflectors_right, axpy, cholesky_solve_in_place,
                                      compact_wy, dot,
                                      householder, largest_from, live_width, matrix_view,
                                      pivoted_lq, reflector_width, rows_times, solve_lower,
                                      transposed_live_columns)


@njit(cache=True)
def trailing_columns(G, count, buffer):
    """G[:, count:] copied, contiguous, into the flat ``buffer`` (not G's memory)."""
    out = matrix_view(buffer, G.shape[0], G.shape[1] - count)
    out[:] = G[:, count:]
    return out


@njit(cache=True)
def basis_times_null(Z, identity, V, beta, rank, out_buffer, scratch):
    """Z Q[:, rank:] (contiguous, in the flat ``out_buffer``) for the reflectors
    Q = H_0 ⋯ H_{rank-1} of a pending fix (Z = I when ``identity``), by one compact WY
    block: Z Q[:, rank:] = Z[:, rank:] - (Z Yᵀ) (T Y[:, rank:]), matrix products of rank
    columns or rows (``scratch``: 3 flat n² buffers); rank ≥ 1. Q is the identity on the
    coordinates from :func:`reflector_width` w on, so only the columns before w are
    computed and the others are Z's (RED's task levels act on u only: ψ, last in x, is
    left as it is)."""
    n, r = Z.shape
    c = r - rank
    out = matrix_view(out_buffer, n, c)
    if c == 0:
        return out
    moved = reflector_width(V, rank) - rank  # the columns of the result that are not Z's
    Y, T = compact_wy(V, beta, rank, r, scratch[0], scratch[1], scratch[2])
    tail = matrix_view(scratch[2], rank, moved)  # the Gram matrix is not needed any more
    tail[:] = Y[:, rank : rank + moved]
    M = matrix_view(scratch[1, rank * rank :], rank, moved)
    np.dot(T, tail, M)  # T Y[:, rank:w]
    if identity:  # I[:, rank:] - Yᵀ M
        out[:] = 0.0
        for col in range(c):
            out[rank + col, col] = 1.0
        if moved == 0:
            return out
        product = matrix_view(scratch[2], n, moved)  # tail is not needed any more
        np.dot(Y.T, M, product)
    else:
        for q in range(n):
            out[q] = Z[q, rank:]
        if moved == 0:
            return out
        ZY = matrix_view(scratch[2], n, rank)  # tail is not needed any more
        np.dot(Z, Y.T, ZY)
        product = matrix_view(scratch[2, n * rank :], n, moved)
        np.dot(ZY, M, product)
    for q in range(n):
        row, moved_row = out[q], product[q]
        for col in range(moved):
            row[col] -= moved_row[col]
    return out


@njit(cache=True)
def to_x(Z, identity, V, beta, rank, y, scratch, out):
    """out[:n] ← Z Q [0; y]: coordinates y in the basis Z Q[:, rank:] (reflectors of Q
    pending; Z = I when ``identity``); ``scratch`` (≥ Z's column count, not y's memory)
    holds Q [0; y]. Returns that view of out."""
    n = Z.shape[0]
    if rank == 0 and not identity:
        return rows_times(Z, 0, n, y, out)
    z = out[:n] if identity else scratch[: Z.shape[1]]
    z[:rank] = 0.0
    z[rank:] = y
    apply_q_in_place(V, beta, rank, z)
    return z if identity else rows_times(Z, 0, n, z, out)


@njit(cache=True)
def from_x(Z, identity, V, beta, rank, g, out):
    """(Z Q[:, rank:])ᵀ g, the transpose of :func:`to_x`, computed in ``out`` (≥ Z's
    column count); returns the view of its last entries."""
    w = out[: Z.shape[1]]
    if identity:
        w[:] = g
    else:
        np.dot(g, Z, w)
    apply_qt_in_place(V, beta, rank, w)
    return w[rank:]


@njit(cache=True, fastmath=True)
def full_column_rank_least_squares(W, rows, count, c, T_buffer, v_full, u):
    """u[:count] ← argmin_u ||W[:rows, :count] u - c|| for the full-column-rank block of a
    pivoted LQ: L1 = W[:count, :count] lower triangular on top of a dense L2.

    With J the order reversal, [L1; L2] J = [J R; L2 J], R = J L1 J upper triangular, so
    a QR of [R; L2 J] gives u: each column's Householder vector has one entry in R (its
    diagonal) and the rows - count entries of L2, an update of the triangle by the extra
    rows rather than a QR of the whole block. In the flat ``T_buffer``: R, then the columns
    of L2 J as contiguous rows; c is overwritten, ``v_full`` (≥ rows) holds J c[:count]."""
    r, extra = count, rows - count
    R = matrix_view(T_buffer, r, r)
    C = matrix_view(T_buffer[r * r :], r, extra)  # C[j] = column j of L2 J
    for i in range(r):
        for j in range(i, r):
            R[i, j] = W[r - 1 - i, r - 1 - j]
        for q in range(extra):
            C[i, q] = W[r + q, r - 1 - i]
    top = v_full[:r]
    for i in range(r):
        top[i] = c[r - 1 - i]
    bottom = c[r:rows]
    for j in range(r):
        v = C[j]  # the reflector's entries below the triangle (the column is not kept)
        sigma = dot(v, v)
        if sigma == 0.0:
            continue
        alpha = R[j, j]
        length = np.sqrt(alpha * alpha + sigma)
        head = length if alpha >= 0.0 else -length
        v0 = alpha + head
        beta = 2.0 / (v0 * v0 + sigma)
        R[j, j] = -head
        for k in range(j + 1, r):
            d = beta * (v0 * R[j, k] + dot(v, C[k]))
            R[j, k] -= d * v0
            axpy(-d, v, C[k])
        d = beta * (v0 * top[j] + dot(v, bottom))
        top[j] -= d * v0
        axpy(-d, v, bottom)
    u = u[:count]
    for i in range(r - 1, -1, -1):  # R J u = top, in place
        if R[i, i] == 0.0:
            top[i] = 0.0
            continue
        top[i] = (top[i] - dot(R[i, i + 1 :], top[i + 1 :])) / R[i, i]
    for i in range(r):
        u[r - 1 - i] = top[i]
    return u


@njit(cache=True, fastmath=True)
def tall_full_rank_least_squares(G, width, t, limit, T_buffer, perm, norms, rhs, y):
    """y[:width] ← argmin ||G[:, :width] u - t|| when those columns have full rank, by a
    column-pivoted Householder QR of G[:, :width] (on its transpose, h-long contiguous
    rows, in the flat ``T_buffer``): True, or False (y not set) when a pivot column's
    remaining squared norm is ≤ ``limit`` (rank < width). G and t are not modified;
    ``perm`` (≥ width), ``norms`` (≥ width) and ``rhs`` (≥ rows) are workspace.

    A tall block of full column rank (RED's damping level: 32 rows on 14 live columns)
    needs no complete orthogonal decomposition: its least-squares solution is unique and
    its null space is the dead columns. One QR instead of the pivoted LQ and the QR of its
    triangle (:func:`full_column_rank_least_squares`): 9.4 → 3.1 µs on that level."""
    h = G.shape[0]
    T = transposed_live_columns(G, width, T_buffer)
    rhs = rhs[:h]
    rhs[:] = t[:h]
    for q in range(width):
        perm[q] = q
        norms[q] = dot(T[q], T[q])
    for j in range(width):
        pivot = largest_from(norms, j, width)
        if pivot != j:
            for c in range(h):
                T[j, c], T[pivot, c] = T[pivot, c], T[j, c]
            perm[j], perm[pivot] = perm[pivot], perm[j]
            norms[pivot] = norms[j]
        column = T[j, j:]
        length_squared = dot(column, column)  # from scratch: the rank is decided on it
        if length_squared <= limit or not length_squared > 0.0:
            return False
        length = np.sqrt(length_squared)
        diagonal = -length if column[0] >= 0.0 else length
        column[0] -= diagonal  # the Householder vector, in place of the column
        b = 2.0 / dot(column, column)
        for q in range(j + 1, width):
            other = T[q, j:]
            axpy(-b * dot(column, other), column, other)
            norms[q] -= other[0] * other[0]
        axpy(-b * dot(column, rhs[j:]), column, rhs[j:])
        column[0] = diagonal  # R[j, j]; R[j, q] = T[q, j]
    for i in range(width - 1, -1, -1):  # R u[perm] = (Qᵀ t)[:width]
        total = rhs[i]
        for q in range(i + 1, width):
            total -= T[q, i] * y[perm[q]]
        y[perm[i]] = total / T[i, i]
    return True


@njit(cache=True)
def min_norm_least_squares(G, t, scale, rank_threshold, V_buffer, beta, y, ws_int, ws_m,
                           T_buffer):
    """y[:r] ← G⁺ t, the minimum-norm least-squares solution, by a complete orthogonal
    decomposition: G[perm] Q = W (pivoted LQ, G overwritten), y = Q [u; 0],
    u = argmin ||W[:, :rank] u - t[perm]||.

    A tall G (rows ≥ :data:`TALL_RATIO` × its live width w, :func:`live_width`) whose w
    live columns have full rank is solved by :func:`tall_full_rank_least_squares` instead
    (the same rank test, on columns): y is then unique on those columns, zero elsewhere,
    and G's null space is the dead columns, Q = I (rank w, reflectors with β = 0).

    Workspace: V_buffer, beta (the reflectors, returned), y; ``ws_int`` (≥ rows) for perm,
    ``ws_m`` (4, ≥ rows) for norms, reference, t[perm], a Householder vector; T_buffer.
    Returns (y, V, beta, rank): the reflectors of Q too (G's null space is Q[:, rank:])."""
    s_rows, r = G.shape
    y = y[:r]
    y[:] = 0.0
    if s_rows == 0 or r == 0:
        return y, matrix_view(V_buffer, 0, r), beta[:0], 0
    width = live_width(G)
    if width > 0 and s_rows >= TALL_RATIO * width and tall_full_rank_least_squares(
            G, width, t, (rank_threshold * scale) ** 2, T_buffer, ws_int, ws_m[0], ws_m[2],
            y):
        V = matrix_view(V_buffer, width, r)
        V[:, :] = 0.0
        beta = beta[:width]
        beta[:] = 0.0
        return y, V, beta, width
    W, V, beta, perm, rank = pivoted_lq(G, scale, rank_threshold, V_buffer, beta, ws_int,
                                        ws_m[0], ws_m[1], T_buffer, ws_m[2])
    if rank == 0:
        return y, V, beta, 0
    permuted_t = ws_m[2, :s_rows]
    for c in range(s_rows):
        permuted_t[c] = t[perm[c]]
    if rank == s_rows:
        solve_lower(W, rank, permuted_t, y)
    else:
        full_column_rank_least_squares(W, s_rows, rank, permuted_t, T_buffer, ws_m[3], y)
    apply_q_in_place(V, beta, rank, y)
    return y, V, beta, rank


@njit(cache=True, fastmath=True)
def damped_least_squares(G, t, c, damping, scale, rank_threshold, V_buffer, beta, y, ws_int,
                         ws_m, T_buffer):
    """y[:r] ← argmin ||G y - t||² + λ² ||y + c||² (λ² = ``damping`` > 0), the damped
    step of a level whose objective adds λ² ||x||² (c: the coordinates of the point the
    step starts from). With the pivoted LQ G[perm] Q = W of :func:`min_norm_least_squares`
    and y = Q u, u_c = -Qᵀ c: the coordinates past G's numerical rank, which the rows do
    not see, are u_c's; the others solve (W1ᵀ W1 + λ² I) u = W1ᵀ t[perm] + λ² u_c,
    W1 = W[:, :rank] (Cholesky, well conditioned as λ² bounds its eigenvalues below).

    Workspace as for :func:`min_norm_least_squares`. Returns (y, V, beta, rank), the
    factor of G as that function's."""
    s_rows, r = G.shape
    y = y[:r]
    for q in range(r):
        y[q] = -c[q]
    if s_rows == 0 or r == 0:
        return y, matrix_view(V_buffer, 0, r), beta[:0], 0
    W, V, beta, perm, rank = pivoted_lq(G, scale, rank_threshold, V_buffer, beta, ws_int,
                                        ws_m[0], ws_m[1], T_buffer, ws_m[2])
    if rank == 0:
        return y, V, beta, 0
    apply_qt_in_place(V, beta, rank, y)
    normal = matrix_view(T_buffer, rank, rank)
    right = ws_m[3, :rank]
    for a in range(rank):
        total = damping * y[a]
        for row in range(a, s_rows):  # W[row, a] = 0 above the diagonal
            total += W[row, a] * t[perm[row]]
        right[a] = total
        for b in range(a + 1):
            total = 0.0
            for row in range(a, s_rows):
                total += W[row, a] * W[row, b]
            normal[a, b] = total
        normal[a, a] += damping
    cholesky_solve_in_place(normal, rank, right)  # positive definite: λ² > 0
    y[:rank] = right
    apply_q_in_place(V, beta, rank, y)
    return y, V, beta, rank


ROW_BLOCK = 8
"""Rows of :func:`independent_hard_rows` taken together by the reflectors of the rows kept
before them (each reflector read once per block, not once per row): 70 rows on 88
columns, 157 → 133 µs (4 rows: 136, 16: 135, 32: 143)."""


@njit(cache=True)
def independent_hard_rows(A, Z, identity, pending_V, pending_beta, pending_rank, candidates,
                          count, row_norm, rank_threshold, W_buffer, V_buffer, beta, kept,
                          rows_buffer, projected_buffer, previous, n_previous,
                          n_previous_kept):
    """Factor the candidate hard rows in their order, keeping those whose projection A_i Z
    is independent of the rows kept before: an unpivoted Householder LQ of the projected
    rows that skips a row whose remaining part (after the reflectors of the kept rows) is
    at most ``rank_threshold`` × max(||a_i||, 1).

    The basis is Z Q_p[:, pending_rank:] (pending reflectors, see :func:`to_x`; Z = I
    when ``identity``).
    The factor, in views of the workspace arguments: ``(A_kept Z) Q = W`` with
    ``W[:, :n_kept]``
    lower triangular (Rᵀ), Q = H_0 ⋯ H_{n_kept-1} as in :func:`pivoted_lq` without
    permutation. Order matters (rows re-added after their release come last, see the
    caller); the dependent rows stay in the working set as passive rows.

    Reuse: the factorisation is sequential (a row's outcome depends on the rows before it
    only), so the leading candidates equal to those of the previous call on the same basis
    are not factored again. ``previous[:n_previous]``: the candidates the previous call
    processed (0 when the basis changed since, or nothing was factored); its
    ``n_previous_kept`` kept rows, reflectors and rows of W are still in ``kept``,
    ``V_buffer``, ``beta`` and ``W_buffer`` (nothing else writes them). The rows processed
    here are written to ``previous``; returns (kept row indices, W, V, beta, the number of
    candidates processed: count, or fewer when the space filled up).
    """
    r = Z.shape[1] - pending_rank
    size = min(count, r)
    W = matrix_view(W_buffer, size, r)
    V = matrix_view(V_buffer, size, r)
    if count == 0 or r == 0:
        return kept[:0], W, V, beta[:0], 0
    reused = 0
    n_kept = 0
    while (reused < min(count, n_previous) and previous[reused] == candidates[reused]):
        if n_kept < n_previous_kept and kept[n_kept] == candidates[reused]:
            n_kept += 1
        reused += 1
    new = count - reused
    all_projected = matrix_view(projected_buffer, new, Z.shape[1])
    if identity:
        for c in range(new):
            all_projected[c] = A[candidates[reused + c]]
    elif new > 0:
        rows = matrix_view(rows_buffer, new, A.shape[1])
        for c in range(new):
            rows[c] = A[candidates[reused + c]]
        np.dot(rows, Z, all_projected)
    if pending_rank > 0:
        apply_reflectors_right(all_projected, pending_V, pending_beta, pending_rank)
    processed = reused
    start = reused
    while start < count and n_kept < r:
        # the reflectors of the rows kept before this block, applied reflector by reflector
        # to its rows (each v read once for the block: the same operations per row)
        stop = min(start + ROW_BLOCK, count)
        applied = n_kept
        for j in range(applied):
            v = V[j, j:]
            b = beta[j]
            for c in range(start - reused, stop - reused):
                tail = all_projected[c, pending_rank + j :]
                axpy(-b * dot(v, tail), v, tail)
        for c in range(start, stop):
            if n_kept == r:
                break  # the space is full: every further row depends on the kept ones
            i = candidates[c]
            previous[c] = i
            processed += 1
            w = all_projected[c - reused, pending_rank:]
            for j in range(applied, n_kept):  # the reflectors of the block's kept rows
                v = V[j, j:]
                tail = w[j:]
                axpy(-beta[j] * dot(v, tail), v, tail)
            tail = w[n_kept:]
            length = np.sqrt(dot(tail, tail))
            if length > rank_threshold * max(row_norm[i], 1.0):
                v = V[n_kept, n_kept:]
                v[:] = tail
                beta[n_kept], head = householder(v, length)
                tail[0] = -head
                tail[1:] = 0.0
                W[n_kept] = w
                kept[n_kept] = i
                n_kept += 1
        start = stop
    return kept[:n_kept], W[:n_kept], V[:n_kept], beta[:n_kept], processed
