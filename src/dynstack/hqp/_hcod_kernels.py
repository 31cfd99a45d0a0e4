"""numba kernels of the ``active_set`` backend (nopython, cached).

The hierarchy is solved level after level (the cascade form of the lexicographic primal
active set of Escande, Mansard and Wieber, IJRR 2014). Before level k the state is

* x, optimal for levels 0..k-1;
* Z, an orthonormal basis (columns) of the null space of the *fixed* rows: rows of higher
  levels whose value is pinned, a_i x = a_i x* (equality rows, and inequality rows violated
  at their level's optimum);
* the *hard* rows: the other rows of higher levels, kept in the relaxed interval
  [min(l_i, a_i x*), max(u_i, a_i x*)], i.e. they may not get worse than at their own level.

Because the optimal violation of a level is unique, {fixed rows pinned} ∩ {hard rows in
their intervals} is exactly the set of points that keep every higher level optimal.

Level k is a primal active-set search on

.. math:: \\min_x \\tfrac12 \\sum_{i \\in k} \\operatorname{dist}(a_i x, [l_i, u_i])^2
          \\quad \\text{s.t. fixed rows pinned, hard rows in their intervals.}

Working set: soft rows S of level k with a target b_i (u_i, l_i, or the equality value)
and hard rows H held at one bound. Each iteration solves the equality-constrained
least squares (eHQP step)

.. math:: p = B y, \\; y = \\arg\\min \\|A_S B y - (b_S - A_S x)\\|, \\; \\min \\|y\\|,
          \\qquad B = Z \\, \\ker(A_H Z),

with rank-revealing (column-pivoted Householder) QR factorisations: a pivot of norm below
``rank_threshold`` × the largest row norm counts as zero, then takes the longest step α ≤ 1 keeping the inactive rows in their
intervals (a blocking hard row joins H, a blocking soft row joins S at the bound it hits).
After a full step the dual is checked: a soft row whose residual a_i x - b_i has the wrong
sign (its level multiplier) leaves S (or is retargeted to the other bound when it crossed
the whole interval), and a hard row whose multiplier μ, from (A_H Z)ᵀ μ = -Zᵀ A_Sᵀ(A_S x - b_S),
has the wrong sign leaves H. When neither happens the level is optimal; its pinned rows are
added to the fixed set (Z ← Z ker(A_F Z)) and the others become hard rows.

Factorisations: every QR of a transposed block (Mᵀ) is done as a row-pivoted Householder
LQ of M on its contiguous rows (:func:`pivoted_lq`), squared row norms downdated, Q kept
as reflectors (never formed). B = Z ker(A_H Z) is never formed either: products with it go
through the n_hard reflectors (on the rows of A_S Z and on vectors). A level whose pinned
rows are its working set S with no hard row reuses the factorisation of its last step
for Z ← Z ker(A_S Z); before the min-norm level that update stays pending (applied to
vectors only, :func:`to_x`, :func:`from_x`).

The min-norm level (rows I x = 0, after the last level) is never stored: its step is the
projection p = -B Bᵀ x (B Q[:, n_hard:] with hard rows), its gradient x, with the same
ratio test and multipliers as any level.

Warm start (guess and verify): each level starts from the previous call's working set of
that level. The first trial leaves out the guessed inequality rows that x is not on (a
level that can hold a row at its bound or not keeps it forever otherwise); if its step is
infeasible, the whole guess is tried; if that is infeasible too, the primal search goes
on from x. An accepted trial takes its full step without a ratio test; the dual check
after it is the same as for any step, so the answer is the cold one.

Cost (waist RED, n = 44): the row values Ax are updated by α A p, a level with nothing in
its working set and nothing to move costs no factorisation, and the loops run over 1-D
slices (:func:`dot`, :func:`axpy`) that LLVM vectorises.

Anti-cycling: hard rows of the working set whose projection depends on the factored ones
(:func:`independent_hard_rows`) stay in the working set as *passive* rows: not factored,
no multiplier, checked by the warm trial like inactive rows and ignored by the ratio test
while they sit at their bound. Dropping them instead (as before) let the ratio test re-add
them at a zero step, forever (degenerate force bounds of double support).
"""

