"""The updated factor of a level's hard rows (append / remove instead of refactoring).

The kernels are checked against fresh factorisations of the same rows: an unpivoted
one in the factor's order (:func:`independent_hard_rows`: the same triangle up to column
signs) and the row-pivoted one (:func:`pivoted_lq`: the same rank and null-space
projector), over random sequences of appends and removals with dependent, duplicated and
badly scaled rows. The solver is then run with updates from any size and with none, both
against the cascade reference.
"""

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, solve
from dynstack import _linalg_kernels as linalg
from dynstack.hqp import _factor_kernels as factor_kernels
from dynstack.hqp import _update_kernels as update_kernels
from dynstack.hqp import _working_set_kernels as working_set

from .generators import (
    KINDS,
    ROBOT_44,
    ROBOT_94,
    assert_same_violations,
    random_hierarchy,
    robot_like_sequence,
)

THRESHOLD = 1e-9
ALWAYS, NEVER = 1, 10**9


def orthonormal_basis(rng, n, r):
    """Z (n, r) with orthonormal columns, or the identity (r = n, ``identity`` True)."""
    if r == n:
        return np.eye(n), True
    return np.linalg.qr(rng.standard_normal((n, r)))[0].copy(), False


class Factor:
    """The kernels' updated factor and its workspace, driven row by row."""

    def __init__(self, Z, identity, A, soft):
        n = Z.shape[0]
        self.A, self.soft = A, soft
        self.basis = update_kernels.start_basis(Z, identity, np.empty((n, n)))
        self.L = np.zeros((n, n))
        self.soft_rows = self.A[soft] @ self.basis.T
        self.order = np.zeros(A.shape[0], dtype=np.int64)
        self.count = 0
        self.vectors = np.zeros((3, n))

    def append(self, i):
        limit = THRESHOLD * max(np.linalg.norm(self.A[i]), 1.0)
        added = update_kernels.append_hard_row(self.A[i], limit, self.basis, self.L, self.count,
                                        self.soft_rows, *self.vectors)
        if added:
            self.order[self.count] = i
            self.count += 1
        return added

    def remove(self, position):
        update_kernels.remove_hard_row(position, self.L, self.count, self.order, self.basis,
                                self.soft_rows)
        self.count -= 1

    @property
    def rows(self):
        return self.order[: self.count].copy()


def check_against_fresh(factor, Z, identity):
    """The updated factor vs fresh factorisations of its rows, to 1e-10."""
    A, rows, h = factor.A, factor.rows, factor.count
    n, r = Z.shape
    C = factor.basis.T
    scale = max(1.0, np.abs(A[rows]).max(initial=0.0))
    np.testing.assert_allclose(C.T @ C, np.eye(r), atol=1e-12)
    np.testing.assert_allclose(C @ C.T, Z @ Z.T, atol=1e-12)  # the same space as Z
    L = np.tril(factor.L[:h, :h])
    projected = A[rows] @ C
    np.testing.assert_allclose(projected[:, :h], L, atol=1e-10 * scale)
    np.testing.assert_allclose(projected[:, h:], 0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(factor.soft_rows, A[factor.soft] @ C,
                               atol=1e-10 * max(1.0, np.abs(A[factor.soft]).max()))
    null_projector = C[:, h:] @ C[:, h:].T
    if h == 0:
        return
    # unpivoted, same order: every row kept, the same triangle up to column signs
    m = A.shape[0]
    hard, W, _, _, _ = factor_kernels.independent_hard_rows(
        A, Z, identity, np.zeros((0, r)), np.zeros(0), 0, rows, h, np.linalg.norm(A, axis=1),
        THRESHOLD, np.zeros(n * n), np.zeros(n * n), np.zeros(n), np.zeros(m, dtype=np.int64),
        np.zeros(m * n), np.zeros(m * n), np.zeros(m, dtype=np.int64), 0, 0,
    )
    np.testing.assert_array_equal(hard, rows)
    fresh = np.tril(W[:, :h])
    signs = np.sign(np.diag(fresh)) * np.sign(np.diag(L))
    np.testing.assert_allclose(L * signs, fresh, atol=1e-10 * scale)
    # row-pivoted (the refactoring path's soft and fixed rows): same rank, same null space
    M = (A[rows] @ Z).copy()
    _, V, beta, _, rank = linalg.pivoted_lq(
        M, scale, THRESHOLD, np.zeros(n * n), np.zeros(n), np.zeros(h, dtype=np.int64),
        np.zeros(h), np.zeros(h), np.zeros(h * n), np.zeros(h),
    )
    assert rank == h
    Q_null = linalg.null_columns(V, beta, rank, r)
    np.testing.assert_allclose(Z @ Q_null @ Q_null.T @ Z.T, null_projector, atol=1e-10)


@pytest.mark.parametrize("seed", range(12))
def test_random_appends_and_removals_match_fresh_factorisations(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 16))
    r = n if seed % 3 == 0 else int(rng.integers(2, n + 1))
    Z, identity = orthonormal_basis(rng, n, r)
    A = rng.standard_normal((3 * n, n)) * 10.0 ** rng.uniform(-3, 3, (3 * n, 1))
    soft = np.arange(2 * n, 3 * n)
    factor = Factor(Z, identity, A, soft)
    check_against_fresh(factor, Z, identity)
    for _ in range(6 * n):
        if factor.count > 0 and (factor.count == r or rng.random() < 0.4):
            factor.remove(int(rng.integers(factor.count)))
        else:
            candidates = [i for i in range(2 * n) if i not in factor.rows]
            factor.append(int(rng.choice(candidates)))
        check_against_fresh(factor, Z, identity)


