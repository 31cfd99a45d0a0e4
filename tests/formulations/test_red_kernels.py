"""The compiled kernels of the reduced formulation against numpy's own factorisations."""

from __future__ import annotations

import numpy as np
import pytest

from dynstack.formulations import _red_kernels as kernels


def _spd(rng, n):
    M = rng.standard_normal((n, n))
    return M @ M.T + n * np.eye(n)


def _chain(n):
    """parent_dof of a serial chain: every dof is an ancestor of the next ones."""
    return np.arange(n, dtype=np.int64) - 1


def _ancestors(parent, i):
    chain, j = set(), i
    while j >= 0:
        chain.add(j)
        j = parent[j]
    return chain


def _talos():
    from dynstack.robot import load_robot
    robot = load_robot("talos")
    rng = np.random.default_rng(11)
    q = robot.q_ref.copy()
    q[7:] += 0.2 * rng.standard_normal(robot.na)
    robot.update(np.clip(q, robot.model.lowerPositionLimit, robot.model.upperPositionLimit),
                 rng.standard_normal(robot.nv))
    return robot


@pytest.mark.parametrize("case", ["dense chain", "talos tree"])
def test_tree_cholesky_factors_without_fill_in(case):
    if case == "dense chain":
        A, parent = _spd(np.random.default_rng(9), 10), _chain(10)
    else:
        robot = _talos()
        A, parent = robot.A, robot.parent_dof
    n = A.shape[0]
    L = np.full((n, n), np.nan)
    assert kernels.tree_cholesky(A, parent, L)
    np.testing.assert_allclose(L.T @ L, A, atol=1e-12 * np.abs(A).max())
    for i in range(n):  # lower triangular, non-zero only on the ancestors of each dof
        outside = [j for j in range(n) if j not in _ancestors(parent, i)]
        assert np.all(L[i, outside] == 0.0)
    assert np.all(np.diag(L) > 0)
    indefinite = A.copy()
    indefinite[n - 1, n - 1] = -1.0
    assert not kernels.tree_cholesky(indefinite, parent, L)


def test_inertia_has_the_sparsity_of_parent_dof_on_every_robot():
    """What tree_cholesky assumes: A[i, j] = 0 unless i or j is an ancestor of the other."""
    from dynstack.robot import load_robot, robot_names
    for name in robot_names():
        robot = load_robot(name)
        parent = robot.parent_dof
        assert parent.shape == (robot.nv,) and np.all(parent < np.arange(robot.nv))
        for i in range(robot.nv):
            related = _ancestors(parent, i)
            for j in range(i):
                if j not in related:
                    assert robot.A[i, j] == 0.0 and robot.A[j, i] == 0.0, (name, i, j)


def test_tree_solves():
    robot = _talos()
    L = np.empty_like(robot.A)
    assert kernels.tree_cholesky(robot.A, robot.parent_dof, L)
    B = np.random.default_rng(12).standard_normal((robot.nv, 5))
    X = B.copy()
    kernels.tree_solve(L, robot.parent_dof, X)
    np.testing.assert_allclose(L @ X, B, atol=1e-10)
    X = B.copy()
    kernels.tree_solve_transposed(L, robot.parent_dof, X)
    np.testing.assert_allclose(L.T @ X, B, atol=1e-10)


@pytest.mark.parametrize("rank", [5, 3])
def test_pivoted_qr_reveals_the_rank_and_reconstructs(rank):
    rng = np.random.default_rng(2)
    M = rng.standard_normal((10, rank)) @ rng.standard_normal((rank, 5))
    reflectors, beta, R, perm, found = kernels.pivoted_householder_qr(M, 1e-10)
    assert found == rank
    Q_times_R = np.zeros((10, 5))
    Q_times_R[:rank] = R
    kernels.apply_reflectors_left(reflectors, beta, found, Q_times_R)
    np.testing.assert_allclose(Q_times_R, M[:, perm], atol=1e-12)
    diagonal = np.abs(np.diag(R[:, :rank]))
    assert np.all(np.diff(diagonal) <= 1e-12)  # pivoting: non-increasing diagonal


def test_null_basis_and_minimum_norm_solution():
    rng = np.random.default_rng(3)
    n = 11
    G = rng.standard_normal((4, 2)) @ rng.standard_normal((2, n))  # rank 2, 4 rows
    rhs = G @ rng.standard_normal(n)  # consistent
    factors = kernels.pivoted_householder_qr(G.T.copy(), 1e-10)
    V, y = kernels.null_basis_and_particular(*factors, rhs, n)
    assert V.shape == (n, n - 2)
    np.testing.assert_allclose(V.T @ V, np.eye(n - 2), atol=1e-12)
    np.testing.assert_allclose(G @ V, 0.0, atol=1e-12)
    np.testing.assert_allclose(y, np.linalg.pinv(G) @ rhs, atol=1e-12)


