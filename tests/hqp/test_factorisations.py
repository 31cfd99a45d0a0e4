"""The active-set kernel's factorisations skip zero trailing columns (RED's task rows have
no ψ entry, and x = (u, ψ) puts ψ last): checked against numpy's algebra on the same
matrices.

* :func:`pivoted_lq`, row by row and transposed (a tall M): M[perm] Q = W, W lower
  trapezoidal on its first ``rank`` columns and zero after them (to round-off), the rank of
  numpy's SVD, the reflectors zero on the zero columns; both variants give the same pivots,
  rank and reflectors;
* :func:`apply_reflectors_right` and :func:`basis_times_null` against the product with the
  explicit Q, for reflectors that leave trailing coordinates alone and for dense ones, with
  Z = I and with a basis.
"""

import numpy as np
import pytest

from dynstack import _linalg_kernels as linalg
from dynstack.hqp import _factor_kernels as factor_kernels

THRESHOLD = 1e-9


def matrix_with_zero_tail(rng, h, r, live, rank):
    """An (h, r) matrix of the given rank whose columns from ``live`` on are zero."""
    M = np.zeros((h, r))
    M[:, :live] = rng.standard_normal((h, rank)) @ rng.standard_normal((rank, live))
    return M * 10.0 ** rng.uniform(-2, 2, (h, 1))


def lq(M, tall_ratio=None):
    """pivoted_lq on a copy of M, with its own workspace; ``tall_ratio`` overrides
    :data:`TALL_RATIO`'s choice (0: always transposed, a large one: never)."""
    h, r = M.shape
    n = max(h, r)
    args = (np.zeros(n * n), np.zeros(n), np.zeros(h, dtype=np.int64), np.zeros(h),
            np.zeros(h), np.zeros(h * r), np.zeros(h))
    W = M.copy()
    scale = max(1.0, np.linalg.norm(M, axis=1).max())
    width = linalg.live_width(W)
    if tall_ratio is None:
        out = linalg.pivoted_lq(W, scale, THRESHOLD, *args)
    else:
        out = linalg.pivoted_qr_rows(W, width, h >= tall_ratio * width, scale, THRESHOLD, *args)
    W, V, beta, perm, rank = out
    return W.copy(), V[:rank].copy(), beta[:rank].copy(), perm.copy(), rank


def explicit_q(V, beta, r):
    """Q = H_0 ⋯ H_{rank-1} as a dense matrix (v_j read from entry j on)."""
    Q = np.eye(r)
    for j in range(V.shape[0]):
        v = np.zeros(r)
        v[j:] = V[j, j:]
        Q = Q @ (np.eye(r) - beta[j] * np.outer(v, v))
    return Q


SHAPES = [
    # (h, r, live, rank): tall on few live columns (RED's damping level), square, wide,
    # rank deficient, no zero column, a zero matrix
    (32, 25, 8, 7), (32, 25, 8, 8), (12, 7, 7, 7), (32, 24, 24, 24), (6, 38, 20, 6),
    (20, 20, 14, 9), (8, 30, 30, 8), (5, 9, 0, 0),
]


@pytest.mark.parametrize("h, r, live, rank", SHAPES)
@pytest.mark.parametrize("variant", ["chosen", "rows", "transposed"])
def test_pivoted_lq_factors_the_live_columns(h, r, live, rank, variant):
    rng = np.random.default_rng(h * 1000 + r * 10 + live)
    M = matrix_with_zero_tail(rng, h, r, live, rank)
    tall_ratio = {"chosen": None, "rows": 10**9, "transposed": 0}[variant]
    W, V, beta, perm, found = lq(M, tall_ratio)
    assert found == rank == np.linalg.matrix_rank(M)
    assert sorted(perm) == list(range(h))
    Q = explicit_q(V, beta, r)
    np.testing.assert_allclose(Q.T @ Q, np.eye(r), atol=1e-12)
    product = M[perm] @ Q
    scale = np.abs(M).max(initial=1.0)
    np.testing.assert_allclose(product[:, :rank], W[:, :rank], atol=1e-12 * scale)
    np.testing.assert_allclose(product[:, rank:], 0.0, atol=1e-9 * scale)  # the rest: rank
    np.testing.assert_allclose(np.triu(W[:rank, :rank], 1), 0.0, atol=1e-12 * scale)
    assert not V[:, live:].any()  # no reflector touches a zero column
    assert not W[:, live:].any()


@pytest.mark.parametrize("h, r, live, rank", [s for s in SHAPES if s[2] > 0])
def test_both_variants_take_the_same_pivots(h, r, live, rank):
    rng = np.random.default_rng(h + r + live)
    M = matrix_with_zero_tail(rng, h, r, live, rank)
    by_rows, transposed = lq(M, 10**9), lq(M, 0)
    assert by_rows[4] == transposed[4]
    np.testing.assert_array_equal(by_rows[3], transposed[3])
    scale = np.abs(M).max()
    for j in range(by_rows[4]):
        np.testing.assert_allclose(by_rows[1][j, j:], transposed[1][j, j:], atol=1e-12 * scale)
    np.testing.assert_allclose(by_rows[0][:, :rank], transposed[0][:, :rank], atol=1e-12 * scale)


def reflectors(rng, count, r, width):
    """``count`` reflectors of a pivoted LQ acting on the first ``width`` of r coordinates."""
    M = matrix_with_zero_tail(rng, count, r, width, count)
    _, V, beta, _, rank = lq(M)
    assert rank == count
    return V, beta


