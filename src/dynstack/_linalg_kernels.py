"""Dense linear-algebra kernels shared by the solver, the formulations and the simulator.

numba, nopython, cached; this module imports nothing of dynstack (the TSID runner of the
benchmark loads it by path, :func:`dynstack.bench.tsid_runner.projection_kernels`).

Conventions:

* a Householder reflector is H_j = I - β_j v_j v_jᵀ with v_j zero before entry j, stored
  in row j of a matrix V (entries before j are not read); Q = H_0 ⋯ H_{count-1};
* matrices are C-ordered and the loops run over contiguous 1-D slices through :func:`dot`
  and :func:`axpy`, which LLVM vectorises (a loop over a 2-D index with a variable start
  does not vectorise);
* kernels write into caller-provided buffers (flat float arrays carved by
  :func:`matrix_view`) and allocate nothing unless their docstring says so.

The small helpers are ``inline="always"``: inlined into the caller's IR, they take the
caller's ``fastmath`` flags, so a strict-IEEE caller gets strict-IEEE sums.
"""

import numpy as np
from numba import carray, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

NORM_RECOMPUTE = 1.5e-8
"""A downdated squared row norm of :func:`pivoted_qr_rows` that fell below this × its
value when last computed is recomputed from scratch (about √eps, LAPACK ``laqp2``'s
cancellation guard). The rank is decided on norms computed from scratch only."""

TALL_RATIO = 2
""":func:`pivoted_lq` factors M transposed when it has at least this many times more rows
than live columns: the reflectors then act on h-long contiguous rows."""


# ---------------------------------------------------------------------------- memory


@intrinsic
def _address_as_pointer(typingctx, address):
    """The integer ``address`` as a void pointer (for :func:`numba.carray`)."""
    def codegen(context, builder, signature, arguments):
        return builder.inttoptr(arguments[0], cgutils.voidptr_t)
    return types.voidptr(address), codegen


FAST = {"reassoc", "contract", "nsz", "arcp"}
"""The fastmath flags of kernels whose values may be ±inf or NaN, or that test them:
reassociation (vectorised dot products) and fused multiply-adds; NaN and inf keep their
IEEE meaning (no ``nnan``/``ninf``), so positivity and finiteness tests stay exact."""


@njit(cache=True)
def unmanaged(array):
    """``array`` (C-contiguous, any dtype) as a view without a reference count.

    Its own views (slices, rows, :func:`matrix_view`) then cost no atomic increment and
    decrement either: kernels that slice in their loops take their arguments so. The
    view must not outlive ``array`` (never return it to Python)."""
    if not array.flags.c_contiguous:
        raise ValueError("unmanaged: the array must be C-contiguous")
    return carray(_address_as_pointer(array.ctypes.data), array.shape, array.dtype)


@njit(cache=True)
def matrix_view(buffer, rows, cols):
    """The first rows × cols entries of the flat ``buffer`` as a C-contiguous (rows, cols)
    matrix (a view: no allocation)."""
    return buffer[: rows * cols].reshape((rows, cols))


@njit(cache=True)
def workspace_matrix(buffer, rows, cols):
    """:func:`matrix_view` of an :func:`unmanaged` ``buffer`` without numba's ``reshape``
    (a C helper call, ~20 times dearer). Like ``buffer``, it has no reference count:
    only for views that never leave the kernel."""
    if rows * cols > buffer.shape[0]:
        raise ValueError("workspace_matrix: the workspace is too small")
    return carray(_address_as_pointer(buffer.ctypes.data), (rows, cols), np.float64)


# ---------------------------------------------------------------------------- vectors


@njit(cache=True, fastmath=True, inline="always")
def dot(a, b):
    """a · b of two 1-D arrays of the same length."""
    total = 0.0
    for q in range(a.shape[0]):
        total += a[q] * b[q]
    return total


@njit(cache=True, fastmath=True, inline="always")
def axpy(alpha, x, y):
    """y ← y + alpha x in place (1-D arrays of the same length)."""
    for q in range(x.shape[0]):
        y[q] += alpha * x[q]


@njit(cache=True, fastmath=True, inline="always")
def squares_added(x, out):
    """out += x² entrywise."""
    for i in range(x.shape[0]):
        out[i] += x[i] * x[i]


@njit(cache=True, inline="always")
def largest_from(values, start, stop):
    """The index of the largest of values[start:stop], the first of equal ones."""
    best, index = values[start], start
    for c in range(start + 1, stop):
        if values[c] > best:
            best, index = values[c], c
    return index


