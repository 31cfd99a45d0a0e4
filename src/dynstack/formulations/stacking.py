"""Every level of a cycle on the formulation's variable x, stacked in one array.

The hard levels of the formulation come first, then the task levels (their rows on
(q̈, τ, f) projected by the maps: DESIGN.md's one generic projection). The result is the :class:`dynstack.hqp.StackedProblem`
the solvers take.
"""

from __future__ import annotations

import numpy as np

from dynstack.hqp import validate_stacked
from dynstack.formulations.maps import projection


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
    sizes = [level.A.shape[0] for level in before] + [rows.lower.shape[0] for rows in task_rows]
    ends = [0]
    for size in sizes:
        ends.append(ends[-1] + size)
    A = np.zeros((ends[-1], maps.n_x))
    lower = np.empty(A.shape[0])
    upper = np.empty(A.shape[0])
    for k, level in enumerate(before):
        A[ends[k]:ends[k + 1]] = level.A
        lower[ends[k]:ends[k + 1]] = level.lower
        upper[ends[k]:ends[k + 1]] = level.upper
    first, last = ends[len(before)], ends[-1]
    E_qdd = np.zeros((last - first, nv))
    rest = []
    for k, rows in enumerate(task_rows, start=len(before)):
        block = slice(ends[k] - first, ends[k + 1] - first)
        if rows.E_qdd is not None:
            E_qdd[block] = rows.E_qdd
        lower[ends[k]:ends[k + 1]] = rows.lower
        upper[ends[k]:ends[k + 1]] = rows.upper
        if rows.E_tau is not None or rows.E_f:
            rest.append((k, rows))
    task_block = A[first:last]
    maps.qdd.write_left_product(E_qdd, task_block)
    shift = E_qdd @ maps.qdd.offset
    lower[first:last] -= shift
    upper[first:last] -= shift
    for k, rows in rest:
        A_k, shift_k = projection(rows, maps, problem.contact_set.force_slices, include_qdd=False)
        A[ends[k]:ends[k + 1]] += A_k
        lower[ends[k]:ends[k + 1]] -= shift_k
        upper[ends[k]:ends[k + 1]] -= shift_k
    names = [level.name for level in before] + list(task_names)
    return validate_stacked(A, lower, upper, np.array(ends, dtype=np.int64), names)
