"""numba row writers: the rows of the compiled task kinds, written into stacked arrays.

A compiled cycle (:mod:`dynstack.compiled_cycle`) describes each task of its stack by a
row of a task table and slices of three flat arrays (:class:`dynstack.tasks.compiled.
CompiledRows`): its integer parameters (selected axes, joint indices), its float
parameters (gains, limits, selection rows) and its reference sample of the cycle. One
call of :func:`write_task_rows` then writes every task's rows into the stacked
E q̈ ∈ [lower, upper] of the cycle.

Each kind calls the kernels its task's ``compute`` calls (:mod:`dynstack.tasks._kernels`)
on the same inputs, so the rows are those of ``compute`` (bitwise: the selections are
copies, or products with rows of I whose zeros add exact zeros).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack.tasks._kernels import (gaze_rows, joint_limit_bounds, min_jerk_sample,
                                     min_jerk_se3_sample, pd_desired, se3_desired, selected_rows)
from dynstack.tasks.compiled import SE3_MIN_JERK, VECTOR_MIN_JERK

SE3 = 0
"""``SE3Task``: ints = the selected axes; floats = kp (6), kd (6); sample = the reference's
homogeneous matrix (16, row-major) and motion (2 × 6)."""
COM = 1
"""``ComTask``: floats = kp (3), kd (3), the selection rows R (m × 3); sample = c, ċ, c̈."""
JOINT_SPACE = 2
"""``PostureTask`` and ``DampingTask``: ints = idx_q (n), idx_v (n); floats = kp (n), kd (n);
sample = q_ref, v_ref, a_ref (n each)."""
JOINT_LIMITS = 3
"""``JointLimits``: ints = idx_q (n), idx_v (n); floats = horizon, dt, lower position (n),
upper position (n), velocity limit (n); no sample."""
GAZE = 4
"""``GazeTask``: floats = kp (2), kd (2), the camera basis P (3 × 3); sample = the target's
p, ṗ, p̈."""

TORQUE_ROWS = 5
"""Constant rows on τ (``TorqueLimits``, ``EffortRegularization``): floats = E_tau
(m × na, row-major), lower (m), upper (m); no sample."""

FORCE_ROWS = 6
"""Constant rows on the point forces (``ForceRegularization`` with a constant reference,
for the contacts it was described with): floats = E_f (m × 3K, row-major), lower (m),
upper (m); no sample."""

TABLE_COLUMNS = 11
"""A task table row: kind, frame slot, first row, rows, ints offset, floats offset, sample
offset, sample size, then its trajectory's kind (``tasks.compiled.NO_TRAJECTORY``: none
sampled here), offset in the trajectory data and number of keyframes."""


@njit(cache=True)
def _equalities(row0, m, lower, upper):
    """upper = lower on rows row0..row0+m-1 (equality rows)."""
    for r in range(row0, row0 + m):
        upper[r] = lower[r]


@njit(cache=True)
def _se3(slot, row0, m, ints, io, floats, fo, samples, so, frame_H, frame_J, frame_v,
         frame_drift, E, lower, upper):
    desired = np.empty(6)
    reference = samples[so : so + 16].reshape((4, 4))
    motion = samples[so + 16 : so + 28].reshape((2, 6))
    se3_desired(reference, motion, frame_H[slot], frame_v[slot], frame_drift[slot],
                floats[fo : fo + 6], floats[fo + 6 : fo + 12], desired)
    jacobian = frame_J[slot]
    for r in range(m):
        axis = ints[io + r]
        E[row0 + r] = jacobian[axis]
        lower[row0 + r] = desired[axis]
        upper[row0 + r] = desired[axis]


@njit(cache=True)
def _com(row0, m, floats, fo, samples, so, com, com_velocity, com_drift, J_com, E, lower,
         upper):
    desired = np.empty(3)
    pd_desired(samples[so : so + 3], samples[so + 3 : so + 6], samples[so + 6 : so + 9], com,
               com_velocity, com_drift, floats[fo : fo + 3], floats[fo + 3 : fo + 6], desired)
    rows = floats[fo + 6 : fo + 6 + 3 * m].reshape((m, 3))
    selected_rows(rows, J_com, desired, E[row0 : row0 + m], lower[row0 : row0 + m])
    _equalities(row0, m, lower, upper)


@njit(cache=True)
def _selected_joints(row0, m, ints, io, q, v, E):
    """(q, v) of the joints idx_q = ints[io:io+m], idx_v = ints[io+m:io+2m], and their
    selection rows of E (a 1 in column idx_v)."""
    position = np.empty(m)
    velocity = np.empty(m)
    for r in range(m):
        position[r] = q[ints[io + r]]
        velocity[r] = v[ints[io + m + r]]
        E[row0 + r, ints[io + m + r]] = 1.0
    return position, velocity


@njit(cache=True)
def _joint_space(row0, m, ints, io, floats, fo, samples, so, q, v, E, lower, upper):
    position, velocity = _selected_joints(row0, m, ints, io, q, v, E)
    pd_desired(samples[so : so + m], samples[so + m : so + 2 * m],
               samples[so + 2 * m : so + 3 * m], position, velocity, np.zeros(m),
               floats[fo : fo + m], floats[fo + m : fo + 2 * m], lower[row0 : row0 + m])
    _equalities(row0, m, lower, upper)


@njit(cache=True)
def _joint_limits(row0, m, ints, io, floats, fo, q, v, E, lower, upper):
    position, velocity = _selected_joints(row0, m, ints, io, q, v, E)
    limits = fo + 2
    joint_limit_bounds(position, velocity, floats[fo], floats[fo + 1],
                       floats[limits : limits + m], floats[limits + m : limits + 2 * m],
                       floats[limits + 2 * m : limits + 3 * m], lower[row0 : row0 + m],
                       upper[row0 : row0 + m])


@njit(cache=True)
def _gaze(slot, row0, floats, fo, samples, so, frame_H, frame_J, frame_v, frame_drift, E,
          lower, upper):
    gaze_rows(frame_H[slot], frame_v[slot], frame_drift[slot], frame_J[slot],
              floats[fo + 4 : fo + 13].reshape((3, 3)), samples[so : so + 3],
              samples[so + 3 : so + 6], samples[so + 6 : so + 9], floats[fo : fo + 2],
              floats[fo + 2 : fo + 4], E[row0 : row0 + 2], lower[row0 : row0 + 2])
    _equalities(row0, 2, lower, upper)


@njit(cache=True)
def _constant_rows(row0, m, floats, fo, block, lower, upper):
    """Rows of a constant block (m × width, then the bounds) into ``block``."""
    width = block.shape[1]
    for r in range(m):
        for a in range(width):
            block[row0 + r, a] = floats[fo + r * width + a]
        lower[row0 + r] = floats[fo + m * width + r]
        upper[row0 + r] = floats[fo + m * width + m + r]


@njit(cache=True)
def _scale(block, row0, m, weight):
    if block.shape[0] > 0:
        for r in range(row0, row0 + m):
            for j in range(block.shape[1]):
                block[r, j] = weight * block[r, j]


@njit(cache=True)
def _scale_rows(row0, m, weight, E, E_tau, E_f, lower, upper):
    """The rows times ``weight`` (``Weighted``: blocks and bounds alike)."""
    _scale(E, row0, m, weight)
    _scale(E_tau, row0, m, weight)
    _scale(E_f, row0, m, weight)
    for r in range(row0, row0 + m):
        lower[r] = weight * lower[r]
        upper[r] = weight * upper[r]


@njit(cache=True)
def sample_trajectories(table, data, t, samples):
    """The reference samples at t of the tasks whose trajectory is sampled here (columns
    8-10 of ``table``), into ``samples`` with the layout their ``sample`` writes, by the
    kernels their ``sample`` calls (``MinJerk.sample``, ``MinJerkSE3.sample_homogeneous``;
    the data layout: ``tasks.compiled.trajectory_data``)."""
    for k in range(table.shape[0]):
        so, size = table[k, 6], table[k, 7]
        kind, o, n = table[k, 8], table[k, 9], table[k, 10]
        times = data[o : o + n]
        if kind == VECTOR_MIN_JERK:
            d = size // 3
            keyframes = data[o + n : o + n + n * d].reshape((n, d))
            deltas = data[o + n + n * d : o + n + (2 * n - 1) * d].reshape((n - 1, d))
            min_jerk_sample(times, keyframes, deltas, t, samples[so : so + 3 * d].reshape((3, d)))
        elif kind == SE3_MIN_JERK:
            positions = data[o + n : o + 4 * n].reshape((n, 3))
            start = o + 4 * n
            position_deltas = data[start : start + 3 * (n - 1)].reshape((n - 1, 3))
            start += 3 * (n - 1)
            rotations = data[start : start + 9 * n].reshape((n, 3, 3))
            start += 9 * n
            rotation_deltas = data[start : start + 3 * (n - 1)].reshape((n - 1, 3))
            min_jerk_se3_sample(times, positions, position_deltas, rotations, rotation_deltas,
                                t, samples[so : so + 16].reshape((4, 4)),
                                samples[so + 16 : so + 28].reshape((2, 6)))


@njit(cache=True)
def write_task_rows(table, weights, ints, floats, samples, frame_H, frame_J, frame_v,
                    frame_drift, q, v, com, com_velocity, com_drift, J_com, E, E_tau, E_f,
                    lower, upper):
    """Every task's rows of ``table`` (n_tasks × TABLE_COLUMNS) into E (q̈), E_tau (τ) and
    E_f (f; 0 rows when no task has such rows), zeroed first, lower and upper; a task's
    rows are then multiplied by its weight when it is not 1 (``Weighted``). The frame
    arrays hold, per frame slot, the Robot's homogeneous placement (4 × 4), Jacobian
    (6 × nv), velocity (6,) and drift (6,) (``Robot.frame_motion``)."""
    E[:] = 0.0
    E_tau[:] = 0.0
    E_f[:] = 0.0
    for k in range(table.shape[0]):
        kind, slot, row0, m = table[k, 0], table[k, 1], table[k, 2], table[k, 3]
        io, fo, so = table[k, 4], table[k, 5], table[k, 6]
        if kind == SE3:
            _se3(slot, row0, m, ints, io, floats, fo, samples, so, frame_H, frame_J, frame_v,
                 frame_drift, E, lower, upper)
        elif kind == COM:
            _com(row0, m, floats, fo, samples, so, com, com_velocity, com_drift, J_com, E, lower,
                 upper)
        elif kind == JOINT_SPACE:
            _joint_space(row0, m, ints, io, floats, fo, samples, so, q, v, E, lower, upper)
        elif kind == JOINT_LIMITS:
            _joint_limits(row0, m, ints, io, floats, fo, q, v, E, lower, upper)
        elif kind == GAZE:
            _gaze(slot, row0, floats, fo, samples, so, frame_H, frame_J, frame_v, frame_drift,
                  E, lower, upper)
        elif kind == TORQUE_ROWS:
            _constant_rows(row0, m, floats, fo, E_tau, lower, upper)
        else:
            _constant_rows(row0, m, floats, fo, E_f, lower, upper)
        if weights[k] != 1.0:
            _scale_rows(row0, m, weights[k], E, E_tau, E_f, lower, upper)