@njit(cache=True, fastmath=FAST)
def norm(x):
    """||x|| of a 1-D array (NaN or inf for such an x: :data:`FAST`). A compiled call of
    its own, as :func:`row_norms`: a caller compiled without fastmath (the solver's
    driver) gets the vectorised sum of :func:`dot`, which an inlined ``dot`` would lose."""
    return np.sqrt(dot(x, x))


@njit(cache=True, fastmath=FAST)
def row_norms(M, out):
    """out[i] ← ||M[i]|| for every row of M (a compiled call of its own: :func:`norm`).
    Returns out."""
    for i in range(M.shape[0]):
        out[i] = np.sqrt(dot(M[i], M[i]))
    return out


@njit(cache=True, fastmath=True)
def rows_times(M, first, last, x, out):
    """out[:last - first] ← M[first:last] x, one :func:`dot` per row (faster than a BLAS
    call on the small blocks of a control cycle). Returns that view of out."""
    result = out[: last - first]
    for i in range(first, last):
        result[i - first] = dot(M[i], x)
    return result


@njit(cache=True)
def skew(r, out):
    """out (3, 3) ← [r]×, the cross-product matrix: [r]× w = r × w. Returns out."""
    out[0, 0], out[0, 1], out[0, 2] = 0.0, -r[2], r[1]
    out[1, 0], out[1, 1], out[1, 2] = r[2], 0.0, -r[0]
    out[2, 0], out[2, 1], out[2, 2] = -r[1], r[0], 0.0
    return out


# ---------------------------------------------------------------------------- reflectors


@njit(cache=True, fastmath=True, inline="always")
def householder(v, length):
    """Turn x (given in ``v``, ||x|| = ``length`` > 0) into the vector of the reflector
    H = I - β v vᵀ with H x = -head e_0, in place; returns (β, head), head = ±length with
    the sign of x_0 (no cancellation in v_0 = x_0 + head)."""
    head = length if v[0] >= 0.0 else -length
    v[0] += head
    return 2.0 / dot(v, v), head


@njit(cache=True, fastmath=True, inline="always")
def reflect(v, beta, y):
    """y ← (I - β v vᵀ) y (1-D, the same length)."""
    axpy(-beta * dot(y, v), v, y)


@njit(cache=True)
def reflector_width(V, count):
    """1 + the last coordinate any of the reflectors V[:count] acts on, at least ``count``:
    Q is the identity on the coordinates from there on (products with Q skip them)."""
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
    """Q z (a new vector)."""
    y = z.copy()
    apply_q_in_place(V, beta, count, y)
    return y


@njit(cache=True, fastmath=True)
def apply_reflectors_right(X, V, beta, count):
    """X ← X Q in place (X (p, r), rows contiguous), on the coordinates the reflectors act
    on only (:func:`reflector_width`).

    Four rows at a time: each reflector is read once for the four, each row's sums are
    those of :func:`dot` and :func:`axpy` (the same result to the bit as row by row)."""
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
            reflect(v, b, X[k, j:width])


@njit(cache=True, fastmath=True)
def apply_reflectors_left(V, beta, count, Y):
    """Y ← Q Y in place (Y (r, c), rows contiguous), reflectors last first, each as
    d = vᵀ Y over the rows where v is nonzero, then Y[q] -= β v_q d. Allocates d (c,)."""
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
    """Q[:, rank:] (r, r - rank), the reflectors applied to the trailing columns of the
    identity (allocated)."""
    c = r - rank
    Y = np.zeros((r, c))
    for col in range(c):
        Y[rank + col, col] = 1.0
    apply_reflectors_left(V, beta, rank, Y)
    return Y


@njit(cache=True, fastmath=True)
def compact_wy(V, beta, count, r, Y_buffer, T_buffer, S_buffer):
    """Q = I - Yᵀ T Y (LAPACK ``larft``): Y (count, r) the reflector vectors (zeros before
    their first entry), T (count, count) upper triangular, from the Gram matrix Y Yᵀ (in
    ``S_buffer``). In the flat buffers; returns (Y, T)."""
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
        for i in range(j):  # S symmetric: rows of T times a row of S
            T[i, j] = -beta[j] * dot(T[i, i:j], S[j, i:j])
    return Y, T


# ---------------------------------------------------------------------------- triangles


@njit(cache=True, fastmath=True)
def solve_lower(W, count, b, u):
    """u[:count] ← W[:count, :count]⁻¹ b, W lower triangular (forward substitution); u
    may be b. Returns that view of u."""
    u = u[:count]
    for i in range(count):
        u[i] = (b[i] - dot(W[i, :i], u[:i])) / W[i, i]
    return u


