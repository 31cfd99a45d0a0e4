"""Reuse of the hard rows' refactorisation (:func:`independent_hard_rows`) across calls.

A call whose leading candidates are those of the previous call on the same basis keeps
their factor and factors only the rest: checked against a fresh factorisation of the same
candidates (same kept rows, W, V, beta to 1e-10), with dependent rows, a full space and
pending reflectors, and against a poisoned A (the reused rows are not read again). A warm
trial lists the previously factored rows first (:func:`hard_candidates`), so that its
factor is reused; the solver's warm starts are checked against cold solves.
"""

import numpy as np
import pytest

from dynstack.hqp import HQPStatus, solve
from dynstack import _linalg_kernels as linalg
from dynstack.hqp import _factor_kernels as factor_kernels
from dynstack.hqp import _working_set_kernels as working_set

from .generators import ROBOT_44, ROBOT_94, assert_same_violations, robot_like_sequence

THRESHOLD = 1e-9


class HardRows:
    """independent_hard_rows with its own workspace, called like the solver does."""

    def __init__(self, A, Z, identity, pending_V, pending_beta):
        self.A, self.Z, self.identity = A, Z, identity
        self.pending_V, self.pending_beta = pending_V, pending_beta
        m, n = A.shape
        self.buffers = (np.zeros(n * n), np.zeros(n * n), np.zeros(n),
                        np.zeros(m, dtype=np.int64), np.zeros(m * n), np.zeros(m * n))
        self.previous = np.zeros(m, dtype=np.int64)
        self.n_previous = 0
        self.n_previous_kept = 0

    def factor(self, candidates, A=None):
        W_buffer, V_buffer, beta, kept, rows, projected = self.buffers
        candidates = np.asarray(candidates, dtype=np.int64)
        hard, W, V, b, self.n_previous = factor_kernels.independent_hard_rows(
            self.A if A is None else A, self.Z, self.identity, self.pending_V,
            self.pending_beta, self.pending_V.shape[0], candidates, candidates.shape[0],
            np.linalg.norm(self.A, axis=1), THRESHOLD, W_buffer, V_buffer, beta, kept, rows,
            projected, self.previous, self.n_previous, self.n_previous_kept,
        )
        self.n_previous_kept = hard.shape[0]
        h = hard.shape[0]
        return hard.copy(), np.tril(W[:, :h]).copy(), W[:, h:].copy(), V.copy(), b.copy()


def problem(rng, n, r, m, pending):
    """Rows with dependent ones (combinations, duplicates), a basis Z (n, r) or I, and
    ``pending`` reflectors of a fix on it."""
    A = rng.standard_normal((m, n))
    A[5] = A[1] - 2.0 * A[3]
    A[9] = A[2]
    A[12] = 1e-3 * A[0] + A[7]
    if r == n:
        Z, identity = np.eye(n), True
    else:
        Z, identity = np.linalg.qr(rng.standard_normal((n, r)))[0].copy(), False
    pending_V, pending_beta = np.zeros((0, r)), np.zeros(0)
    if pending:
        fixed = rng.standard_normal((pending, n)) @ Z
        _, V, beta, _, rank = linalg.pivoted_lq(
            fixed.copy(), 1.0, THRESHOLD, np.zeros(n * n), np.zeros(n),
            np.zeros(pending, dtype=np.int64), np.zeros(pending), np.zeros(pending),
            np.zeros(pending * n), np.zeros(pending))
        pending_V, pending_beta = V[:rank].copy(), beta[:rank].copy()
    return A, Z, identity, pending_V, pending_beta


CASES = [
    # (n, r, pending): identity, a basis, a basis with pending reflectors, a small space
    (20, 20, 0), (20, 14, 0), (20, 14, 3), (12, 6, 0),
]