import numpy as np
from numba import njit

INACTIVE = 0
AT_UPPER = 1
AT_LOWER = -1
EQUALITY = 2

PENDING = 0
HARD = 1
FIXED = 2

STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
STATUS_NUMERICAL_FAILURE = 2

DIRECTION_THRESHOLD = 1e-12
"""|a_i p| below this × ||a_i|| ||p|| means the step does not move row i (it cannot block)."""


NORM_RECOMPUTE = 1.5e-8
"""A downdated squared row norm that fell below this × its value when last computed is
recomputed from scratch (cancellation guard of the pivoted factorisation; about √eps, the
criterion of LAPACK's ``laqp2``). The stop of the factorisation (the rank) is decided on
norms computed from scratch, never on downdated ones. (0.05 before: a recomputation of
most rows at every step, 60 % of the factorisation time on the 32-row damping level.)"""


@njit(cache=True, fastmath=True, inline="always")
def dot(a, b):
    """a · b of two 1-D arrays of the same length.

    The loops of this module run over 1-D slices through :func:`dot` and :func:`axpy`:
    LLVM vectorises them, not loops over a 2-D index with a variable start (measured 7×
    slower on the 32 × 32 blocks of the waist problems)."""
    total = 0.0
    for q in range(a.shape[0]):
        total += a[q] * b[q]
    return total


@njit(cache=True, fastmath=True, inline="always")
def axpy(alpha, x, y):
    """y ← y + alpha x in place (1-D arrays of the same length)."""
    for q in range(x.shape[0]):
        y[q] += alpha * x[q]


@njit(cache=True, fastmath=True)
def rows_times(M, first, last, x):
    """M[first:last] x as one dot per row (M with contiguous rows): faster than the BLAS
    call for the small blocks here (3 rows: 5x; 84 x 44: same)."""
    out = np.empty(last - first)
    for i in range(first, last):
        out[i - first] = dot(M[i], x)
    return out


@njit(cache=True, fastmath=True)
def pivoted_lq(M, scale, rank_threshold):
    """Row-pivoted Householder LQ of M (h, r): the column-pivoted QR of Mᵀ, computed on the
    contiguous rows of M, in place (M is overwritten by W; callers pass temporaries).

    ``Mᵀ[:, perm] = Q R`` with ``Q = H_0 ⋯ H_{rank-1}``, ``H_j = I - β_j v_j v_jᵀ`` (v_j zero
    before entry j, stored in ``V[j]``). Stops at the first pivot row of norm
    <= rank_threshold·scale: that count is the rank. Returns (W, V, beta, perm, rank) with
    ``W = M[perm] Q``: ``W[:rank, :rank]`` is Rᵀ (lower triangular) and ``W[rank:, :rank]``
    the rest of the first rank columns of M[perm] Q. Squared row norms are downdated, with
    recomputation when cancellation exceeds :data:`NORM_RECOMPUTE`.
    """
    h, r = M.shape
    W = M
    size = min(h, r)
    V = np.empty((size, r))  # only V[j, j:] and beta[:rank] are ever read
    beta = np.empty(size)
    perm = np.arange(h)
    norms = np.empty(h)
    reference = np.empty(h)
    for c in range(h):
        total = dot(W[c], W[c])
        norms[c] = total
        reference[c] = total
    limit = (rank_threshold * scale) ** 2
    rank = 0
    exact = True  # norms[j:] computed from scratch (not downdated) since the last step
    j = 0
    while j < size:
        pivot = j
        best = norms[j]
        for c in range(j + 1, h):
            if norms[c] > best:
                best, pivot = norms[c], c
        head_row = W[pivot, j:]
        length_squared = dot(head_row, head_row)
        if length_squared <= limit or not length_squared > 0.0:
            if exact:
                break  # the rank: every remaining row is below the threshold
            for c in range(j, h):  # decide on exact norms, not on downdated ones
                norms[c] = dot(W[c, j:], W[c, j:])
                reference[c] = norms[c]
            exact = True
            continue
        exact = False
        if pivot != j:
            for q in range(r):
                W[j, q], W[pivot, q] = W[pivot, q], W[j, q]
            perm[j], perm[pivot] = perm[pivot], perm[j]
            norms[pivot] = norms[j]
            reference[pivot] = reference[j]
        head_row = W[j, j:]
        length = np.sqrt(length_squared)
        v = V[j, j:]
        v[:] = head_row
        head = length if v[0] >= 0.0 else -length
        v[0] += head
        b = 2.0 / dot(v, v)
        beta[j] = b
        head_row[0] = -head
        head_row[1:] = 0.0
        for c in range(j + 1, h):
            row = W[c, j:]
            axpy(-b * dot(row, v), v, row)
            norms[c] -= row[0] * row[0]
        # a separate loop: with this branch inside the one above, LLVM compiled that
        # loop twice as slow
        for c in range(j + 1, h):
            if norms[c] <= NORM_RECOMPUTE * reference[c]:
                norms[c] = dot(W[c, j + 1 :], W[c, j + 1 :])
                reference[c] = norms[c]
        rank += 1
        j += 1
    return W, V, beta, perm, rank