@njit(cache=True, fastmath=True)
def solve_lower_transposed(W, count, u):
    """u[:count] ← W[:count, :count]⁻ᵀ b, b given in u (back substitution by the rows of
    W: each loop contiguous). Returns that view of u."""
    u = u[:count]
    for i in range(count - 1, -1, -1):
        u[i] /= W[i, i]
        axpy(-u[i], W[i, :i], u[:i])
    return u


@njit(cache=True, fastmath=True)
def cholesky_solve_in_place(N, count, b):
    """b[:count] ← N⁻¹ b for N[:count, :count] symmetric positive definite (its lower
    triangle read and overwritten by the Cholesky factor L, N = L Lᵀ). Returns False,
    b unchanged, when a pivot is not positive."""
    for j in range(count):
        pivot = N[j, j] - dot(N[j, :j], N[j, :j])
        if not pivot > 0.0:
            return False
        N[j, j] = np.sqrt(pivot)
        for i in range(j + 1, count):
            N[i, j] = (N[i, j] - dot(N[i, :j], N[j, :j])) / N[j, j]
    solve_lower(N, count, b, b)
    solve_lower_transposed(N, count, b)
    return True


# ---------------------------------------------------------------------------- pivoted QR


@njit(cache=True)
def live_width(M):
    """1 + the last column of M with a nonzero entry (0 for a zero M): the factorisations
    skip M's zero trailing columns."""
    h, r = M.shape
    width = 0
    for c in range(h):
        row = M[c]
        for q in range(r - 1, width - 1, -1):
            if row[q] != 0.0:
                width = q + 1
                break
    return width


@njit(cache=True)
def transposed_live_columns(M, width, buffer):
    """M[:, :width]ᵀ (width × h) in the flat ``buffer``, as a :func:`workspace_matrix`
    (only for use while ``buffer`` lives)."""
    h = M.shape[0]
    T = workspace_matrix(buffer, width, h)
    for c in range(h):
        row = M[c]
        for q in range(width):
            T[q, c] = row[q]
    return T


@njit(cache=True, fastmath=True)
def pivoted_lq(M, scale, rank_threshold, V_buffer, beta, perm, norms, reference,
               transposed_buffer, column):
    """:func:`pivoted_qr_rows` of M on its live columns (:func:`live_width`), transposed
    when M has at least :data:`TALL_RATIO` times more rows than live columns."""
    width = live_width(M)
    if M.shape[0] >= TALL_RATIO * width:  # a constant flag each: the branches fold away
        return pivoted_qr_rows(M, width, True, scale, rank_threshold, V_buffer, beta, perm,
                               norms, reference, transposed_buffer, column)
    return pivoted_qr_rows(M, width, False, scale, rank_threshold, V_buffer, beta, perm,
                           norms, reference, transposed_buffer, column)


@njit(cache=True, fastmath=True, inline="always")
def _exact_norms(M, T, transposed, j, width, norms, reference):
    """norms[c] = reference[c] ← ||M[c, j:width]||² for c ≥ j, computed from scratch."""
    h = norms.shape[0]
    if transposed:
        for c in range(j, h):
            norms[c] = 0.0
        for q in range(j, width):
            squares_added(T[q, j:h], norms[j:h])
        for c in range(j, h):
            reference[c] = norms[c]
    else:
        for c in range(j, h):
            norms[c] = dot(M[c, j:width], M[c, j:width])
            reference[c] = norms[c]


@njit(cache=True, fastmath=True, inline="always")
def _row_length_squared(M, T, transposed, c, j, width):
    """||M[c, j:width]||², from scratch."""
    if not transposed:
        return dot(M[c, j:width], M[c, j:width])
    total = 0.0
    for q in range(j, width):
        total += T[q, c] * T[q, c]
    return total


@njit(cache=True, fastmath=True, inline="always")
def _swap_rows(M, T, transposed, j, pivot, width):
    """Rows j and ``pivot`` of M (columns of T) exchanged."""
    if transposed:
        for q in range(width):
            T[q, j], T[q, pivot] = T[q, pivot], T[q, j]
    else:
        for q in range(width):
            M[j, q], M[pivot, q] = M[pivot, q], M[j, q]


@njit(cache=True, fastmath=True, inline="always")
def _reflect_pivot_row(M, T, transposed, j, width, length, v):
    """v ← the reflector of row j of M (entries j:width), row j ← [-head, 0, ...]."""
    if transposed:
        for q in range(j, width):
            v[q - j] = T[q, j]
    else:
        v[:] = M[j, j:width]
    b, head = householder(v, length)
    if transposed:
        T[j, j] = -head
        for q in range(j + 1, width):
            T[q, j] = 0.0
    else:
        M[j, j] = -head
        M[j, j + 1 : width] = 0.0
    return b


