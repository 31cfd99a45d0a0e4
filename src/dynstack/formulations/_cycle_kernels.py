"""numba kernels of RED's part of the control cycle (``Controller.step``).

:func:`red_cycle_decode` is the ``decode`` phase: q̈, τ, f (eq. 29, 37, 32) and the
contacts' wrenches, CoPs and the ZMP. With the ``active_set`` backend,
:func:`red_cycle_solved` does the ``levels`` phase (RED's reduction and stacked levels,
:func:`dynstack.formulations._red_kernels.reduced_levels`, paper Sec. III, eq. 21-40),
the solve and the decoding in one call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack._clock import monotonic_seconds
from dynstack._linalg_kernels import unmanaged
from dynstack.formulations._contact_kernels import force_diagnostics, write_contact_motion
from dynstack.formulations._red_kernels import OK, decode_command, reduced_levels
from dynstack.hqp._hcod_kernels import (STATUS_OPTIMAL, default_iteration_cap, solve_hierarchy,
                                        warm_iteration_budget)


@njit(cache=True)
def red_cycle_decode(BV, B_delta_c, A, b, J, F, f0, x, na, positions, normals, contact_table,
                     origins, unloaded, out):
    """``out`` ← q̈, τ, f, the wrenches, the CoPs and the ZMP, one after the other
    (:func:`write_parts`): :func:`decode_command`, then :func:`force_diagnostics` of f on
    the ground z = 0 (no CoP for a contact carrying at most ``unloaded`` newtons)."""
    qdd, tau, f = decode_command(BV, B_delta_c, A, b, J, F, f0, x, na)
    wrenches, cops, zmp = force_diagnostics(f, positions, normals, contact_table, origins, 0.0,
                                            unloaded)
    write_parts(out, qdd, tau, f, wrenches, cops, zmp)


@njit(cache=True)
def red_cycle_solved(contact_table, contact_floats, frame_H, frame_J, frame_v, frame_drift, A,
                     parent, b, J6, rhs6, J, C, c_lower, E, E_tau, E_f, task_lower,
                     task_upper, rank_threshold, level_ends, positions, normals, origins, X, na,
                     unloaded, settings, damping, warm_activity, warm_n, x_buffer, violations,
                     activity,
                     workspace_floats, workspace_ints, sides, flags, level_norms, decoded):
    """The contact set's rows (:func:`write_contact_motion`, from the frame arrays of
    ``Robot.frame_batch``), :func:`reduced_levels` on them and the tasks' rows, the
    ``active_set`` kernel's solve of its levels
    (:func:`dynstack.hqp._hcod_kernels.solve_hierarchy`, the last freedom on min ||x||),
    then :func:`red_cycle_decode`: in one call.

    ``settings``: (rank threshold, feasibility and dual tolerances, the hard rows from
    which factors are updated, the warm start's budget in m + n) of the backend's
    defaults (``hqp.active_set.DEFAULT_SETTINGS``); the iteration cap and the warm start's
    share of it are theirs too; ``damping`` the λ_k of the levels. The warm start ``warm_activity`` is used when its problem
    had ``warm_n`` columns, this one's. The workspace (``workspace_floats``,
    ``workspace_ints``, ``sides``, ``flags``) is ``make_workspace``'s for (m, n) or more
    columns. The solve writes x into ``x_buffer[:n]``, the row violations into
    ``violations``, the working sets into ``activity`` and, when the solve is optimal with
    a finite x, :func:`red_cycle_decode` the command into ``decoded`` (an array the caller
    owns: returning a new one would cost its boxing).

    Returns (levels status, solve status (−1 when not solved), iterations, n, the clock
    after the levels and after the solve (:func:`dynstack._clock.monotonic_seconds`),
    whether ``decoded`` holds the command). The contact rows are written in every case; a
    caller that needs the levels and maps, to solve again with the backend's retries, gets
    the same ones from :func:`reduced_levels`.
    """
    # the caller's arrays, alive during the call, as unmanaged views (their views in the
    # kernels' loops then cost no atomic reference counting: _linalg_kernels.unmanaged)
    contact_table, contact_floats = unmanaged(contact_table), unmanaged(contact_floats)
    frame_H, frame_J = unmanaged(frame_H), unmanaged(frame_J)
    frame_v, frame_drift = unmanaged(frame_v), unmanaged(frame_drift)
    A, parent, b = unmanaged(A), unmanaged(parent), unmanaged(b)
    J6, rhs6, J, C = unmanaged(J6), unmanaged(rhs6), unmanaged(J), unmanaged(C)
    c_lower, E, E_tau, E_f = unmanaged(c_lower), unmanaged(E), unmanaged(E_tau), unmanaged(E_f)
    task_lower, task_upper = unmanaged(task_lower), unmanaged(task_upper)
    positions, normals = unmanaged(positions), unmanaged(normals)
    origins, X = unmanaged(origins), unmanaged(X)
    write_contact_motion(contact_table, contact_floats, frame_H, frame_J, frame_v, frame_drift,
                         J6, rhs6, origins, X, J, positions)
    (status, _, _, _, BV, B_delta_c, _, F, f0, A_x, lower, upper) = reduced_levels(
        A, parent, b, J6, rhs6, J, C, c_lower, E, E_tau, E_f, task_lower, task_upper,
        rank_threshold, level_ends)
    levels_done = monotonic_seconds()
    if status != OK:
        return status, -1, 0, 0, levels_done, levels_done, False
    m, n = A_x.shape
    threshold, feasibility, dual, update_rows, warm_budget = settings
    use_warm = warm_n == n
    max_iterations = default_iteration_cap(m, n)
    budget = (warm_iteration_budget(max_iterations, m, n, warm_budget) if use_warm
              else max_iterations)
    x = x_buffer[:n]
    iterations, solve_status, _ = solve_hierarchy(
        A_x, lower, upper, level_ends, warm_activity, use_warm, threshold, feasibility, dual,
        budget, True, int(update_rows), damping, x, violations, activity, workspace_floats,
        workspace_ints, sides, flags, level_norms)
    solved = monotonic_seconds()
    finished = solve_status == STATUS_OPTIMAL and np.all(np.isfinite(x))
    if finished:
        red_cycle_decode(BV, B_delta_c, A, b, J, F, f0, x, na, positions, normals,
                         contact_table, origins, unloaded, decoded)
    return status, solve_status, iterations, n, levels_done, solved, finished


@njit(cache=True)
def write_parts(out, qdd, tau, f, wrenches, cops, zmp):
    """``out`` ← q̈, τ, f, the wrenches (row-major), the CoPs (row-major) and the ZMP, one
    after the other (one array to hand to Python instead of six); ``out`` has their
    total size."""
    start = 0
    for part in (qdd, tau, f, wrenches.ravel(), cops.ravel(), zmp):
        out[start : start + part.size] = part
        start += part.size
