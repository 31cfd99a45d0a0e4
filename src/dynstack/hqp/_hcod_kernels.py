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
``rank_threshold`` × the largest row norm counts as zero (see the factorisations and their
updates below), then takes the longest step α ≤ 1 keeping the inactive rows in their
intervals (a blocking hard row joins H, a blocking soft row joins S at the bound it hits).
After a full step the dual is checked: a soft row whose residual a_i x - b_i has the wrong
sign (its level multiplier; beyond round-off, :data:`ROUNDOFF`) leaves S (or is
retargeted to the other bound when it crossed the whole interval), and a hard row whose multiplier μ, from (A_H Z)ᵀ μ = -Zᵀ A_Sᵀ(A_S x - b_S),
has the wrong sign leaves H. When neither happens the level is optimal; its pinned rows are
added to the fixed set (Z ← Z ker(A_F Z)) and the others become hard rows.

Factorisations: every QR of a transposed block (Mᵀ) is done as a row-pivoted Householder
LQ of M on its contiguous rows (:func:`pivoted_lq`), squared row norms downdated, Q kept
as reflectors (never formed); a step's tall block of full column rank (RED's damping
level) is solved by one column-pivoted QR instead (:func:`tall_full_rank_least_squares`).
B = Z ker(A_H Z) is never formed either: products with it go through the n_hard
reflectors (on the rows of A_S Z and on vectors). A level whose pinned rows are its
working set S with no hard row reuses the factorisation of its last step
for Z ← Z ker(A_S Z). These updates of Z stay *pending*: Z_eff = Z Q_p[:, rank_p:], the
reflectors of every fix since Z was formed in one sequence, applied to the few rows a
small level projects and to vectors (:func:`to_x`, :func:`from_x`); Z_eff is formed, by
one compact-WY block product (:func:`basis_times_null`), when a level has at least n/2
rows to project, or has together with the next level and at least as many rows as that
one, or takes a second step (waist RED: 10 % faster than a Z update per level; the waist
HQP problems, whose damping and torque levels have 32 rows each on n = 94: 5 % faster
than forming it on a level's own rows only; Z = I is never stored or multiplied).

Factorisation updates, within a level's search: its steps differ by one row of the working
set, nearly always a hard row (cold solves of ``benchmarks/bench_hqp.py``: 80 to 250
changes, 97 % of them a hard row joining or leaving H). From the level's first change on
(:data:`UPDATE_AFTER_STEPS`), if it has at least ``update_min_hard_rows`` hard rows in its
working set (:data:`UPDATE_MIN_HARD_ROWS`), the hard rows' factor is updated rather than
refactored. It is then held explicitly (:func:`updated_factor_views`): C = Z Q (r columns,
stored as rows) with A_H C = [L 0], L lower triangular in the factor's row order, and the
soft rows projected on it, A_S C; B = C[:, n_hard:], so that the step, the offset onto the
hard bounds and the multipliers are products with columns of C (:func:`updated_step`,
:func:`updated_hard_gradient`). It starts from the last refactored step's factor, its
reflectors turned into C by one compact-WY product (:func:`reflected_basis`, about the
cost of one refactorisation), then follows the working set (:func:`update_hard_factor`):

* a hard row joining H (:func:`append_hard_row`): its coordinates w = a C give L's new row;
  if the rest w[n_hard:] is at most ``rank_threshold`` × max(||a||, 1), the test of the
  refactoring path (:func:`independent_hard_rows`), the row is dependent (passive), else
  one Householder reflector on the columns n_hard: of C and of A_S C maps it onto the new
  diagonal: O(n r), where the refactorisation costs O(n_hard (n_hard + n_soft) r);
* a factored row leaving H (:func:`remove_hard_row`): deleted from L, the rows below (one
  entry right of the diagonal each) restored by Givens rotations of adjacent columns of C,
  A_S C and L; the diagonals only grow, so the remaining rows stay above the threshold.
  The dependent rows are then tried again (they may be independent now), in their order;
* a dependent row leaving: nothing to factor; several changes at once (a warm start's
  trials): the same operations, row by row;
* a change of the soft rows S (rare): A_S C is projected again (one matrix product).

Still refactored: the soft block G = A_S B = (A_S C)[:, n_hard:], by :func:`pivoted_lq` at
every step (B changes with every hard row; G is small when many hard rows are factored:
38 × 4 on the n = 94 benchmark), the first step of every level (but for the rows reused,
see below), every step of a level with
fewer hard rows (below the threshold the switch costs more than it saves: the control
loop's problems, whose levels take 0 to 2 steps, stay on the refactoring path), and the
fixed rows at the level's end (Z ← Z ker(A_F Z)); the updated factor lives for one level.
There is no periodic refactorisation: after 3000 random appends and removals at n = 94,
CᵀC = I and A_H C = [L 0] hold to 2e-14 (the tests compare the updated factor with fresh
factorisations of the same rows to 1e-10). The factor keeps its rows in the order they
joined (the refactoring path: index order), so where rows depend on each other (a full
space) another row may be the passive one and the search take another path to the same
optimum: cold ``bench_hqp.py``, n = 94: 223 changes (median; 218 refactoring), 409 at most
(316); x the same to 1e-12 on its 400 problems. Cold solves there: 1950 → 680 µs (n = 44)
and 27700 → 4300 µs (n = 94), 3.0 and 2.0 × daqp's time (from 7.7 and 12.8).

Reuse of the refactorisation (:func:`independent_hard_rows`), between the passes of a
level and between levels: the factorisation is sequential (a row is kept, with its
reflector, or found dependent from the rows before it and the basis only), so a call whose
leading candidates are those of the last call on the same basis (no fix and no Z formed
since) keeps their factor and factors the rest only. A warm trial's pass lists the rows of
the last factorisation first (:func:`hard_candidates`, then the others in index order), so
that the whole guess after a failed first trial factors only the rows that trial left out,
and a level below one that fixed no row (the inequality levels of a whole-body hierarchy)
only the rows that became hard. The primal search keeps index order. After a level that
fixes rows everything is refactored: Z_new = Z N changes every carried row's projection,
A_H Z_new = [L 0] Q_hᵀ N, a dense block to triangularise again (the fixed rows come first
in the factor, for the passive rows' test). In a full space, where the order decides which
rows are passive, a warm start may take another path to the same optimum than in index
order (``bench_hqp.py`` n = 44: 2 → 0 iterations median, 106 → 85 at most; x the same to
1e-15 on its problems). ``bench_hqp.py`` warm (medians, alternating runs, with
:data:`ROW_BLOCK`), n = 94, 0 iterations (both trials of every level were refactored from
scratch): 1920-2020 → 1170-1380 µs, 0.50 → 0.33 × cold, 1.04-1.10 → 0.64 × daqp; n = 44:
220-245 → 195 µs, 0.96-0.98 × daqp. The control loop's problems (``bench_hqp_real.py``,
levels of 0 to 2 steps) are unchanged within the noise.

Workspace: the kernel allocates nothing. It works in the arrays of :func:`make_workspace`
(allocated once per problem shape by the caller) and writes its outputs into arrays the
caller passes (waist RED: 160 allocations per solve before).

The min-norm level (rows I x = 0, after the last level) is never stored: its step is the
projection p = -B Bᵀ x (B = Z_eff Q[:, n_hard:] with hard rows), its gradient x, with the same
ratio test and multipliers as any level.

Warm start (guess and verify): each level starts from the previous call's working set of
that level. The first trial leaves out the guessed inequality rows that x is not on (a
level that can hold a row at its bound or not keeps it forever otherwise); if its step is
infeasible, the whole guess is tried; if that is infeasible too, the primal search goes
on from x. An accepted trial takes its full step without a ratio test; the dual check
after it is the same as for any step, so the answer is the cold one. The whole guess
reuses the first trial's factor of the hard rows (see the reuse above).

Cost (waist RED, n = 44): the row values Ax are updated by α A p (on the rows read again:
not the fixed ones), a level with nothing in its working set and nothing to move costs no
factorisation, and the loops run over 1-D slices (:func:`dot`, :func:`axpy`) that LLVM
vectorises.

Anti-cycling: hard rows of the working set whose projection depends on the factored ones
(:func:`independent_hard_rows`) stay in the working set as *passive* rows: not factored,
no multiplier, checked by the warm trial like inactive rows and ignored by the ratio test
while they sit at their bound. Dropping them instead (as before) let the ratio test re-add
them at a zero step, forever (degenerate force bounds of double support). A released row
that the ratio test brings back at a zero step is factored after the others (*late*); if
it comes back at a zero step a second time it is *kept*: not released again in that
level. Its multiplier ignored the passive rows and x had not moved: the warm start of one
arm_step cycle with saturated torque limits released and re-added such a row until the
iteration cap (2010 changes, 35 cold; ``tests/hqp/test_warm_start_cycling.py``).
"""

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def _address_as_pointer(typingctx, address):
    """The integer ``address`` as a void pointer (for :func:`numba.carray`)."""
    def codegen(context, builder, signature, arguments):
        return builder.inttoptr(arguments[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen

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


NORM_RECOMPUTE = 1.5e-8
"""A downdated squared row norm that fell below this × its value when last computed is
recomputed from scratch (cancellation guard of the pivoted factorisation; about √eps, the
criterion of LAPACK's ``laqp2``). The stop of the factorisation (the rank) is decided on
norms computed from scratch, never on downdated ones. (0.05 before: a recomputation of
most rows at every step, 60 % of the factorisation time on the 32-row damping level.)"""

TALL_RATIO = 2
""":func:`pivoted_lq` factors M transposed when it has at least this many times more rows
than live columns (32 × 7: 2.7 → 1.8 µs; 12 × 7: 1.2 → 1.1; 32 × 24: 7.3 → 7.9)."""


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
def rows_times(M, first, last, x, out):
    """out[:last - first] ← M[first:last] x as one dot per row (M with contiguous rows):
    faster than the BLAS call for the small blocks here (3 rows: 5x; 84 x 44: same).
    Returns that view of out."""
    result = out[: last - first]
    for i in range(first, last):
        result[i - first] = dot(M[i], x)
    return result


@njit(cache=True, fastmath=True)
def moving_rows_times(A, first, last, role, p, out):
    """out[:last] ← A[:last] p on the rows whose value is read again: the rows of the level
    (from ``first``) and the hard rows above it; 0 for the fixed rows (A_F p = 0 by
    construction, and their values are never read after their level)."""
    result = out[:last]
    for i in range(first):
        result[i] = dot(A[i], p) if role[i] == HARD else 0.0
    for i in range(first, last):
        result[i] = dot(A[i], p)
    return result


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


@njit(cache=True)
def matrix_view(buffer, rows, cols):
    """The first rows × cols entries of the flat workspace ``buffer`` as a C-contiguous
    (rows, cols) matrix (a view: no allocation)."""
    return buffer[: rows * cols].reshape((rows, cols))


@njit(cache=True)
def workspace_matrix(buffer, rows, cols):
    """:func:`matrix_view` of an unmanaged ``buffer`` (:func:`unmanaged`), without numba's
    ``reshape`` (a call to its C helper: 18 ns, against 1 here; about a hundred of them in
    a warm waist solve). Like ``buffer``, the view has no reference count: only for
    :func:`solve_hierarchy`'s own workspace, whose views never leave the call."""
    if rows * cols > buffer.shape[0]:
        raise ValueError("workspace_matrix: the workspace is too small")
    return carray(_address_as_pointer(buffer.ctypes.data), (rows, cols), np.float64)


@njit(cache=True)
def unmanaged(array):
    """``array`` (C-contiguous, any dtype) as an unmanaged view: one without a reference
    count, whose own views (slices, rows, ``matrix_view``) cost no atomic increment and
    decrement either. :func:`solve_hierarchy` and the fused cycle
    (:func:`dynstack.formulations._cycle_kernels.red_cycle_solved`) take their arguments
    so: the atomic reference counting of the views made in their loops was about 15 % of
    a warm waist RED solve (70.8 → 59 µs with A and the workspace unmanaged). A view must
    not outlive ``array``: those kernels return none to Python (their arrays are made
    there)."""
    if not array.flags.c_contiguous:
        raise ValueError("unmanaged: the array must be C-contiguous")
    return carray(_address_as_pointer(array.ctypes.data), array.shape, array.dtype)


@njit(cache=True)
def trailing_columns(G, count, buffer):
    """G[:, count:] copied, contiguous, into the flat ``buffer`` (not G's memory)."""
    out = matrix_view(buffer, G.shape[0], G.shape[1] - count)
    out[:] = G[:, count:]
    return out


@njit(cache=True)
def live_width(M):
    """1 + the last column of M with a nonzero entry (0 for a zero M): the factorisations
    skip M's zero trailing columns (RED's task rows below the force level have no ψ
    entry, and x = (u, ψ) puts ψ last)."""
    h, r = M.shape
    width = 0
    for c in range(h):
        row = M[c]
        for q in range(r - 1, width - 1, -1):
            if row[q] != 0.0:
                width = q + 1
                break
    return width


@njit(cache=True, fastmath=True)
def pivoted_lq(M, scale, rank_threshold, V_buffer, beta, perm, norms, reference,
               transposed_buffer, column):
    """Row-pivoted Householder LQ of M (h, r): the column-pivoted QR of Mᵀ, computed on the
    contiguous rows of M, in place (M is overwritten by W; callers pass temporaries).

    ``Mᵀ[:, perm] = Q R`` with ``Q = H_0 ⋯ H_{rank-1}``, ``H_j = I - β_j v_j v_jᵀ`` (v_j zero
    before entry j, stored in ``V[j]``). Stops at the first pivot row of norm
    <= rank_threshold·scale: that count is the rank. Returns (W, V, beta, perm, rank) with
    ``W = M[perm] Q``: ``W[:rank, :rank]`` is Rᵀ (lower triangular) and ``W[rank:, :rank]``
    the rest of the first rank columns of M[perm] Q. Squared row norms are downdated, with
    recomputation when cancellation exceeds :data:`NORM_RECOMPUTE`.

    Only the first w = :func:`live_width` columns are factored (the others are zero, and so
    are the reflectors' entries there). A tall M (h ≥ :data:`TALL_RATIO` w) is factored
    transposed (:func:`transposed_pivoted_lq`).

    Workspace: V in the flat ``V_buffer`` (≥ min(h, r) r entries), ``beta`` (≥ min(h, r)),
    ``perm``, ``norms``, ``reference`` (≥ h); the returned V, beta, perm are views of them;
    for a tall M, ``transposed_buffer`` (flat, ≥ h w) and ``column`` (≥ h).
    """
    width = live_width(M)
    if M.shape[0] >= TALL_RATIO * width:
        return transposed_pivoted_lq(M, width, scale, rank_threshold, V_buffer, beta, perm,
                                     norms, reference, transposed_buffer, column)
    return rowwise_pivoted_lq(M, width, scale, rank_threshold, V_buffer, beta, perm, norms,
                              reference)


@njit(cache=True, fastmath=True)
def rowwise_pivoted_lq(M, width, scale, rank_threshold, V_buffer, beta, perm, norms,
                       reference):
    """:func:`pivoted_lq` on the rows of M (w = ``width`` live columns): each reflector is
    applied to the rows below its pivot, M[c, j:w]."""
    h, r = M.shape
    W = M
    size = min(h, width)
    V = matrix_view(V_buffer, size, r)  # only V[j, j:] and beta[:rank] are ever read
    beta = beta[:size]
    perm = perm[:h]
    for c in range(h):
        perm[c] = c
        total = dot(W[c, :width], W[c, :width])
        norms[c] = total
        reference[c] = total
    limit = (rank_threshold * scale) ** 2
    rank = 0
    exact = True  # norms[j:] computed from scratch (not downdated) since the last step
    j = 0
    while j < size:
        pivot = largest_from(norms, j, h)
        head_row = W[pivot, j:width]
        length_squared = dot(head_row, head_row)
        if length_squared <= limit or not length_squared > 0.0:
            if exact:
                break  # the rank: every remaining row is below the threshold
            for c in range(j, h):  # decide on exact norms, not on downdated ones
                norms[c] = dot(W[c, j:width], W[c, j:width])
                reference[c] = norms[c]
            exact = True
            continue
        exact = False
        if pivot != j:
            for q in range(width):
                W[j, q], W[pivot, q] = W[pivot, q], W[j, q]
            pivot_moved(perm, norms, reference, j, pivot)
        head_row = W[j, j:width]
        length = np.sqrt(length_squared)
        V[j, width:] = 0.0
        v = V[j, j:width]
        v[:] = head_row
        head = length if v[0] >= 0.0 else -length
        v[0] += head
        b = 2.0 / dot(v, v)
        beta[j] = b
        head_row[0] = -head
        head_row[1:] = 0.0
        for c in range(j + 1, h):
            row = W[c, j:width]
            axpy(-b * dot(row, v), v, row)
            norms[c] -= row[0] * row[0]
        # a separate loop: with this branch inside the one above, LLVM compiled that
        # loop twice as slow
        for c in range(j + 1, h):
            if norms[c] <= NORM_RECOMPUTE * reference[c]:
                norms[c] = dot(W[c, j + 1 : width], W[c, j + 1 : width])
                reference[c] = norms[c]
        rank += 1
        j += 1
    return W, V, beta, perm, rank


@njit(cache=True, inline="always")
def largest_from(values, start, stop):
    """The index of the largest of values[start:stop], the first of equal ones (the pivot
    rule of both :func:`pivoted_lq` variants)."""
    best, index = values[start], start
    for c in range(start + 1, stop):
        if values[c] > best:
            best, index = values[c], c
    return index


@njit(cache=True, inline="always")
def pivot_moved(perm, norms, reference, j, pivot):
    """The bookkeeping of a pivot swap (row ``pivot`` to position j, the rows themselves
    swapped by the caller): the permutation, and the norms of the row moved to ``pivot``
    (the pivot's own are not read again)."""
    perm[j], perm[pivot] = perm[pivot], perm[j]
    norms[pivot] = norms[j]
    reference[pivot] = reference[j]


@njit(cache=True, fastmath=True, inline="always")
def squares_added(x, out):
    """out += x² entrywise."""
    for i in range(x.shape[0]):
        out[i] += x[i] * x[i]


@njit(cache=True)
def transposed_live_columns(M, width, buffer):
    """M[:, :width]ᵀ (width × h) in the flat ``buffer``: what the factorisations of a tall
    block work on (contiguous rows h long, :func:`transposed_pivoted_lq`,
    :func:`tall_full_rank_least_squares`)."""
    h = M.shape[0]
    T = matrix_view(buffer, width, h)
    for c in range(h):
        row = M[c]
        for q in range(width):
            T[q, c] = row[q]
    return T


@njit(cache=True, fastmath=True)
def transposed_pivoted_lq(M, width, scale, rank_threshold, V_buffer, beta, perm, norms,
                          reference, transposed_buffer, column):
    """:func:`pivoted_lq` of a tall M (h rows, w = ``width`` live columns, h ≫ w), on
    T = M[:, :w]ᵀ (w × h, in the flat ``transposed_buffer``): the same pivots, rank and
    reflectors, but each reflector is applied to T's rows, contiguous and h long, rather
    than to the short rows of M (``column`` (≥ h) holds vᵀ T). W is written back into M.
    RED's damping level (32 rows on 7 to 9 live columns, twice per solve): 2.7 → 1.8 µs;
    on a square block it is slower (the rows of M are as long)."""
    h, r = M.shape
    size = min(h, width)
    V = matrix_view(V_buffer, size, r)
    beta = beta[:size]
    perm = perm[:h]
    T = transposed_live_columns(M, width, transposed_buffer)
    for c in range(h):
        perm[c] = c
        norms[c] = 0.0
    for q in range(width):
        squares_added(T[q], norms[:h])
    for c in range(h):
        reference[c] = norms[c]
    limit = (rank_threshold * scale) ** 2
    rank = 0
    exact = True
    j = 0
    while j < size:
        pivot = largest_from(norms, j, h)
        length_squared = 0.0
        for q in range(j, width):
            length_squared += T[q, pivot] * T[q, pivot]
        if length_squared <= limit or not length_squared > 0.0:
            if exact:
                break
            for c in range(j, h):
                norms[c] = 0.0
            for q in range(j, width):
                squares_added(T[q, j:h], norms[j:h])
            for c in range(j, h):
                reference[c] = norms[c]
            exact = True
            continue
        exact = False
        if pivot != j:
            for q in range(width):
                T[q, j], T[q, pivot] = T[q, pivot], T[q, j]
            pivot_moved(perm, norms, reference, j, pivot)
        length = np.sqrt(length_squared)
        V[j, width:] = 0.0
        v = V[j, j:width]
        for q in range(j, width):
            v[q - j] = T[q, j]
        head = length if v[0] >= 0.0 else -length
        v[0] += head
        b = 2.0 / dot(v, v)
        beta[j] = b
        T[j, j] = -head
        for q in range(j + 1, width):
            T[q, j] = 0.0
        if j + 1 < h:
            d = column[: h - j - 1]
            d[:] = 0.0
            for q in range(j, width):
                axpy(v[q - j], T[q, j + 1 : h], d)
            for q in range(j, width):
                axpy(-b * v[q - j], d, T[q, j + 1 : h])
            head_row = T[j]
            for c in range(j + 1, h):
                norms[c] -= head_row[c] * head_row[c]
            for c in range(j + 1, h):
                if norms[c] <= NORM_RECOMPUTE * reference[c]:
                    total = 0.0
                    for q in range(j + 1, width):
                        total += T[q, c] * T[q, c]
                    norms[c] = total
                    reference[c] = total
        rank += 1
        j += 1
    for c in range(h):
        row = M[c]
        for q in range(width):
            row[q] = T[q, c]
    return M, V, beta, perm, rank


@njit(cache=True)
def reflector_width(V, count):
    """1 + the last coordinate any of the reflectors V[:count] acts on (V[j, :j] is not
    read: zero by convention); at least ``count``. Q = H_0 ⋯ H_{count-1} is the identity
    on the coordinates from there on: products with Q skip them."""
    r = V.shape[1]
    width = count
    for j in range(count):
        row = V[j]
        for q in range(r - 1, max(width, j) - 1, -1):
            if row[q] != 0.0:
                width = q + 1
                break
    return width


@njit(cache=True, fastmath=True)
def apply_reflectors_right(X, V, beta, count):
    """X ← X H_0 ⋯ H_{count-1} in place (X (p, r), rows contiguous): X Q of :func:`pivoted_lq`,
    on the coordinates the reflectors act on only (:func:`reflector_width`).

    Four rows at a time (each reflector read once for the four, four sums in one loop),
    the rows left over one by one; each row's sums are those of :func:`dot` and
    :func:`axpy`, so the result is the same to the bit. 32 rows × 44, 19 reflectors:
    8.0 → 6.5 µs; 60 × 94, 40 reflectors: 48 → 40 µs."""
    p = X.shape[0]
    width = reflector_width(V, count)
    for j in range(count):
        v = V[j, j:width]
        b = beta[j]
        w = v.shape[0]
        i = 0
        while i + 4 <= p:
            r0, r1 = X[i, j:width], X[i + 1, j:width]
            r2, r3 = X[i + 2, j:width], X[i + 3, j:width]
            d0 = d1 = d2 = d3 = 0.0
            for q in range(w):
                vq = v[q]
                d0 += r0[q] * vq
                d1 += r1[q] * vq
                d2 += r2[q] * vq
                d3 += r3[q] * vq
            d0, d1, d2, d3 = -b * d0, -b * d1, -b * d2, -b * d3
            for q in range(w):
                vq = v[q]
                r0[q] += d0 * vq
                r1[q] += d1 * vq
                r2[q] += d2 * vq
                r3[q] += d3 * vq
            i += 4
        for k in range(i, p):
            row = X[k, j:width]
            axpy(-b * dot(row, v), v, row)


@njit(cache=True, fastmath=True)
def apply_reflectors_left(V, beta, count, Y):
    """Y ← H_0 ⋯ H_{count-1} Y in place (Y (r, c), rows contiguous): Q Y, reflectors last
    first, each as d = vᵀ Y accumulated over the rows (the rows of Y that v_q = 0 leaves
    out skipped: the zero rows of an identity block), then Y[q] −= β v_q d."""
    r, c = Y.shape
    d = np.empty(c)
    for j in range(count - 1, -1, -1):
        v = V[j]
        for k in range(c):
            d[k] = 0.0
        for q in range(j, r):
            if v[q] != 0.0:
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


@njit(cache=True, fastmath=True)
def compact_wy(V, beta, count, r, Y_buffer, T_buffer, S_buffer):
    """The compact WY form of Q = H_0 ⋯ H_{count-1} = I - Yᵀ T Y (LAPACK's ``larft``):
    Y (count, r) the reflector vectors (zeros before their first entry), T (count, count)
    upper triangular with T[:j, j] = -β_j T[:j, :j] (Y Yᵀ)[:j, j], from the Gram matrix
    Y Yᵀ (one matrix product, in ``S_buffer``). In the flat buffers; returns (Y, T)."""
    Y = matrix_view(Y_buffer, count, r)
    T = matrix_view(T_buffer, count, count)
    S = matrix_view(S_buffer, count, count)
    for j in range(count):
        Y[j, :j] = 0.0
        Y[j, j:] = V[j, j:]
    np.dot(Y, Y.T, S)
    T[:] = 0.0
    for j in range(count):
        T[j, j] = beta[j]
        for i in range(j):  # S[j, :j] = S[:j, j] (symmetric): rows of T times a row of S
            T[i, j] = -beta[j] * dot(T[i, i:j], S[j, i:j])
    return Y, T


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


@njit(cache=True, fastmath=True)
def apply_qt_in_place(V, beta, count, y):
    """y ← Qᵀ y = H_{count-1} ⋯ H_0 y."""
    for j in range(count):
        v = V[j, j:]
        tail = y[j:]
        axpy(-beta[j] * dot(v, tail), v, tail)


@njit(cache=True, fastmath=True)
def apply_q_in_place(V, beta, count, y):
    """y ← Q y = H_0 ⋯ H_{count-1} y."""
    for j in range(count - 1, -1, -1):
        v = V[j, j:]
        tail = y[j:]
        axpy(-beta[j] * dot(v, tail), v, tail)


@njit(cache=True)
def apply_q(V, beta, count, z):
    """Q z = H_0 ⋯ H_{count-1} z (returns a new vector)."""
    y = z.copy()
    apply_q_in_place(V, beta, count, y)
    return y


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
def solve_lower(W, count, b, u):
    """u[:count] ← the solution of W[:count, :count] u = b (lower triangular, forward
    substitution); u may be b itself. Returns that view of u."""
    u = u[:count]
    for i in range(count):
        u[i] = (b[i] - dot(W[i, :i], u[:i])) / W[i, i]
    return u


@njit(cache=True, fastmath=True)
def solve_lower_transposed(W, count, u):
    """u[:count] ← the solution of W[:count, :count]ᵀ u = b, b given in u (back
    substitution, by columns: u_i is subtracted from the rest of b once found, so that
    every loop runs over a contiguous row of W). Returns that view of u."""
    u = u[:count]
    for i in range(count - 1, -1, -1):
        u[i] /= W[i, i]
        axpy(-u[i], W[i, :i], u[:i])
    return u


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
                head = length if v[0] >= 0.0 else -length
                v[0] += head
                beta[n_kept] = 2.0 / dot(v, v)
                tail[0] = -head
                tail[1:] = 0.0
                W[n_kept] = w
                kept[n_kept] = i
                n_kept += 1
        start = stop
    return kept[:n_kept], W[:n_kept], V[:n_kept], beta[:n_kept], processed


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
    head = length if v[0] >= 0.0 else -length
    v[0] += head
    beta = 2.0 / dot(v, v)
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
def squared_violation(values, lower, upper, first, last):
    """Σ over rows first..last-1 of the squared distance of ``values[i]`` to [l_i, u_i]."""
    total = 0.0
    for i in range(first, last):
        if values[i] > upper[i]:
            total += (values[i] - upper[i]) ** 2
        elif values[i] < lower[i]:
            total += (values[i] - lower[i]) ** 2
    return total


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
                        first, last, final):
    """First warm trial: the guessed inequality rows that x is not on (a hard row off its
    bound that the warm start's last level had left, ``final``; a row of the level
    strictly inside its interval) are left out. Returns how many.

    A level that can hold a row at its bound or not (zero multiplier) keeps whatever the
    guess says; without this the guess of a degenerate row, once in, was passed on from
    call to call, the trial pulling x to the bound at the row's level and a lower level
    releasing it (waist: two joint-limit rows over five levels, ~25 µs a call). A hard
    row still in the working set at the end of the warm start's solve is kept: x is off
    its bound only because this level's step has not been taken yet (the force rows
    below the hand levels of the RED problems; dropping them made the first trial fail
    at two levels of every warm waist solve, one wasted step each)."""
    dropped = 0
    for i in range(last):
        s = side[i]
        if s != AT_UPPER and s != AT_LOWER:
            continue
        if i < first:
            if role[i] != HARD or final[i] == s:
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
def hard_candidates(role, side, late, first, previous, n_previous, listed, candidates):
    """candidates[:count] ← the hard rows of the working set in the order they are factored
    (:func:`independent_hard_rows`): the rows of ``previous[:n_previous]`` (the list of the
    last factorisation, on the same basis; a warm trial's pass passes it, else
    n_previous = 0) in that order, then the others in index order, then the rows re-added
    right after their release (*late*). A trial's list thus starts with the rows factored
    last (those of the first trial for the whole guess, those of the level above for a
    level without fixed rows above it): their factor is reused. ``listed`` (≥ first):
    scratch flags. Returns count."""
    count = 0
    listed[:first] = False
    for c in range(n_previous):
        i = previous[c]
        if role[i] == HARD and side[i] != INACTIVE and not late[i]:
            candidates[count] = i
            listed[i] = True
            count += 1
    for i in range(first):
        if role[i] == HARD and side[i] != INACTIVE and not late[i] and not listed[i]:
            candidates[count] = i
            count += 1
    for i in range(first):
        if role[i] == HARD and side[i] != INACTIVE and late[i]:
            candidates[count] = i
            count += 1
    return count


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
