"""Every level of a cycle on the formulation's variable x, stacked in one array.

The hard levels of the formulation come first, then the task levels (their rows on
(q̈, τ, f) projected by the maps: DESIGN.md's one generic projection). The result is the :class:`dynstack.hqp.StackedProblem`
the solvers take.
"""

from __future__ import annotations

from itertools import accumulate

import numpy as np

from dynstack.hqp import validate_stacked
from dynstack.formulations.maps import projection


def cumulative_ends(sizes) -> list[int]:
    """[0, s0, s0 + s1, ...]: the row ends of consecutive levels of the given sizes."""
    return [0, *accumulate(sizes)]


def stack_task_rows(task_rows, nv):
    """(ends, E_qdd, lower, upper): the task levels' E_qdd blocks (zero where a level has
    none) and bounds one under the other, level k on rows ``ends[k]:ends[k + 1]``."""
    ends = cumulative_ends(rows.lower.shape[0] for rows in task_rows)
    E_qdd = np.zeros((ends[-1], nv))
    lower = np.empty(ends[-1])
    upper = np.empty(ends[-1])
    for k, rows in enumerate(task_rows):
        block = slice(ends[k], ends[k + 1])
        if rows.E_qdd is not None:
            E_qdd[block] = rows.E_qdd
        lower[block] = rows.lower
        upper[block] = rows.upper
    return ends, E_qdd, lower, upper


def stack_torque_and_force_rows(task_rows, ends, na, force_slices, n_forces):
    """(E_tau, E_f): the task levels' E_tau blocks (m × na) and E_f blocks (m × 3K, each
    contact's block in its columns ``force_slices[name]``) one under the other as in
    :func:`stack_task_rows`; an array without rows when no level has such a block."""
    has_tau = any(rows.E_tau is not None for rows in task_rows)
    has_f = any(rows.E_f for rows in task_rows)
    E_tau = np.zeros((ends[-1] if has_tau else 0, na))
    E_f = np.zeros((ends[-1] if has_f else 0, n_forces))
    for k, rows in enumerate(task_rows):
        block = slice(ends[k], ends[k + 1])
        if rows.E_tau is not None:
            E_tau[block] = rows.E_tau
        for name, forces in (rows.E_f or {}).items():
            E_f[block, force_slices[name]] = forces
    return E_tau, E_f


def stack_levels(problem, task_rows, task_names, nv):
    """All levels of the cycle on x in one array: the hard levels, then the task levels.

    Args:
        problem: the formulation's :class:`Problem` (maps and hard levels).
        task_rows: the rows of each task level (``TaskRows`` or alike), in priority order.
        task_names: their names.
        nv: the size of q̈.

    The E_qdd blocks of every task level are stacked and projected by one product with
    the q̈ map (A_x = E_qdd Mq, bounds shifted by E_qdd mq); the rarer E_tau and E_f
    blocks go through :func:`projection` level by level.
    """
    maps = problem.maps
    before = problem.hard_levels
    first = sum(level.A.shape[0] for level in before)
    task_ends, E_qdd, task_lower, task_upper = stack_task_rows(task_rows, nv)
    ends = cumulative_ends(level.A.shape[0] for level in before) + [first + end for end in task_ends[1:]]
    A = np.zeros((ends[-1], maps.n_x))
    lower = np.empty(A.shape[0])
    upper = np.empty(A.shape[0])
    for k, level in enumerate(before):
        A[ends[k]:ends[k + 1]] = level.A
        lower[ends[k]:ends[k + 1]] = level.lower
        upper[ends[k]:ends[k + 1]] = level.upper
    maps.qdd.write_left_product(E_qdd, A[first:])
    shift = E_qdd @ maps.qdd.offset
    lower[first:] = task_lower - shift
    upper[first:] = task_upper - shift
    for k, rows in enumerate(task_rows, start=len(before)):
        if rows.E_tau is not None or rows.E_f:
            A_k, shift_k = projection(rows, maps, problem.contact_set.force_slices, include_qdd=False)
            A[ends[k]:ends[k + 1]] += A_k
            lower[ends[k]:ends[k + 1]] -= shift_k
            upper[ends[k]:ends[k + 1]] -= shift_k
    names = [level.name for level in before] + list(task_names)
    return validate_stacked(A, lower, upper, np.array(ends, dtype=np.int64), names)