@njit(cache=True, fastmath=True)
def apply_reflectors_right(X, V, beta, count):
    """X ← X H_0 ⋯ H_{count-1} in place (X (p, r), rows contiguous): X Q of :func:`pivoted_lq`."""
    p = X.shape[0]
    for j in range(count):
        v = V[j, j:]
        b = beta[j]
        for i in range(p):
            row = X[i, j:]
            axpy(-b * dot(row, v), v, row)


@njit(cache=True, fastmath=True)
def apply_reflectors_left(V, beta, count, Y):
    """Y ← H_0 ⋯ H_{count-1} Y in place (Y (r, c), rows contiguous): Q Y, reflectors last
    first, each as d = vᵀ Y accumulated over the rows, then Y[q] −= β v_q d."""
    r, c = Y.shape
    d = np.empty(c)
    for j in range(count - 1, -1, -1):
        v = V[j]
        d[:] = 0.0
        for q in range(j, r):
            axpy(v[q], Y[q], d)
        b = beta[j]
        for q in range(j, r):
            axpy(-b * v[q], d, Y[q])


@njit(cache=True, fastmath=True)
def null_columns(V, beta, rank, r):
    """Q[:, rank:] (r, r - rank) of the reflectors H_0 ⋯ H_{rank-1}, formed by applying them
    (last first) to the trailing columns of the identity."""
    c = r - rank
    Y = np.zeros((r, c))
    for col in range(c):
        Y[rank + col, col] = 1.0
    apply_reflectors_left(V, beta, rank, Y)
    return Y


@njit(cache=True)
def basis_times_null(Z, V, beta, rank):
    """Z Q[:, rank:] (contiguous): reflectors applied to Z directly (in place: Z is
    overwritten) when few, else the thin Q[:, rank:] formed and one matrix product."""
    n, r = Z.shape
    if rank == 0:
        return Z
    if rank >= r:
        return np.zeros((n, 0))
    # operation counts: reflector loops n r rank; thin Q r (r - rank) rank plus a BLAS
    # product n r (r - rank) that runs about four times faster per operation
    if r * (r - rank) * rank + n * r * (r - rank) // 4 < n * r * rank:
        return Z @ null_columns(V, beta, rank, r)
    apply_reflectors_right(Z, V, beta, rank)
    return np.ascontiguousarray(Z[:, rank:])


@njit(cache=True, fastmath=True)
def apply_qt(V, beta, count, z):
    """Qᵀ z = H_{count-1} ⋯ H_0 z (returns a new vector)."""
    y = z.copy()
    for j in range(count):
        v = V[j, j:]
        tail = y[j:]
        axpy(-beta[j] * dot(v, tail), v, tail)
    return y


