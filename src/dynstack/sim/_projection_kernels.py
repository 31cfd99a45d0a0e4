"""The velocity projection of the rigid-contact integrator, in numba (no LAPACK call).

After a step, the integrator replaces v by its projection, in the metric of the inertia
A, on the velocities that do not move the contact frames (J6 v = 0):

    v⁺ = v − A⁻¹ J6ᵀ (J6 A⁻¹ J6ᵀ)⁺ J6 v.

With A = L Lᵀ (L lower triangular, a dense Cholesky factor), Y = L⁻¹ J6ᵀ and w = Lᵀ v,
J6 A⁻¹ J6ᵀ = Yᵀ Y and J6 v = Yᵀ w, so that

    v⁺ = L⁻ᵀ (w − P w),    P the orthogonal projector on the range of Y.

P comes from an orthonormal basis of that range (Gram-Schmidt with a second
orthogonalisation, the columns of Y whose residual is at most ``rank_threshold`` × the
largest column norm are dependent: redundant contacts), which plays the part of the
pseudo-inverse.

Why not numpy and scipy: the same arithmetic through ``cho_factor``, ``cho_solve`` and
``lstsq`` called LAPACK between the control cycles of a scenario, and that alone made
the next controller cycle about 17 µs slower (waist scenario, the two versions
alternating cycle by cycle; a matrix product through BLAS cost nothing). This module and
:mod:`dynstack._linalg_kernels`, whose ``dot`` and ``axpy`` it uses (inlined: strict IEEE
sums here, this module's kernels are not ``fastmath``), import nothing else of dynstack,
so that the TSID runner of the benchmark (:mod:`dynstack.bench.tsid_runner`, another
venv) loads the two by path and integrates its loop with the same code.
"""

import numpy as np
from numba import njit

from dynstack._linalg_kernels import FAST, axpy, dot

RANK_THRESHOLD = 1e-10
"""A column of Y = L⁻¹ J6ᵀ whose part off the previous columns' span is at most this ×
the largest column norm counts as dependent (its contact row repeats others)."""


@njit(cache=True, fastmath=FAST)
def contact_consistent_velocity(A, J6, v, rank_threshold, out):
    """out ← v⁺, the A-metric projection of v on {J6 v = 0} (module docstring).

    A (n, n) symmetric, only its lower triangle read; J6 (m, n), the stacked rows of the
    contacts (m may be 0); v and out (n,). Returns False when A is not positive definite
    (out is then not written)."""
    n, m = A.shape[0], J6.shape[0]
    L = np.zeros((n, n))
    for j in range(n):
        pivot = A[j, j] - dot(L[j, :j], L[j, :j])
        if not pivot > 0.0:
            return False
        pivot = np.sqrt(pivot)
        L[j, j] = pivot
        for i in range(j + 1, n):
            L[i, j] = (A[i, j] - dot(L[i, :j], L[j, :j])) / pivot
    w = np.zeros(n)  # Lᵀ v
    for i in range(n):
        axpy(v[i], L[i, : i + 1], w[: i + 1])
    basis = np.empty((m, n))  # orthonormal rows spanning the columns of Y = L⁻¹ J6ᵀ
    count = 0
    residual = np.empty(n)
    largest = 0.0
    for r in range(m):
        for i in range(n):  # L residual = J6[r]ᵀ, forward substitution
            residual[i] = (J6[r, i] - dot(L[i, :i], residual[:i])) / L[i, i]
        norm = np.sqrt(dot(residual, residual))
        largest = max(largest, norm)
        for _ in range(2):  # classical Gram-Schmidt, twice (orthogonal to round-off)
            for k in range(count):
                axpy(-dot(basis[k], residual), basis[k], residual)
        norm = np.sqrt(dot(residual, residual))
        if norm > rank_threshold * largest:
            basis[count] = residual / norm
            count += 1
    for k in range(count):
        axpy(-dot(basis[k], w), basis[k], w)
    for i in range(n - 1, -1, -1):  # Lᵀ out = w, back substitution by rows of L
        out[i] = w[i] / L[i, i]
        axpy(-out[i], L[i, :i], w[:i])
    return True