@pytest.mark.parametrize("seed", range(6))
def test_dependent_rows_are_refused_then_accepted_after_a_removal(seed):
    rng = np.random.default_rng(100 + seed)
    n = 8
    Z, identity = orthonormal_basis(rng, n, n - seed % 2)
    A = rng.standard_normal((12, n))
    A[4] = 1e3 * A[0]  # duplicated, scaled
    A[5] = A[1] - 2.0 * A[2]  # a combination
    A[6] = A[1] - 2.0 * A[2] + 1e-14 * rng.standard_normal(n)  # within the threshold
    factor = Factor(Z, identity, A, np.arange(8, 12))
    assert all(factor.append(i) for i in (0, 1, 2, 3))
    for dependent in (4, 5, 6):
        assert not factor.append(dependent)
        check_against_fresh(factor, Z, identity)
    factor.remove(0)  # row 0: its duplicate 4 is independent now
    assert factor.append(4)
    factor.remove(list(factor.rows).index(2))  # row 2: 5 is independent now, then 6 not
    assert factor.append(5)
    assert not factor.append(6)
    check_against_fresh(factor, Z, identity)


def test_update_hard_factor_follows_the_working_set():
    """update_hard_factor against the working set: the factored rows and the dependent
    ones always span the working set's rows, a removal retries the dependent ones."""
    rng = np.random.default_rng(5)
    n, m = 10, 30
    Z, identity = orthonormal_basis(rng, n, 9)
    A = rng.standard_normal((m, n))
    A[20:25] = A[0:5] * 3.0  # dependent on the first rows
    A[25:] = A[5:10] + A[10:15]
    soft = np.arange(m - 2, m)
    factor = Factor(Z, identity, A, soft)
    role = np.full(m, working_set.HARD, dtype=np.int8)
    side = np.zeros(m, dtype=np.int8)
    state = np.zeros(m, dtype=np.int8)
    for _ in range(80):
        i = int(rng.integers(m - 2))
        side[i] = working_set.AT_UPPER if side[i] == working_set.INACTIVE else working_set.INACTIVE
        candidates = np.flatnonzero(side[: m - 2] != working_set.INACTIVE).astype(np.int64)
        factor.count = update_kernels.update_hard_factor(
            A, role, side, candidates, len(candidates), state[: m - 2], factor.order,
            factor.count, np.linalg.norm(A, axis=1), THRESHOLD, factor.basis, factor.L,
            factor.soft_rows, *factor.vectors,
        )
        rows = factor.rows
        assert set(rows) | set(np.flatnonzero(state == update_kernels.DEPENDENT)) == set(candidates)
        assert set(np.flatnonzero(state == update_kernels.FACTORED)) == set(rows)
        C = factor.basis.T
        h = factor.count
        # every working-set row lies in the span of the factored ones
        np.testing.assert_allclose(A[candidates] @ C[:, h:], 0.0, atol=1e-9)
        expected_rank = np.linalg.matrix_rank(A[candidates] @ Z, tol=1e-8) if len(candidates) else 0
        assert h == expected_rank
        check_against_fresh(factor, Z, identity)


@pytest.mark.parametrize("updates", [ALWAYS, NEVER], ids=["always", "never"])
@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(4))
def test_families_match_cascade_with_and_without_updates(kind, seed, updates):
    rng = np.random.default_rng(2000 + seed)
    n = int(rng.integers(4, 13))
    sizes = rng.integers(2, n + 4, int(rng.integers(2, 5)))
    levels = random_hierarchy(rng, n, sizes, kind=kind)
    solution = solve(levels, update_min_hard_rows=updates)
    assert_same_violations(solution, solve(levels, solver="cascade"), levels)


@pytest.mark.parametrize("shape", [ROBOT_44, ROBOT_94], ids=["n44", "n94"])
def test_robot_sequences_same_answer_with_and_without_updates(shape):
    """Cold solves of the benchmark's slowly changing hierarchies (80 to 250 active-set
    changes, nearly all of hard rows): the updated and the refactoring solver agree on x
    and on every level's violations, and the warm start from either gives the same."""
    n, sizes = shape
    previous = None
    for levels in robot_like_sequence(0, n, sizes, 4)[::3]:
        updated = solve(levels)
        refactored = solve(levels, update_min_hard_rows=NEVER)
        assert updated.status == refactored.status == HQPStatus.OPTIMAL
        assert updated.iterations > 50
        np.testing.assert_allclose(updated.x, refactored.x, atol=1e-9)
        for w, w_ref in zip(updated.violations, refactored.violations):
            np.testing.assert_allclose(w, w_ref, atol=1e-9)
        if previous is not None:
            warm = solve(levels, warm_start=previous)
            np.testing.assert_allclose(warm.x, updated.x, atol=1e-9)
        previous = updated.active_set