@pytest.mark.parametrize("n, r, pending", CASES)
@pytest.mark.parametrize("seed", range(4))
def test_reused_prefix_matches_a_fresh_factorisation(n, r, pending, seed):
    rng = np.random.default_rng(seed)
    m = 30
    A, Z, identity, pending_V, pending_beta = problem(rng, n, r, m, pending)
    reused = HardRows(A, Z, identity, pending_V, pending_beta)
    first = [0, 1, 2, 3, 5, 9, 11, 12, 7]
    sequences = [
        first,
        first + [4, 6, 13, 8],  # appended rows (the whole warm guess after the first trial)
        first + [4, 6, 13, 8],  # the same candidates: everything reused
        [0, 1, 2, 3, 14, 5, 9],  # diverges in the middle, before a dependent row
        [0, 1],  # shorter than the previous list
        list(range(m)),  # more rows than the space holds: stops when it is full
        list(range(m)) + [],
        [7, 12, 0],  # nothing in common
    ]
    for candidates in sequences:
        got = reused.factor(candidates)
        fresh = HardRows(A, Z, identity, pending_V, pending_beta).factor(candidates)
        np.testing.assert_array_equal(got[0], fresh[0])
        for a, b in zip(got[1:], fresh[1:]):
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
        # the kept rows: those independent of the kept rows before them
        assert 5 not in got[0] or not {1, 3} <= set(got[0][: list(got[0]).index(5)])


def test_the_common_prefix_is_not_factored_again():
    rng = np.random.default_rng(7)
    A, Z, identity, pending_V, pending_beta = problem(rng, 20, 14, 30, 2)
    reused = HardRows(A, Z, identity, pending_V, pending_beta)
    reused.factor([0, 1, 2, 3, 5])
    poisoned = A.copy()
    poisoned[[0, 1, 2, 3, 5]] = np.nan  # read again only if refactored
    got = reused.factor([0, 1, 2, 3, 5, 6, 8], A=poisoned)
    fresh = HardRows(A, Z, identity, pending_V, pending_beta).factor([0, 1, 2, 3, 5, 6, 8])
    np.testing.assert_array_equal(got[0], fresh[0])
    for a, b in zip(got[1:], fresh[1:]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10)
    # a new basis (the caller passes n_previous = 0): everything is factored again (a NaN
    # row is never kept)
    reused.n_previous = 0
    assert reused.factor([0, 1, 2], A=poisoned)[0].size == 0


@pytest.mark.parametrize("shape", [ROBOT_44, ROBOT_94], ids=["n44", "n94"])
def test_warm_starts_reusing_the_first_trial_match_cold_solves(shape):
    n, sizes = shape
    problems = robot_like_sequence(3, n, sizes, 12, rate=3e-3)
    previous = None
    for levels in problems:
        cold = solve(levels, solver="active_set")
        warm = solve(levels, solver="active_set", warm_start=previous)
        assert warm.status == HQPStatus.OPTIMAL
        assert_same_violations(warm, cold, levels, rtol=1e-9)
        np.testing.assert_allclose(warm.x, cold.x, rtol=0, atol=1e-9 * (1 + np.abs(cold.x).max()))
        previous = warm.active_set


def test_a_trial_lists_the_previously_factored_rows_first():
    m, first = 12, 10
    role = np.full(m, working_set.HARD, dtype=np.int8)
    role[3] = working_set.FIXED
    side = np.full(m, working_set.AT_LOWER, dtype=np.int8)
    side[6] = working_set.INACTIVE
    late = np.zeros(m, dtype=np.bool_)
    late[1] = True
    previous = np.array([8, 2, 6, 5, 0, 0, 0, 0, 0, 0, 0, 0], dtype=np.int64)
    listed = np.zeros(m, dtype=np.bool_)
    candidates = np.zeros(m, dtype=np.int64)
    # 6 is inactive, 3 fixed, 1 late (last); the rows of the previous list first
    count = working_set.hard_candidates(role, side, late, first, previous, 4, listed, candidates)
    np.testing.assert_array_equal(candidates[:count], [8, 2, 5, 0, 4, 7, 9, 1])
    count = working_set.hard_candidates(role, side, late, first, previous, 0, listed, candidates)
    np.testing.assert_array_equal(candidates[:count], [0, 2, 4, 5, 7, 8, 9, 1])