@njit(cache=True)
def to_x(Z, V, beta, rank, y):
    """Z Q [0; y]: coordinates y in the basis Z Q[:, rank:] (reflectors of Q pending)."""
    if rank == 0:
        return rows_times(Z, 0, Z.shape[0], y)
    z = np.zeros(Z.shape[1])
    z[rank:] = y
    return rows_times(Z, 0, Z.shape[0], apply_q(V, beta, rank, z))


@njit(cache=True)
def from_x(Z, V, beta, rank, g):
    """(Z Q[:, rank:])ᵀ g, the transpose of :func:`to_x`."""
    w = g @ Z
    if rank == 0:
        return w
    return np.ascontiguousarray(apply_qt(V, beta, rank, w)[rank:])


@njit(cache=True, fastmath=True)
def apply_q(V, beta, count, z):
    """Q z = H_0 ⋯ H_{count-1} z (returns a new vector)."""
    y = z.copy()
    for j in range(count - 1, -1, -1):
        v = V[j, j:]
        tail = y[j:]
        axpy(-beta[j] * dot(v, tail), v, tail)
    return y


@njit(cache=True, fastmath=True)
def solve_lower(W, count, b):
    """u with W[:count, :count] u = b (lower triangular, forward substitution)."""
    u = np.empty(count)
    for i in range(count):
        u[i] = (b[i] - dot(W[i, :i], u[:i])) / W[i, i]
    return u


@njit(cache=True, fastmath=True)
def solve_lower_transposed(W, count, b):
    """u with W[:count, :count]ᵀ u = b (back substitution, by columns: u_i is subtracted
    from the rest of b once found, so that every loop runs over a contiguous row of W)."""
    u = b[:count].copy()
    for i in range(count - 1, -1, -1):
        u[i] /= W[i, i]
        axpy(-u[i], W[i, :i], u[:i])
    return u


@njit(cache=True, fastmath=True)
def full_column_rank_least_squares(W, rows, count, b):
    """argmin_u ||W[:rows, :count] u - b|| for a full-column-rank block (Householder QR done
    on the transposed copy so that every column of the block is contiguous)."""
    T = np.ascontiguousarray(W[:rows, :count].T)  # (count, rows)
    c = b.copy()
    v_full = np.empty(rows)
    for j in range(count):
        column = T[j, j:]
        length = np.sqrt(dot(column, column))
        if length == 0.0:
            continue
        v = v_full[j:]
        v[:] = column
        head = length if v[0] >= 0.0 else -length
        v[0] += head
        bb = 2.0 / dot(v, v)
        column[0] = -head
        column[1:] = 0.0
        for col in range(j + 1, count):
            other = T[col, j:]
            axpy(-bb * dot(other, v), v, other)
        tail = c[j:]
        axpy(-bb * dot(tail, v), v, tail)
    u = np.zeros(count)
    for i in range(count - 1, -1, -1):
        if T[i, i] == 0.0:
            continue
        u[i] = (c[i] - dot(T[i + 1 : count, i], u[i + 1 : count])) / T[i, i]
    return u


@njit(cache=True)
def min_norm_least_squares(G, t, scale, rank_threshold):
    """y = G⁺ t, the minimum-norm least-squares solution, by a complete orthogonal
    decomposition: G[perm] Q = W (pivoted LQ, G overwritten), y = Q [u; 0],
    u = argmin ||W[:, :rank] u - t[perm]||.

    Returns (y, V, beta, rank): the reflectors of Q too (G's null space is Q[:, rank:])."""
    s_rows, r = G.shape
    if s_rows == 0 or r == 0:
        return np.zeros(r), np.zeros((0, r)), np.zeros(0), 0
    W, V, beta, perm, rank = pivoted_lq(G, scale, rank_threshold)
    if rank == 0:
        return np.zeros(r), V, beta, 0
    permuted_t = t[perm]
    if rank == s_rows:
        u = solve_lower(W, rank, permuted_t)
    else:
        u = full_column_rank_least_squares(W, s_rows, rank, permuted_t)
    z = np.zeros(r)
    z[:rank] = u
    return apply_q(V, beta, rank, z), V, beta, rank