def test_full_rank_force_map_is_the_pseudo_inverse_and_a_null_basis():
    rng = np.random.default_rng(4)
    nv = 9
    A = _spd(rng, nv)
    L = np.empty((nv, nv))
    assert kernels.tree_cholesky(A, _chain(nv), L)
    J = rng.standard_normal((12, nv))
    V = rng.standard_normal((nv, 5))
    delta_c = rng.standard_normal(nv)
    b = rng.standard_normal(nv)
    ok, matrix, offset = kernels.full_rank_force_map(L, J, V, delta_c, b, 1e-10)
    assert ok
    # eq. (36-37) with B⁻ᵀ = Lᵀ: S̄ Jᵀ f = S̄ Lᵀ (V u + δc) + S̄ b
    D = J[:, :6].T
    D_pinv = np.linalg.pinv(D)
    np.testing.assert_allclose(matrix[:, :5], D_pinv @ (L.T @ V)[:6], atol=1e-12)
    np.testing.assert_allclose(offset, D_pinv @ ((L.T @ delta_c)[:6] + b[:6]), atol=1e-12)
    K = matrix[:, 5:]
    assert K.shape == (12, 6)
    np.testing.assert_allclose(K.T @ K, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(D @ K, 0.0, atol=1e-12)


def test_force_map_refuses_a_rank_deficient_D():
    rng = np.random.default_rng(5)
    A = _spd(rng, 8)
    L = np.empty((8, 8))
    assert kernels.tree_cholesky(A, _chain(8), L)
    J = np.zeros((12, 8))
    J[:, :6] = rng.standard_normal((12, 4)) @ rng.standard_normal((4, 6))  # rank 4
    ok, _, _ = kernels.full_rank_force_map(L, J, np.zeros((8, 2)), np.zeros(8), np.zeros(8), 1e-10)
    assert not ok


def test_decode_is_the_dynamics_on_the_actuated_rows():
    rng = np.random.default_rng(6)
    nv, na, n_u, nf = 10, 7, 4, 9
    A = _spd(rng, nv)
    b = rng.standard_normal(nv)
    BV, B_delta_c = rng.standard_normal((nv, n_u)), rng.standard_normal(nv)
    J = rng.standard_normal((nf, nv))
    F, f0 = rng.standard_normal((nf, n_u + 3)), rng.standard_normal(nf)
    x = rng.standard_normal(n_u + 3)
    qdd, tau, f = kernels.decode_command(BV, B_delta_c, A, b, J, F, f0, x, na)
    expected_qdd = BV @ x[:n_u] + B_delta_c
    expected_f = F @ x + f0
    np.testing.assert_allclose(qdd, expected_qdd, atol=1e-12)
    np.testing.assert_allclose(f, expected_f, atol=1e-12)
    np.testing.assert_allclose(tau, (A @ expected_qdd + b - J.T @ expected_f)[nv - na :], atol=1e-12)


def test_force_inequality_rows_are_C_times_the_force_map():
    rng = np.random.default_rng(7)
    C = rng.standard_normal((5, 9)) * (rng.random((5, 9)) < 0.3)
    F, f0, c_lower = rng.standard_normal((9, 6)), rng.standard_normal(9), rng.standard_normal(5)
    rows, lower, upper = kernels.force_inequality_rows(C, F, f0, c_lower)
    np.testing.assert_allclose(rows, C @ F, atol=1e-12)
    np.testing.assert_allclose(lower, c_lower - C @ f0, atol=1e-12)
    assert np.all(upper == np.inf)


def test_reduce_motion_against_dense_linear_algebra():
    rng = np.random.default_rng(8)
    nv = 12
    A = _spd(rng, nv)
    J6 = rng.standard_normal((6, nv))
    rhs6 = rng.standard_normal(6)
    status, L, V, delta_c, BV, B_delta_c, rank = kernels.reduce_motion(A, _chain(nv), J6, rhs6,
                                                                       1e-10)
    assert status == kernels.OK and rank == 6
    np.testing.assert_allclose(L.T @ L, A, atol=1e-12 * np.abs(A).max())
    B = np.linalg.inv(L)  # lower triangular, A⁻¹ = B Bᵀ (eq. 21)
    np.testing.assert_allclose(B @ B.T, np.linalg.inv(A), atol=1e-12)
    G = J6 @ B
    np.testing.assert_allclose(delta_c, np.linalg.pinv(G) @ rhs6, atol=1e-12)
    np.testing.assert_allclose(G @ V, 0.0, atol=1e-12)
    np.testing.assert_allclose(V.T @ V, np.eye(nv - 6), atol=1e-12)
    np.testing.assert_allclose(BV, B @ V, atol=1e-12)
    np.testing.assert_allclose(B_delta_c, B @ delta_c, atol=1e-12)
    np.testing.assert_allclose(J6 @ B_delta_c, rhs6, atol=1e-12)  # the contact holds
