"""numba kernels of the reduced formulation (paper Sec. III): one call builds its maps.

The matrices of a control cycle are small (nv ≈ 40, a few contacts): calling LAPACK
through Python for each of the dozen factorisations and products of :mod:`red` costs
more in call overhead than in arithmetic. :func:`reduce_motion` (steps 1-4) and
:func:`full_rank_force_map` (step 5) do it in compiled code, with plain loops on C-ordered
rows:

1. A = Lᵀ L, the factorisation of a kinematic tree's inertia without fill-in
   (:func:`tree_cholesky`: L lower triangular, L[i, j] ≠ 0 only where dof j is an
   ancestor of dof i); B = L⁻¹, so A⁻¹ = B Bᵀ (eq. 21), is only ever applied by the
   sparse triangular solves of :func:`tree_solve` (Talos: 367 entries in L against 741
   in a dense Cholesky factor, which fills the branches in);
2. Gᵀ = Bᵀ J6ᵀ = L⁻ᵀ J6ᵀ and its column-pivoted Householder QR, Gᵀ Π = Q R, with the
   explicit relative ``rank_threshold`` on the diagonal of R (eq. 24-28);
3. V = Q[:, rank:] (basis of ker G) and δc = Q[:, :rank] R⁻ᵀ (Πᵀ rhs6)[:rank] (eq. 28);
4. B V and B δc, so that q̈ = B V u + B δc (eq. 29);
5. the force map of eq. (36-37) from the 6 base rows of the dynamics (:func:`base_rows`):
   D f = W u + w0 with D = S̄ Jᵀ, W = S̄ B⁻ᵀ V, w0 = S̄ B⁻ᵀ δc + S̄ b and
   S̄ B⁻ᵀ = S̄ Lᵀ = L[:, :6]ᵀ; when D has full row rank (6), the QR of Dᵀ gives
   D⁺ = Q1 R⁻ᵀ Πᵀ and K = Q2 (an orthonormal basis of ker D, the internal forces);
   otherwise the caller takes the SVD path of :mod:`red`.

:func:`reduced_levels` goes one step further for the common case (free floating base,
contacts that can balance it): it also writes the force inequality and every task level
on x (rows on q̈, τ and f) into one stacked array.

Every kernel returns a status instead of raising: ``OK``, ``NOT_POSITIVE_DEFINITE``,
``FORCE_RANK_DEFICIENT``, ``INVALID_LEVELS``.
Inner loops run over 1-D row slices through :mod:`dynstack._linalg_kernels`'s
``dot``/``axpy`` so that LLVM vectorises them; the QR and the products with Q and
null-space bases are its reflector kernels too.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack._linalg_kernels import (FAST, apply_q, apply_reflectors_left, axpy, dot,
                                      null_columns, pivoted_lq, unmanaged)
from dynstack.hqp.level import stacked_valid

OK = 0
NOT_POSITIVE_DEFINITE = 1
FORCE_RANK_DEFICIENT = 2
INVALID_LEVELS = 3


@njit(cache=True, fastmath=FAST)
def tree_cholesky(A, parent, L):
    """L (lower, written in place) with A = Lᵀ L for the joint-space inertia A of a
    kinematic tree; False if A is not positive definite.

    ``parent[i]`` is the dof before dof i on the path to the root (−1 at the root,
    ``parent[i] < i``: :attr:`Robot.parent_dof`). A[i, j] is zero unless one of i, j is an
    ancestor of the other; eliminating from the leaves to the root keeps that pattern, so
    L[i, j] ≠ 0 only for j an ancestor of i and every loop runs along ancestor chains
    (Featherstone's LTL factorisation, "Efficient factorization of the joint-space inertia
    matrix for branched kinematic trees", IJRR 2005). Entries of A outside the pattern
    are not read.
    """
    n = A.shape[0]
    for i in range(n):
        L[i] = 0.0
        j = i
        while j >= 0:
            L[i, j] = A[i, j]
            j = parent[j]
    for k in range(n - 1, -1, -1):
        if not L[k, k] > 0.0:
            return False
        pivot = np.sqrt(L[k, k])
        L[k, k] = pivot
        i = parent[k]
        while i >= 0:
            L[k, i] /= pivot
            i = parent[i]
        i = parent[k]
        while i >= 0:
            factor = L[k, i]
            j = i
            while j >= 0:
                L[i, j] -= factor * L[k, j]
                j = parent[j]
            i = parent[i]
    return True


@njit(cache=True, fastmath=FAST)
def tree_solve(L, parent, B):
    """B ← L⁻¹ B for the factor L of :func:`tree_cholesky` (rows of B, ancestors only)."""
    for i in range(B.shape[0]):
        row = B[i]
        j = parent[i]
        while j >= 0:
            axpy(-L[i, j], B[j], row)
            j = parent[j]
        row *= 1.0 / L[i, i]


@njit(cache=True, fastmath=FAST)
def tree_solve_transposed(L, parent, B):
    """B ← L⁻ᵀ B for the factor L of :func:`tree_cholesky`: from the leaves to the root,
    each solved row is taken off its ancestors' rows."""
    for k in range(B.shape[0] - 1, -1, -1):
        row = B[k]
        row *= 1.0 / L[k, k]
        j = parent[k]
        while j >= 0:
            axpy(-L[k, j], row, B[j])
            j = parent[j]


@njit(cache=True, fastmath=FAST)
def pivoted_householder_qr(M, rank_threshold):
    """Column-pivoted Householder QR of M (n × c), M Π = Q R, stopped at the numerical rank.

    A pivot column whose remaining norm is ≤ ``rank_threshold`` × the first pivot's norm
    counts as zero (the rank is the number of pivots before it). Returns (reflectors
    (rank, n) with H_j = I − β_j v_j v_jᵀ, v_j zero before entry j; beta (rank,);
    R (rank, c) upper trapezoidal in pivoted column order; perm (c,); rank). It is the
    row-pivoted LQ of Mᵀ (:func:`dynstack._linalg_kernels.pivoted_lq`), the first pivot
    being the largest column.
    """
    n, c = M.shape
    columns = M.T.copy()  # rows are the columns of M: contiguous column operations
    size = min(n, c)
    reflectors = np.zeros((size, n))
    beta = np.zeros(size)
    perm = np.empty(c, dtype=np.int64)
    norms, reference, column = np.empty(c), np.empty(c), np.empty(c)
    transposed = np.empty(c * n)
    first = 0.0
    for col in range(c):
        first = max(first, dot(columns[col], columns[col]))
    # the factorisation works on unmanaged views (no atomic reference counting of their
    # row views); the arrays above outlive the call
    _, _, _, _, rank = pivoted_lq(unmanaged(columns), np.sqrt(first), rank_threshold,
                                  unmanaged(reflectors.reshape(size * n)), unmanaged(beta),
                                  unmanaged(perm), unmanaged(norms), unmanaged(reference),
                                  unmanaged(transposed), unmanaged(column))
    R = np.zeros((rank, c))
    for col in range(c):
        for i in range(min(rank, col + 1)):
            R[i, col] = columns[col, i]
    return reflectors[:rank], beta[:rank], R, perm, rank


@njit(cache=True, fastmath=FAST)
def null_basis_and_particular(reflectors, beta, R, perm, rank, rhs, n):
    """V = Q[:, rank:] and y = Q[:, :rank] R1⁻ᵀ (Πᵀ rhs)[:rank] (min-norm solution of the
    pivoted first ``rank`` equations of (Q R Πᵀ)ᵀ y = rhs)."""
    V = null_columns(reflectors, beta, rank, n)
    z = np.zeros(n)
    for i in range(rank):  # R1ᵀ z = (Πᵀ rhs)[:rank], R1ᵀ lower triangular
        total = rhs[perm[i]]
        for k in range(i):
            total -= R[k, i] * z[k]
        z[i] = total / R[i, i]
    return V, apply_q(reflectors, beta, rank, z)


@njit(cache=True, fastmath=FAST)
def reduce_motion(A, parent, J6, rhs6, rank_threshold):
    """Steps 1-4 of the module docstring (``parent``: see :func:`tree_cholesky`).

    Returns (status, L, V, delta_c, BV, B_delta_c, rank_G).
    """
    nv = A.shape[0]
    L = np.empty((nv, nv))
    if not tree_cholesky(A, parent, L):
        empty = np.zeros((0, 0))
        return NOT_POSITIVE_DEFINITE, L, empty, np.zeros(0), empty, np.zeros(0), 0
    if J6.shape[0] == 0:
        V = np.eye(nv)
        delta_c = np.zeros(nv)
        rank = 0
    else:
        Gt = J6.T.copy()
        tree_solve_transposed(L, parent, Gt)
        reflectors, beta, R, perm, rank = pivoted_householder_qr(Gt, rank_threshold)
        V, delta_c = null_basis_and_particular(reflectors, beta, R, perm, rank, rhs6, nv)
    BV = V.copy()
    tree_solve(L, parent, BV)
    B_delta_c = delta_c.copy()
    tree_solve(L, parent, B_delta_c.reshape((nv, 1)))
    return OK, L, V, delta_c, BV, B_delta_c, rank


@njit(cache=True, fastmath=FAST)
def base_rows(L, V, delta_c, b):
    """(W, w0) of the 6 base rows of the dynamics, S̄ Jᵀ f = W u + w0 (eq. 36 with
    B⁻ᵀ = Lᵀ, the force on the robot): W = L[:, :6]ᵀ V, w0 = L[:, :6]ᵀ δc + b[:6]."""
    nv, n_u = V.shape
    W = np.zeros((6, n_u))
    w0 = np.empty(6)
    for r in range(6):
        target = W[r]
        shift = 0.0
        for i in range(r, nv):  # L is lower triangular
            weight = L[i, r]
            if weight != 0.0:
                axpy(weight, V[i], target)
                shift += weight * delta_c[i]
        w0[r] = shift + b[r]
    return W, w0


@njit(cache=True, fastmath=FAST)
def full_rank_force_map(L, J, V, delta_c, b, rank_threshold):
    """Step 5: f = D⁺ (W u + w0) + K ψ, D = S̄ Jᵀ (6 × 3K), when D has full row rank
    (eq. 37).

    (W, w0): the base rows of eq. (36), :func:`base_rows`; J the (3K × nv) point
    Jacobian. Returns (ok, matrix (3K × (n_u + 3K − 6)) = [D⁺ W, K], offset D⁺ w0); ok is
    False when D has rank < 6 (the caller then takes the SVD path, which reports the
    unbalanced directions).
    """
    nf = J.shape[0]
    n_u = V.shape[1]
    W, w0 = base_rows(L, V, delta_c, b)
    # the QR of Dᵀ = J[:, :6]: D = Π Rᵀ Q1ᵀ with R (6 × 6) upper, so D⁺ y = Q1 R⁻ᵀ Πᵀ y
    reflectors, beta, R, perm, rank = pivoted_householder_qr(J[:, :6].copy(), rank_threshold)
    if rank < 6:
        return False, np.zeros((0, 0)), np.zeros(0)
    n_psi = nf - 6
    # [D⁺ W, K] = Q [[R⁻ᵀ Πᵀ W, 0], [0, I]] and D⁺ w0 = Q [R⁻ᵀ Πᵀ w0; 0]: one application
    # of the 6 reflectors to each, both by apply_reflectors_left (no reassociated sum:
    # the compiled cycle and the generic path, which call this from different compiled
    # contexts, round alike; the offset by apply_q_in_place's dot did not)
    matrix = np.zeros((nf, n_u + n_psi))
    offset = np.zeros(nf)
    for i in range(6):  # rows Πᵀ [W, w0], then R⁻ᵀ in place (forward substitution)
        source = perm[i]
        for col in range(n_u):
            matrix[i, col] = W[source, col]
        offset[i] = w0[source]
    for i in range(6):
        row = matrix[i, :n_u]
        for k in range(i):
            factor = R[k, i]
            axpy(-factor, matrix[k, :n_u], row)
            offset[i] -= factor * offset[k]
        inverse = 1.0 / R[i, i]
        row *= inverse
        offset[i] *= inverse
    for col in range(n_psi):
        matrix[6 + col, n_u + col] = 1.0
    apply_reflectors_left(reflectors, beta, 6, matrix)
    apply_reflectors_left(reflectors, beta, 6, offset.reshape((nf, 1)))
    return True, matrix, offset


@njit(cache=True, fastmath=FAST)
def decode_command(BV, B_delta_c, A, b, J, F, f0, x, na):
    """q̈ = B V u + B δc, f = F x + f0 and τ = S (A q̈ + b − Jᵀ f) (eq. 29, 37 and 32),
    u = x[:n_u]. Returns (q̈, τ, f)."""
    nv, n_u = BV.shape
    qdd = B_delta_c.copy()
    for i in range(nv):
        qdd[i] += dot(BV[i], x[:n_u])
    f = f0.copy()
    for k in range(f.shape[0]):
        f[k] += dot(F[k], x)
    first = nv - na
    tau = np.empty(na)
    for i in range(na):
        tau[i] = dot(A[first + i], qdd) + b[first + i]
    for k in range(J.shape[0]):
        if f[k] != 0.0:
            axpy(-f[k], J[k, first:], tau)
    return qdd, tau, f


@njit(cache=True, fastmath=FAST)
def force_inequality_rows(C, F, f0, c_lower):
    """The force inequality (40) on x: C F x ≥ c_lower − C f0, with upper bounds +inf.

    C (rows on the point forces) is sparse, a few entries per row: its zeros are skipped.
    Returns (C F, c_lower − C f0, +inf).
    """
    m, nf = C.shape
    rows = np.zeros((m, F.shape[1]))
    lower = c_lower.copy()
    for i in range(m):
        for k in range(nf):
            if C[i, k] != 0.0:
                axpy(C[i, k], F[k], rows[i])
                lower[i] -= C[i, k] * f0[k]
    return rows, lower, np.full(m, np.inf)


@njit(cache=True, fastmath=FAST)
def torque_map(L, V, delta_c, b, J, F, f0, na):
    """τ = M x + m (eq. 32 with B⁻ᵀ = Lᵀ): M = [S Lᵀ V, 0] − S Jᵀ F and
    m = S (Lᵀ δc + b) − S Jᵀ f0, S the actuated rows (the last ``na``). Returns (M, m)."""
    nv, n_u = V.shape
    nf, n_x = F.shape
    first = nv - na
    M = np.zeros((na, n_x))
    m = np.empty(na)
    for a in range(na):
        j = first + a
        shift = b[j]
        for i in range(j, nv):  # (Lᵀ)[j, i] = L[i, j], zero above the diagonal
            weight = L[i, j]
            if weight != 0.0:
                axpy(weight, V[i], M[a, :n_u])
                shift += weight * delta_c[i]
        for k in range(nf):
            weight = J[k, j]
            if weight != 0.0:
                axpy(-weight, F[k], M[a])
                shift -= weight * f0[k]
        m[a] = shift
    return M, m


@njit(cache=True, fastmath=FAST)
def reduced_levels(A, parent, b, J6, rhs6, J, C, c_lower, E, E_tau, E_f, task_lower, task_upper,
                   rank_threshold, level_ends):
    """Steps 1-5, then the levels on x = (u, ψ), stacked: the force inequality (40) first,
    then the task rows E q̈ + E_tau τ + E_f f ∈ [task_lower, task_upper] as
    (E B V u + E_tau M_τ x + E_f F x) ∈ [· − E B δc − E_tau m_τ − E_f f0] (M_τ, m_τ of
    :func:`torque_map`; E_tau (m × na) and E_f (m × 3K) have 0 rows when no task has
    torque or force rows).

    Returns (status, L, V, delta_c, BV, B_delta_c, rank_G, F, f0, rows, lower, upper) with
    f = F x + f0; status ``FORCE_RANK_DEFICIENT`` (D of rank < 6) leaves the rest unset,
    ``INVALID_LEVELS`` says that the stacked levels (rows ``level_ends[k]:level_ends[k+1]``)
    fail :func:`dynstack.hqp.level.stacked_valid` (a task's NaN, for instance: the caller
    names the level and row).
    """
    empty2, empty1 = np.zeros((0, 0)), np.zeros(0)
    status, L, V, delta_c, BV, B_delta_c, rank = reduce_motion(A, parent, J6, rhs6, rank_threshold)
    if status != OK:
        return status, L, V, delta_c, BV, B_delta_c, rank, empty2, empty1, empty2, empty1, empty1
    full_rank, F, f0 = full_rank_force_map(L, J, V, delta_c, b, rank_threshold)
    if not full_rank:
        return (FORCE_RANK_DEFICIENT, L, V, delta_c, BV, B_delta_c, rank,
                empty2, empty1, empty2, empty1, empty1)
    n_ineq, n_tasks = C.shape[0], E.shape[0]
    nv, n_u = BV.shape
    n_x = F.shape[1]
    rows = np.zeros((n_ineq + n_tasks, n_x))
    lower = np.empty(n_ineq + n_tasks)
    upper = np.empty(n_ineq + n_tasks)
    C_rows, C_lower, C_upper = force_inequality_rows(C, F, f0, c_lower)
    rows[:n_ineq] = C_rows
    lower[:n_ineq] = C_lower
    upper[:n_ineq] = C_upper
    has_tau, has_f = E_tau.shape[0] > 0, E_f.shape[0] > 0
    if has_tau:
        M_tau, m_tau = torque_map(L, V, delta_c, b, J, F, f0, E_tau.shape[1])
    else:
        M_tau, m_tau = empty2, empty1
    for i in range(n_tasks):
        target = rows[n_ineq + i]
        target_u = rows[n_ineq + i, :n_u]
        for k in range(nv):
            if E[i, k] != 0.0:
                axpy(E[i, k], BV[k], target_u)
        shift = dot(E[i], B_delta_c)
        if has_tau:
            for a in range(E_tau.shape[1]):
                if E_tau[i, a] != 0.0:
                    axpy(E_tau[i, a], M_tau[a], target)
                    shift += E_tau[i, a] * m_tau[a]
        if has_f:
            for k in range(E_f.shape[1]):
                if E_f[i, k] != 0.0:
                    axpy(E_f[i, k], F[k], target)
                    shift += E_f[i, k] * f0[k]
        lower[n_ineq + i] = task_lower[i] - shift
        upper[n_ineq + i] = task_upper[i] - shift
    status = OK if stacked_valid(rows, lower, upper, level_ends) else INVALID_LEVELS
    return status, L, V, delta_c, BV, B_delta_c, rank, F, f0, rows, lower, upper
