"""numba kernels of the compiled RED cycle (:mod:`dynstack.compiled_cycle`).

:func:`red_cycle_levels` is the generic path's ``task_rows``, ``contacts`` and ``levels``
phases in one call: the task rows (:func:`dynstack.tasks._row_writers.write_task_rows`),
the contacts' motion rows with their correctors and point rows
(:func:`write_contact_motion`), then RED's reduction and stacked levels
(:func:`dynstack.formulations._red_kernels.reduced_levels`, paper Sec. III, eq. 21-40).
:func:`red_cycle_decode` is the ``decode`` phase: q̈, τ, f (eq. 29, 37, 32) and the
contacts' wrenches, CoPs and the ZMP. With the ``active_set`` backend, :func:`red_cycle_solved`
does the three in one call, the solve between them (no Python in between: the waist cycle
27-39 µs, 9-10 % faster, alternate cycles of one run).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack._clock import monotonic_seconds
from dynstack.formulations._contact_kernels import force_diagnostics, write_contact_rows
from dynstack.formulations._red_kernels import OK, decode_command, reduced_levels
from dynstack._linalg_kernels import unmanaged
from dynstack.hqp._hcod_kernels import (STATUS_OPTIMAL, default_iteration_cap, solve_hierarchy,
                                        warm_iteration_budget)
from dynstack.tasks._kernels import se3_error
from dynstack.tasks._row_writers import sample_trajectories, write_task_rows

CONTACT_COLUMNS = 4
"""A contact table row: frame slot, first point, number of points, floats offset. The
contact's floats: kp, kd, the corrector's reference placement (16, homogeneous,
row-major), its points (k × 3) in the frame."""


@njit(cache=True)
def write_contact_motion(table, floats, frame_H, frame_J, frame_v, frame_drift, J6_all,
                         rhs_all, origins, X_all, J_all, positions_all):
    """Every contact's rows of the contact set (``ContactSet``): its motion rows
    J6 q̈ = rhs with rhs = −J̇6 q̇ − kd v6 + kp e (``Contact.motion_rows``, e the placement
    error to the reference), its frame origin and its point rows (``write_contact_rows``)."""
    error = np.empty(6)
    rhs = np.empty(6)
    for j in range(table.shape[0]):
        slot, first, k, fo = table[j, 0], table[j, 1], table[j, 2], table[j, 3]
        kp, kd = floats[fo], floats[fo + 1]
        placement = frame_H[slot]
        velocity, drift = frame_v[slot], frame_drift[slot]
        for a in range(6):
            rhs[a] = -drift[a]
        if kd != 0.0:
            for a in range(6):
                rhs[a] = rhs[a] - kd * velocity[a]
        if kp != 0.0:
            se3_error(floats[fo + 2 : fo + 18].reshape((4, 4)), placement, error)
            for a in range(6):
                rhs[a] = rhs[a] + kp * error[a]
        points = floats[fo + 18 : fo + 18 + 3 * k].reshape((k, 3))
        write_contact_rows(points, placement[:3, :3], placement[:3, 3], frame_J[slot], rhs, j,
                           first, J6_all, rhs_all, origins, X_all, J_all, positions_all)


@njit(cache=True)
def red_cycle_levels(t, task_table, task_weights, task_ints, task_floats, trajectory_data,
                     samples, contact_table, contact_floats, frame_H, frame_J, frame_v,
                     frame_drift, q, v, com, com_velocity, com_drift, J_com, A, parent, b, C,
                     c_lower, rank_threshold, level_ends, E, E_tau, E_f, task_lower, task_upper,
                     J6, rhs6, origins, X, J, positions):
    """The reference samples at t of the trajectories sampled here, the task rows into (E,
    E_tau, E_f, task_lower, task_upper), the contact rows into (J6, rhs6, origins, X, J,
    positions), then :func:`reduced_levels` on them: its outputs."""
    sample_trajectories(task_table, trajectory_data, t, samples)
    write_task_rows(task_table, task_weights, task_ints, task_floats, samples, frame_H, frame_J,
                    frame_v, frame_drift, q, v, com, com_velocity, com_drift, J_com, E, E_tau,
                    E_f, task_lower, task_upper)
    write_contact_motion(contact_table, contact_floats, frame_H, frame_J, frame_v, frame_drift,
                         J6, rhs6, origins, X, J, positions)
    return reduced_levels(A, parent, b, J6, rhs6, J, C, c_lower, E, E_tau, E_f, task_lower,
                          task_upper, rank_threshold, level_ends)


@njit(cache=True)
def red_cycle_decode(BV, B_delta_c, A, b, J, F, f0, x, na, positions, normals, point_starts,
                     origins, unloaded):
    """(q̈, τ, f, wrenches, cops, zmp): :func:`decode_command`, then
    :func:`force_diagnostics` of f on the ground z = 0 (no CoP for a contact carrying at
    most ``unloaded`` newtons)."""
    qdd, tau, f = decode_command(BV, B_delta_c, A, b, J, F, f0, x, na)
    wrenches, cops, zmp = force_diagnostics(f, positions, normals, point_starts, origins, 0.0,
                                            unloaded)
    return qdd, tau, f, wrenches, cops, zmp


PACKED_FLOATS = (
    ("task_weights", 1), ("task_floats", 1), ("trajectory_data", 1), ("samples", 1),
    ("contact_floats", 1), ("frame_H", 3), ("frame_J", 3), ("frame_v", 2),
    ("frame_drift", 2), ("C", 2), ("E", 2), ("E_tau", 2), ("E_f", 2), ("task_lower", 1),
    ("task_upper", 1), ("J6", 2), ("rhs6", 1), ("origins", 2), ("X", 2), ("J", 2),
    ("positions", 2), ("normals", 2), ("level_norms", 1), ("workspace_floats", 1),
)
"""The float64 arrays :func:`red_cycle_solved` reads from one flat buffer, in its order
(name, number of dimensions): the arguments of :func:`red_cycle_levels` and of the
solve, passed as one array (a numba call costs about 60 ns per array argument and its
entry code grows with each)."""

PACKED_INTS = (("task_table", 2), ("task_ints", 1), ("contact_table", 2), ("level_ends", 1),
               ("point_starts", 1), ("workspace_ints", 2))
"""The int64 arrays :func:`red_cycle_solved` reads from one flat buffer, as
:data:`PACKED_FLOATS`."""

LAYOUT_COLUMNS = 4
"""A row of a packed buffer's layout: the array's offset in the buffer, then its shape
(up to 3 dimensions; unused ones 1)."""


@njit(cache=True)
def _part1(buffer, layout, k):
    start, size = layout[k, 0], layout[k, 1]
    return buffer[start : start + size]


@njit(cache=True)
def _part2(buffer, layout, k):
    start, rows, columns = layout[k, 0], layout[k, 1], layout[k, 2]
    return buffer[start : start + rows * columns].reshape((rows, columns))


@njit(cache=True)
def _part3(buffer, layout, k):
    start, d0, d1, d2 = layout[k, 0], layout[k, 1], layout[k, 2], layout[k, 3]
    return buffer[start : start + d0 * d1 * d2].reshape((d0, d1, d2))


@njit(cache=True)
def red_cycle_solved(t, floats, float_layout, ints, int_layout, q, v, com, com_velocity,
                     com_drift, J_com, A, parent, b, c_lower, rank_threshold, na, unloaded,
                     settings, warm_activity, warm_n, x_buffer, violations, activity, sides,
                     flags):
    """:func:`red_cycle_levels`, the ``active_set`` kernel's solve of its levels
    (:func:`dynstack.hqp._hcod_kernels.solve_hierarchy`, the last freedom on min ||x||),
    then :func:`red_cycle_decode`: the cycle after the frames are read, in one call.

    ``floats`` and ``ints``: the arrays of :data:`PACKED_FLOATS` and :data:`PACKED_INTS`
    (those of :func:`red_cycle_levels`, with the point normals and starts, the level norms
    and the solve's workspace of
    :func:`dynstack.hqp._hcod_kernels.make_workspace` for (m, n) or more columns, with
    ``sides`` and ``flags``), each the part of its buffer that row k of the layout
    (:data:`LAYOUT_COLUMNS`) gives. ``settings``: (rank threshold, feasibility and dual
    tolerances, the hard rows from which factors are updated, the warm start's budget in
    m + n) of the backend's defaults; the iteration cap and the warm start's share of it
    are theirs too (:func:`dynstack.hqp._hcod_kernels.default_iteration_cap`,
    :func:`~dynstack.hqp._hcod_kernels.warm_iteration_budget`). The warm start
    ``warm_activity`` is used when its problem had ``warm_n`` columns, this one's. The
    solve writes x into ``x_buffer[:n]``, the row violations and the working sets into
    ``activity``.

    Returns (levels status, solve status (−1 when not solved), iterations, n, the clock
    after the levels and after the solve (:func:`dynstack._clock.monotonic_seconds`),
    the decoded command: q̈, τ, f, wrenches, cops, zmp in one array (:func:`_one_array`),
    empty unless the solve is optimal with a finite x). The levels and maps are not
    returned (boxing them costs about 2 µs a cycle): a caller that needs them, to solve
    again, gets the same ones from :func:`red_cycle_levels`.
    """
    # the caller's arrays, alive during the call, as unmanaged views (the kernels' views
    # of them then cost no atomic reference counting: _hcod_kernels.unmanaged)
    floats, float_layout = unmanaged(floats), unmanaged(float_layout)
    ints, int_layout = unmanaged(ints), unmanaged(int_layout)
    q, v, com, com_velocity = unmanaged(q), unmanaged(v), unmanaged(com), unmanaged(com_velocity)
    com_drift, J_com = unmanaged(com_drift), unmanaged(J_com)
    A, parent = unmanaged(A), unmanaged(parent)
    b, c_lower = unmanaged(b), unmanaged(c_lower)
    task_weights, task_floats = _part1(floats, float_layout, 0), _part1(floats, float_layout, 1)
    trajectory_data, samples = _part1(floats, float_layout, 2), _part1(floats, float_layout, 3)
    contact_floats = _part1(floats, float_layout, 4)
    frame_H, frame_J = _part3(floats, float_layout, 5), _part3(floats, float_layout, 6)
    frame_v, frame_drift = _part2(floats, float_layout, 7), _part2(floats, float_layout, 8)
    C, E = _part2(floats, float_layout, 9), _part2(floats, float_layout, 10)
    E_tau, E_f = _part2(floats, float_layout, 11), _part2(floats, float_layout, 12)
    task_lower, task_upper = _part1(floats, float_layout, 13), _part1(floats, float_layout, 14)
    J6, rhs6 = _part2(floats, float_layout, 15), _part1(floats, float_layout, 16)
    origins, X = _part2(floats, float_layout, 17), _part2(floats, float_layout, 18)
    J, positions = _part2(floats, float_layout, 19), _part2(floats, float_layout, 20)
    normals, level_norms = _part2(floats, float_layout, 21), _part1(floats, float_layout, 22)
    workspace_floats = _part1(floats, float_layout, 23)
    task_table, task_ints = _part2(ints, int_layout, 0), _part1(ints, int_layout, 1)
    contact_table, level_ends = _part2(ints, int_layout, 2), _part1(ints, int_layout, 3)
    point_starts, workspace_ints = _part1(ints, int_layout, 4), _part2(ints, int_layout, 5)
    (status, _, _, _, BV, B_delta_c, _, F, f0, A_x, lower, upper) = red_cycle_levels(
        t, task_table, task_weights, task_ints, task_floats, trajectory_data, samples,
        contact_table, contact_floats, frame_H, frame_J, frame_v, frame_drift, q, v, com,
        com_velocity, com_drift, J_com, A, parent, b, C, c_lower, rank_threshold, level_ends,
        E, E_tau, E_f, task_lower, task_upper, J6, rhs6, origins, X, J, positions)
    levels_done = monotonic_seconds()
    if status != OK:
        return status, -1, 0, 0, levels_done, levels_done, np.zeros(0)
    m, n = A_x.shape
    threshold, feasibility, dual, update_rows, warm_budget = settings
    use_warm = warm_n == n
    max_iterations = default_iteration_cap(m, n)
    budget = (warm_iteration_budget(max_iterations, m, n, warm_budget) if use_warm
              else max_iterations)
    x = x_buffer[:n]
    iterations, solve_status, _ = solve_hierarchy(
        A_x, lower, upper, level_ends, warm_activity, use_warm, threshold, feasibility, dual,
        budget, True, int(update_rows), x, violations, activity, workspace_floats,
        workspace_ints, sides, flags, level_norms)
    solved = monotonic_seconds()
    if solve_status == STATUS_OPTIMAL and np.all(np.isfinite(x)):
        decoded = _one_array(*red_cycle_decode(BV, B_delta_c, A, b, J, F, f0, x, na,
                                               positions, normals, point_starts, origins,
                                               unloaded))
    else:
        decoded = np.zeros(0)
    return status, solve_status, iterations, n, levels_done, solved, decoded


@njit(cache=True)
def _one_array(qdd, tau, f, wrenches, cops, zmp):
    """q̈, τ, f, the wrenches (row-major), the CoPs (row-major) and the ZMP, one after the
    other in one new array (one array to hand to Python instead of six)."""
    out = np.empty(qdd.size + tau.size + f.size + wrenches.size + cops.size + zmp.size)
    start = 0
    for part in (qdd, tau, f, wrenches.ravel(), cops.ravel(), zmp):
        out[start : start + part.size] = part
        start += part.size
    return out