@njit(cache=True)
def independent_hard_rows(A, Z, pending_V, pending_beta, pending_rank, candidates, count,
                          row_norm, rank_threshold):
    """Factor the candidate hard rows in their order, keeping those whose projection A_i Z
    is independent of the rows kept before: an unpivoted Householder LQ of the projected
    rows that skips a row whose remaining part (after the reflectors of the kept rows) is
    at most ``rank_threshold`` × max(||a_i||, 1).

    The basis is Z Q_p[:, pending_rank:] (pending reflectors, see :func:`to_x`).
    Returns (kept row indices, W, V, beta): ``(A_kept Z) Q = W`` with ``W[:, :n_kept]``
    lower triangular (Rᵀ), Q = H_0 ⋯ H_{n_kept-1} as in :func:`pivoted_lq` without
    permutation. Order matters (rows re-added after their release come last, see the
    caller); the dependent rows stay in the working set as passive rows.
    """
    r = Z.shape[1] - pending_rank
    size = min(count, r)
    W = np.zeros((size, r))
    V = np.zeros((size, r))
    beta = np.zeros(size)
    kept = np.empty(size, dtype=np.int64)
    if count == 0 or r == 0:
        return kept[:0], W, V, beta
    rows = np.empty((count, A.shape[1]))
    for c in range(count):
        rows[c] = A[candidates[c]]
    all_projected = rows @ Z
    if pending_rank > 0:
        apply_reflectors_right(all_projected, pending_V, pending_beta, pending_rank)
        all_projected = np.ascontiguousarray(all_projected[:, pending_rank:])
    n_kept = 0
    for c in range(count):
        if n_kept == r:
            break  # the space is full: every further row depends on the kept ones
        i = candidates[c]
        w = W[n_kept]  # filled in place; overwritten by the next row if dependent
        w[:] = all_projected[c]
        for j in range(n_kept):
            v = V[j, j:]
            tail = w[j:]
            axpy(-beta[j] * dot(v, tail), v, tail)
        tail = w[n_kept:]
        length = np.sqrt(dot(tail, tail))
        if length > rank_threshold * max(row_norm[i], 1.0):
            v = V[n_kept, n_kept:]
            v[:] = tail
            head = length if v[0] >= 0.0 else -length
            v[0] += head
            beta[n_kept] = 2.0 / dot(v, v)
            tail[0] = -head
            tail[1:] = 0.0
            kept[n_kept] = i
            n_kept += 1
    return kept[:n_kept], W[:n_kept], V[:n_kept], beta[:n_kept]


@njit(cache=True)
def target_violated_rows(Ax, lower, upper, tolerance, first, last, side):
    """Put the inactive rows first..last-1 that violate their interval at the bound they cross
    (the primal search needs every inactive row inside its interval)."""
    for i in range(first, last):
        if side[i] == INACTIVE:
            if Ax[i] > upper[i] + tolerance[i]:
                side[i] = AT_UPPER
            elif Ax[i] < lower[i] - tolerance[i]:
                side[i] = AT_LOWER


@njit(cache=True)
def guess_sides(warm, first, last, lower, upper, role, side):
    """The guessed working set of a level: its own inequality rows and the hard rows take
    their side of the warm start (``warm``, the previous call's activity at this level).

    A helper, not an inline loop: inline, LLVM compiled the whole warm path ~2 µs per
    level slower than the cold one for the same work."""
    for i in range(first, last):
        side[i] = EQUALITY if lower[i] == upper[i] else warm[i]
    for i in range(first):
        if role[i] == HARD:
            side[i] = warm[i]