@pytest.mark.parametrize("r, count, width", [(20, 6, 12), (20, 6, 20), (20, 6, 6), (9, 3, 5)])
def test_apply_reflectors_right_is_the_product_with_q(r, count, width):
    rng = np.random.default_rng(r + count + width)
    V, beta = reflectors(rng, count, r, width)
    assert linalg.reflector_width(V, count) == width
    X = rng.standard_normal((7, r))
    expected = X @ explicit_q(V, beta, r)
    linalg.apply_reflectors_right(X, V, beta, count)
    np.testing.assert_allclose(X, expected, atol=1e-12)


@pytest.mark.parametrize("identity, n, r, rank, width", [
    (True, 20, 20, 6, 12), (True, 12, 12, 5, 12), (True, 12, 12, 5, 5),
    (False, 20, 20, 6, 12), (False, 20, 14, 4, 10), (False, 20, 14, 4, 14),
    (False, 20, 14, 4, 4), (False, 12, 12, 5, 12),
])
def test_basis_times_null_is_the_product_with_q(identity, n, r, rank, width):
    rng = np.random.default_rng(n + r + rank + width + identity)
    V, beta = reflectors(rng, rank, r, width)
    Z = np.eye(n) if identity else np.linalg.qr(rng.standard_normal((n, r)))[0].copy()
    expected = (Z @ explicit_q(V, beta, r))[:, rank:]
    buffer, scratch = np.zeros(n * n), np.zeros((3, n * n))
    out = factor_kernels.basis_times_null(Z, identity, V, beta, rank, buffer, scratch)
    np.testing.assert_allclose(out, expected, atol=1e-12)
    # the columns from the reflectors' width on are Z's own, exactly
    np.testing.assert_array_equal(out[:, width - rank :], Z[:, width:])


def test_live_width():
    M = np.zeros((3, 6))
    assert linalg.live_width(M) == 0
    M[1, 2] = -1e-300
    assert linalg.live_width(M) == 3
    M[2, 5] = 1.0
    assert linalg.live_width(M) == 6


def least_squares(G, t):
    """min_norm_least_squares on a copy of G, with its own workspace: (y, V, beta, rank)."""
    h, r = G.shape
    n = max(h, r)
    y, V, beta, rank = factor_kernels.min_norm_least_squares(
        G.copy(), t.copy(), max(1.0, np.linalg.norm(G, axis=1).max()), THRESHOLD,
        np.zeros(n * n), np.zeros(n), np.zeros(n), np.zeros(h, dtype=np.int64),
        np.zeros((4, h)), np.zeros(h * n + n * n))
    return y.copy(), V.copy(), beta.copy(), rank


@pytest.mark.parametrize("h, r, live, rank", [
    (32, 32, 14, 14),  # RED's damping level: tall, full rank on its live columns
    (32, 20, 16, 16),  # exactly TALL_RATIO rows per live column
    (32, 32, 14, 9),  # tall, rank deficient: the complete orthogonal decomposition
    (12, 30, 12, 12),  # not tall
    (40, 10, 3, 3),
])
def test_min_norm_least_squares_is_the_pseudo_inverse_solution(h, r, live, rank):
    """y = G⁺ t (numpy's lstsq, the minimum-norm solution) and G's null space is
    Q[:, rank:] (G Q[:, rank:] = 0, orthonormal), on tall and other blocks, full rank on
    their live columns or not."""
    rng = np.random.default_rng(h * 1000 + r * 10 + rank)
    G = matrix_with_zero_tail(rng, h, r, live, rank)
    t = rng.standard_normal(h) * 10.0
    y, V, beta, found = least_squares(G, t)
    assert found == rank
    expected = np.linalg.lstsq(G, t, rcond=None)[0]
    np.testing.assert_allclose(y, expected, rtol=0, atol=1e-10 * (1 + np.abs(expected).max()))
    null = explicit_q(V[:found], beta[:found], r)[:, found:]
    np.testing.assert_allclose(G @ null, 0.0, atol=1e-10 * np.abs(G).max())
    np.testing.assert_allclose(null.T @ null, np.eye(r - found), atol=1e-12)


def test_the_tall_path_solves_full_rank_blocks_only():
    """tall_full_rank_least_squares: the least-squares solution on the live columns of a
    full-rank tall block (G and t left as they were), False for a rank-deficient one."""
    rng = np.random.default_rng(5)
    h, width = 32, 14
    args = (np.zeros(width * h), np.zeros(width, dtype=np.int64), np.zeros(width),
            np.zeros(h))
    for rank, solved in ((width, True), (width - 1, False)):
        G = matrix_with_zero_tail(rng, h, 20, width, rank)
        t = rng.standard_normal(h)
        before, t_before = G.copy(), t.copy()
        y = np.full(20, 7.0)
        limit = (THRESHOLD * np.linalg.norm(G, axis=1).max()) ** 2
        assert factor_kernels.tall_full_rank_least_squares(G, width, t, limit, *args, y) == solved
        np.testing.assert_array_equal(G, before)
        np.testing.assert_array_equal(t, t_before)
        if solved:
            expected = np.linalg.lstsq(G[:, :width], t, rcond=None)[0]
            np.testing.assert_allclose(y[:width], expected, atol=1e-10)
            np.testing.assert_array_equal(y[width:], 7.0)  # not written
