"""``cascade`` backend: slow, simple, obviously correct reference (one QP per level).

Supports everything (equalities, inequalities, ±inf, rank deficiency); no warm start.

Level k solves, with proxsuite's dense ProxQP on the variables (x, w),

.. math:: \\min_{x, w} \\tfrac12 \\|w\\|^2 \\quad \\text{s.t.} \\quad
          l_k \\le A_k x - w \\le u_k, \\qquad
          a_i x = a_i x_j^* \\;\\; (i \\text{ pinned}), \\qquad
          \\min(l_i, a_i x_j^*) \\le a_i x \\le \\max(u_i, a_i x_j^*) \\;\\; (\\text{other } i),

(plus ½ λ_k² ||x||² for a damped level) for the rows i of the higher levels j < k, x_j*
the optimum of level j: a row is pinned
when it is an equality or its optimal violation exceeds ``pin_tolerance`` (relative to
its size). Since the optimal violation of a level is unique, these constraints are exactly
"every higher level keeps its optimum". A last QP min ½||x||² under the same constraints
gives the minimum-norm point (ProxQP's ``primal_infeasibility_solving`` mode absorbs the
rounding inconsistency of pinned values; a solve that stalls is retried at 10× eps_abs).
Every row is divided by its norm before ProxQP sees it
(the level-k slacks then carry the weights ||a_i||², so the objective is unchanged). Pinned rows that depend on other pinned rows (duplicated or
rank-deficient levels) are dropped (column-pivoted QR), so ProxQP sees consistent,
independent equalities.
"""

from __future__ import annotations

import numpy as np
import proxsuite
import scipy.linalg

from .level import HQPSolution, HQPStatus, StackedProblem, row_violation

_BIG = 1e20  # proxsuite takes ±1e20 as "no bound"


def _finite(b: np.ndarray) -> np.ndarray:
    return np.clip(b, -_BIG, _BIG)


def _independent_rows(E: np.ndarray, rank_threshold: float = 1e-9) -> np.ndarray:
    """Indices of a maximal independent subset of the rows of E (QR of Eᵀ with pivoting)."""
    if E.shape[0] == 0:
        return np.zeros(0, dtype=int)
    _, R, order = scipy.linalg.qr(E.T, mode="economic", pivoting=True)
    diagonal = np.abs(np.diag(R))
    rank = int(np.sum(diagonal > rank_threshold * max(1.0, diagonal[0])))
    return np.sort(order[:rank])


def _proxqp(H, g, E, e, C, lo, up, eps_abs, max_iterations=100000):
    """One ProxQP solve; returns (x, iterations, solved)."""
    if E.shape[0] == 0:
        E, e = None, None
    if C.shape[0] == 0:
        C, lo, up = None, None, None
    else:
        lo, up = _finite(lo), _finite(up)
    accepted = (
        proxsuite.proxqp.PROXQP_SOLVED,
        proxsuite.proxqp.PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE,
    )
    iterations = 0
    for tolerance in (eps_abs, 10.0 * eps_abs):  # ProxQP sometimes stalls just short of eps
        result = proxsuite.proxqp.dense.solve(
            H, g, E, e, C, lo, up, eps_abs=tolerance, eps_rel=0.0, max_iter=max_iterations,
            primal_infeasibility_solving=True,
        )
        iterations += int(result.info.iter)
        if result.info.status in accepted:
            return result.x, iterations, True
    return result.x, iterations, False


def solve_cascade(
    problem: StackedProblem,
    warm_start=None,
    eps_abs: float = 1e-9,
    pin_tolerance: float = 1e-7,
    min_norm: bool = True,
) -> HQPSolution:
    """Solve the hierarchy as a cascade of QPs (module docstring).

    Args:
        problem: the validated stacked levels.
        warm_start: ignored.
        eps_abs: ProxQP absolute tolerance.
        pin_tolerance: a row is pinned when |w_i| > pin_tolerance (1 + |a_i x*|).
        min_norm: add the final min ||x|| QP.
    """
    A_all, n = problem.A, problem.n
    damping = problem.damping_or_zeros()
    row_norm = np.maximum(np.linalg.norm(A_all, axis=1), 1e-300)
    pinned = np.zeros(0, dtype=bool)
    values = np.zeros(0)
    kept_lower = np.zeros(0)
    kept_upper = np.zeros(0)
    x = np.zeros(n)
    status = HQPStatus.OPTIMAL
    iterations = 0

    def higher_rows(n_slack):
        A_high = A_all[: pinned.shape[0]] / row_norm[: pinned.shape[0], None]
        pad = np.zeros((A_high.shape[0], n_slack))
        keep = _independent_rows(A_high[pinned])
        E = np.hstack([A_high[pinned], pad[pinned]])
        C = np.hstack([A_high[~pinned], pad[~pinned]])
        scaled_values = values / row_norm[: pinned.shape[0]]
        lower = kept_lower / row_norm[: pinned.shape[0]]
        upper = kept_upper / row_norm[: pinned.shape[0]]
        return E[keep], scaled_values[pinned][keep], C, lower[~pinned], upper[~pinned]

    for k in range(len(problem.names)):
        rows = problem.level_rows(k)
        A_k, lo_k, up_k = A_all[rows], problem.lower[rows], problem.upper[rows]
        m = A_k.shape[0]
        scale = np.maximum(np.linalg.norm(A_k, axis=1), 1e-300)
        H = np.zeros((n + m, n + m))
        H[n:, n:] = np.diag(scale**2)
        H[:n, :n] = damping[k] ** 2 * np.eye(n)
        E, e, C_high, lo_high, up_high = higher_rows(m)
        C = np.vstack([np.hstack([A_k / scale[:, None], -np.eye(m)]), C_high])
        solution, count, solved = _proxqp(
            H, np.zeros(n + m), E, e, C,
            np.concatenate([lo_k / scale, lo_high]), np.concatenate([up_k / scale, up_high]),
            eps_abs,
        )
        iterations += count
        if not solved:
            status = HQPStatus.LEVEL_FAILURE
        x = solution[:n]
        value = A_k @ x
        w = row_violation(value, lo_k, up_k)
        pinned = np.concatenate([pinned, (lo_k == up_k) | (np.abs(w) > pin_tolerance * (1 + np.abs(value)))])
        values = np.concatenate([values, value])
        kept_lower = np.concatenate([kept_lower, np.minimum(lo_k, value)])
        kept_upper = np.concatenate([kept_upper, np.maximum(up_k, value)])
    if min_norm:
        E, e, C, lo, up = higher_rows(0)
        x, count, solved = _proxqp(np.eye(n), np.zeros(n), E, e, C, lo, up, eps_abs)
        iterations += count
        if not solved:
            status = HQPStatus.LEVEL_FAILURE
    return HQPSolution(
        x=x, violations=problem.violations(x), status=status, iterations=iterations,
        active_set=None, solver="cascade",
    )