@njit(cache=True)
def drop_rows_off_bound(side, role, Ax, lower, upper, hard_lower, hard_upper, tolerance,
                        first, last):
    """First warm trial: the guessed inequality rows that x is not on (a hard row off its
    bound, a row of the level strictly inside its interval) are left out. Returns how many.

    A level that can hold a row at its bound or not (zero multiplier) keeps whatever the
    guess says; without this the guess of a degenerate row, once in, was passed on from
    call to call, the trial pulling x to the bound at the row's level and a lower level
    releasing it (waist: two joint-limit rows over five levels, ~25 µs a call)."""
    dropped = 0
    for i in range(last):
        s = side[i]
        if s != AT_UPPER and s != AT_LOWER:
            continue
        if i < first:
            if role[i] != HARD:
                continue
            bound = hard_upper[i] if s == AT_UPPER else hard_lower[i]
            off = abs(Ax[i] - bound) > tolerance[i]
        elif s == AT_UPPER:
            off = upper[i] - Ax[i] > tolerance[i]
        else:
            off = Ax[i] - lower[i] > tolerance[i]
        if off:
            side[i] = INACTIVE
            dropped += 1
    return dropped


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
):
    """Solve the stacked hierarchy (module docstring).

    ``min_norm``: after the levels of ``ends``, one more level spends the last freedom on
    min ||x||: the rows I x = 0, never stored (its step is the projection of -x on the
    current basis B, its gradient x).

    Returns (x, w, activity, iterations, status, trial_failures): w the signed row
    violations at x, activity[k, i] the working-set side of row i at the end of level k
    (±1 at upper/lower, 2 equality, 0 inactive), the warm start of the next call.

    Cost: the row values Ax of the rows of levels 0..k are kept by Ax += α A p (one product
    with those rows per step; a level's rows get their values from x when it starts); a
    level with no row in its working set and no hard row to move to (p = 0) costs no
    factorisation and no product.
    """
    m, n = A.shape
    n_real = ends.shape[0] - 1
    n_levels = n_real + 1 if min_norm else n_real
    row_norm = np.empty(m)
    for i in range(m):
        row_norm[i] = np.sqrt(dot(A[i], A[i]))
    tolerance = feasibility_tolerance * np.maximum(row_norm, 1.0)
    x = np.zeros(n)
    Ax = np.zeros(m)
    Z = np.eye(n)
    identity = True  # Z is still I (no level fixed a row yet): products with it skipped
    role = np.zeros(m, dtype=np.int8)
    side = np.zeros(m, dtype=np.int8)
    hard_lower = lower.copy()
    hard_upper = upper.copy()
    activity = np.zeros((n_levels, m), dtype=np.int8)
    iterations = 0
    trial_failures = 0
    status = STATUS_OPTIMAL
    candidates = np.empty(m, dtype=np.int64)
    passive = np.zeros(m, dtype=np.bool_)
    late = np.zeros(m, dtype=np.bool_)
    released = -1
    soft = np.empty(m, dtype=np.int64)
    target = np.empty(m)
    soft_V = np.zeros((0, n))
    soft_beta = np.zeros(0)
    soft_rank = 0
    pending_V = np.zeros((0, n))
    pending_beta = np.zeros(0)
    pending_rank = 0
    reusable = False
    n_soft = 0
    zero_p = np.zeros(n)
    zero_Ap = np.zeros(m)

    for k in range(n_levels):
        norm_level = min_norm and k == n_real
        first = ends[k] if k < n_real else m
        last = ends[k + 1] if k < n_real else m
        late[:] = False
        if last > first:
            Ax[first:last] = rows_times(A, first, last, x)  # rows below the level are not kept current
        released = -1
        # warm start: trial 2 = the guess without the rows x is off, 1 = the whole
        # guess, 0 = the primal search
        trial = 0
        if use_warm:
            guess_sides(warm_activity[k], first, last, lower, upper, role, side)
            trial = 1
            if drop_rows_off_bound(side, role, Ax, lower, upper, hard_lower, hard_upper,
                                   tolerance, first, last) > 0:
                trial = 2
        else:
            for i in range(first, last):
                side[i] = EQUALITY if lower[i] == upper[i] else INACTIVE
            target_violated_rows(Ax, lower, upper, tolerance, first, last, side)

        while True:
            n_soft = 0
            soft_scale = 1.0
            for i in range(first, last):
                if side[i] != INACTIVE:
                    soft[n_soft] = i
                    target[n_soft] = lower[i] if side[i] == AT_LOWER else upper[i]
                    soft_scale = max(soft_scale, row_norm[i])
                    n_soft += 1
            S = soft[:n_soft]
            count = 0
            for i in range(first):
                passive[i] = False
                if role[i] == HARD and side[i] != INACTIVE and not late[i]:
                    candidates[count] = i
                    count += 1
            for i in range(first):  # rows re-added right after their release: factored last
                if role[i] == HARD and side[i] != INACTIVE and late[i]:
                    candidates[count] = i
                    count += 1
            if count == 0:
                hard = candidates[:0]
            else:
                hard, W_h, V_h, beta_h = independent_hard_rows(
                    A, Z, pending_V, pending_beta, pending_rank, candidates, count, row_norm,
                    rank_threshold,
                )
            # rows of the working set whose projection depends on the kept ones stay in it
            # (passive: not factored, no multiplier); dropping them made the ratio test
            # re-add them at a zero step, forever (cycling on degenerate force bounds)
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
                gap = np.zeros(n_hard)
                for c in range(n_hard):
                    i = hard[c]
                    bound = hard_upper[i] if side[i] == AT_UPPER else hard_lower[i]
                    if abs(bound - Ax[i]) > tolerance[i]:
                        gap[c] = bound - Ax[i]
                        any_gap = True
                if any_gap:
                    # (A_H Z) q = gap with q = Q [u; 0]: W_h[:n_hard, :n_hard] u = gap
                    z = np.zeros(Z.shape[1] - pending_rank)
                    z[:n_hard] = solve_lower(W_h, n_hard, gap)
                    offset = to_x(Z, pending_V, pending_beta, pending_rank, apply_q(V_h, beta_h, n_hard, z))

            reusable = False
            moving = True
            if norm_level and n_hard == 0:
                # the min-norm level, rows I x = 0: G = B with orthonormal columns, so
                # G⁺ t = Bᵀ t with t = -x; B = Z Q_p[:, rank_p:] with the last fix pending
                w = from_x(Z, pending_V, pending_beta, pending_rank, x)
                p = -to_x(Z, pending_V, pending_beta, pending_rank, w)
            elif norm_level:
                # same with B = Z_eff Q[:, n_hard:]: B Bᵀ v = Z_eff Q E Eᵀ Qᵀ Z_effᵀ v
                w = apply_qt(V_h, beta_h, n_hard, from_x(Z, pending_V, pending_beta, pending_rank, x + offset))
                w[:n_hard] = 0.0
                p = offset - to_x(Z, pending_V, pending_beta, pending_rank, apply_q(V_h, beta_h, n_hard, w))
            elif n_soft == 0:
                p = offset  # min-norm solution of no row: y = 0
                moving = any_gap
            else:
                A_S = np.ascontiguousarray(A[S])
                t = target[:n_soft] - Ax[S]
                if n_hard > 0:
                    t -= A_S @ offset
                G = A_S.copy() if identity else A_S @ Z
                if n_hard > 0:
                    apply_reflectors_right(G, V_h, beta_h, n_hard)
                    G = np.ascontiguousarray(G[:, n_hard:])
                y, soft_V, soft_beta, soft_rank = min_norm_least_squares(
                    G, t, soft_scale, rank_threshold
                )
                if n_hard == 0:
                    p = y if identity else rows_times(Z, 0, n, y)
                else:
                    z = np.zeros(Z.shape[1])
                    z[n_hard:] = y
                    p = offset + rows_times(Z, 0, n, apply_q(V_h, beta_h, n_hard, z))
                # with no hard row B = Z and G = A_S Z: if the level ends here and its
                # pinned rows are exactly S, ker(A_F Z) is already factored
                reusable = n_hard == 0
            if moving:
                Ap = rows_times(A, 0, last, p)
                p_norm = np.sqrt(p @ p)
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
                x += alpha * p
                axpy(alpha, Ap, Ax[:last])
                side[blocking] = blocking_side
                if blocking == released and alpha == 0.0:
                    # anti-cycling: the row just released blocks at a zero step, so its
                    # multiplier was one of several (dependent rows): factor it after the
                    # others, it turns passive if it depends on them
                    late[blocking] = True
                released = -1
                iterations += 1
                if iterations >= max_iterations:
                    status = STATUS_ITERATION_LIMIT
                    break
                continue

            if p_norm > 0.0:
                x += p
                axpy(1.0, Ap, Ax[:last])
            changed = False
            for c in range(n_soft):
                i = S[c]
                if side[i] == AT_UPPER and Ax[i] - upper[i] < -tolerance[i]:
                    side[i] = AT_LOWER if Ax[i] < lower[i] - tolerance[i] else INACTIVE
                    changed = True
                elif side[i] == AT_LOWER and Ax[i] - lower[i] > tolerance[i]:
                    side[i] = AT_UPPER if Ax[i] > upper[i] + tolerance[i] else INACTIVE
                    changed = True
            if not changed and n_hard > 0 and (n_soft > 0 or norm_level):
                # gradient of the level's cost at x (x itself for the min-norm rows I x = 0);
                # with no soft row it is 0, so are the multipliers
                if norm_level:
                    gradient = x.copy()
                else:
                    residual = Ax[S] - target[:n_soft]
                    gradient = np.ascontiguousarray(A[S]).T @ residual
                # (A_H Z)ᵀ μ = -Zᵀ gradient: R_h μ = -(Z Q_h[:, :n_hard])ᵀ gradient
                projected = apply_qt(
                    V_h, beta_h, n_hard, from_x(Z, pending_V, pending_beta, pending_rank, gradient)
                )
                mu = solve_lower_transposed(W_h, n_hard, -projected[:n_hard])
                threshold = dual_tolerance * (1.0 + np.sqrt(gradient @ gradient))
                worst = -1
                worst_value = threshold
                for c in range(n_hard):
                    wrongness = -side[hard[c]] * mu[c]
                    if wrongness > worst_value:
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
        same = reusable and n_fixed == n_soft
        if same:
            for c in range(n_fixed):
                if candidates[c] != soft[c]:
                    same = False
                    break
        fix_rank = 0
        if same:
            fix_V, fix_beta, fix_rank = soft_V, soft_beta, soft_rank
        elif n_fixed > 0 and Z.shape[1] > 0:
            F = candidates[:n_fixed]
            _, fix_V, fix_beta, _, fix_rank = pivoted_lq(
                np.ascontiguousarray(A[F]) @ Z, fixed_scale, rank_threshold
            )
        if fix_rank > 0:
            if min_norm and k == n_levels - 2:
                # the next level is the min-norm one: keep Z ← Z Q[:, rank:] pending, it
                # is only formed if a hard row enters (the projector is applied implicitly)
                pending_V, pending_beta, pending_rank = fix_V, fix_beta, fix_rank
            else:
                Z = basis_times_null(Z, fix_V, fix_beta, fix_rank)
                identity = False
    for v in x:
        if not np.isfinite(v):
            status = STATUS_NUMERICAL_FAILURE
    Ax = rows_times(A, 0, m, x)  # the reported violations from fresh row values, not the running ones
    w = np.zeros(m)
    for i in range(m):
        if Ax[i] > upper[i]:
            w[i] = Ax[i] - upper[i]
        elif Ax[i] < lower[i]:
            w[i] = Ax[i] - lower[i]
    return x, w, activity, iterations, status, trial_failures