@njit(cache=True, fastmath=True, inline="always")
def _reflect_rows_below(M, T, transposed, j, width, v, b, norms, reference, column):
    """Rows j+1.. of M (entries j:width) ← times the reflector (v, b), their squared norms
    downdated (recomputed when cancellation passes :data:`NORM_RECOMPUTE`)."""
    h = norms.shape[0]
    if transposed:
        if j + 1 < h:
            d = column[: h - j - 1]  # vᵀ T, accumulated along T's contiguous rows
            d[:] = 0.0
            for q in range(j, width):
                axpy(v[q - j], T[q, j + 1 : h], d)
            for q in range(j, width):
                axpy(-b * v[q - j], d, T[q, j + 1 : h])
            head_row = T[j]
            for c in range(j + 1, h):
                norms[c] -= head_row[c] * head_row[c]
    else:
        for c in range(j + 1, h):
            row = M[c, j:width]
            axpy(-b * dot(row, v), v, row)
            norms[c] -= row[0] * row[0]
    # a separate loop: inside the one above, LLVM compiled it twice as slow
    for c in range(j + 1, h):
        if norms[c] <= NORM_RECOMPUTE * reference[c]:
            norms[c] = _row_length_squared(M, T, transposed, c, j + 1, width)
            reference[c] = norms[c]


@njit(cache=True, fastmath=True, inline="always")
def pivoted_qr_rows(M, width, transposed, scale, rank_threshold, V_buffer, beta, perm,
                    norms, reference, transposed_buffer, column):
    """Row-pivoted Householder LQ of M (h, r) on its first ``width`` columns (the others
    zero), i.e. the column-pivoted QR of Mᵀ; M is overwritten by W.

    ``Mᵀ[:, perm] = Q R`` with Q = H_0 ⋯ H_{rank-1} (reflectors in ``V[j, j:]``, the
    entries from ``width`` on zero). Stops at the first pivot of squared norm
    ≤ (rank_threshold · scale)², decided on norms computed from scratch: that count is
    the rank. Returns (W, V, beta, perm, rank), W = M[perm] Q: ``W[:rank, :rank]`` = Rᵀ
    (lower triangular), ``W[rank:, :rank]`` the rest of M[perm] Q's first columns.

    ``transposed``: the same pivots, reflectors and rank, computed on T = M[:, :width]ᵀ
    (in the flat ``transposed_buffer``, ≥ h · width; ``column`` ≥ h holds vᵀ T), whose
    rows are h long: faster when h ≫ width, and W is written back into M.

    Workspace: ``V_buffer`` (flat, ≥ min(h, width) r), ``beta`` (≥ min(h, width)), ``perm``,
    ``norms``, ``reference`` (≥ h); the returned V, beta, perm are views of them."""
    h, r = M.shape
    size = min(h, width)
    V = matrix_view(V_buffer, size, r)  # only V[j, j:] and beta[:rank] are read
    beta = beta[:size]
    perm = perm[:h]
    T = transposed_live_columns(M, width if transposed else 0, transposed_buffer)
    for c in range(h):
        perm[c] = c
    norms, reference = norms[:h], reference[:h]
    _exact_norms(M, T, transposed, 0, width, norms, reference)
    limit = (rank_threshold * scale) ** 2
    rank = 0
    exact = True  # norms[j:] computed from scratch since the last step
    j = 0
    while j < size:
        pivot = largest_from(norms, j, h)
        length_squared = _row_length_squared(M, T, transposed, pivot, j, width)
        if length_squared <= limit or not length_squared > 0.0:
            if exact:
                break  # the rank: every remaining row is below the threshold
            _exact_norms(M, T, transposed, j, width, norms, reference)
            exact = True
            continue
        exact = False
        if pivot != j:
            _swap_rows(M, T, transposed, j, pivot, width)
            perm[j], perm[pivot] = perm[pivot], perm[j]
            norms[pivot] = norms[j]
            reference[pivot] = reference[j]
        V[j, width:] = 0.0
        v = V[j, j:width]
        b = _reflect_pivot_row(M, T, transposed, j, width, np.sqrt(length_squared), v)
        beta[j] = b
        _reflect_rows_below(M, T, transposed, j, width, v, b, norms, reference, column)
        rank += 1
        j += 1
    if transposed:
        for c in range(h):
            row = M[c]
            for q in range(width):
                row[q] = T[q, c]
    return M, V, beta, perm, rank
