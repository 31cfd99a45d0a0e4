"""numba kernels of the task rows (nopython, cached): a task's per-cycle arithmetic in one call.

Each kernel evaluates, element by element and in the same order of operations, the
numpy expression documented by the task it serves, so the rows equal the plain numpy
evaluation (bitwise for element-wise formulas; to rounding for the small matrix
products, which BLAS may sum in another order). Outputs are written into arrays the
caller allocates, which costs less than returning new arrays from a kernel.

Rotations: :func:`log3` and :func:`exp3` are the rotation-vector logarithm and
exponential of SO(3) (the conventions of ``pinocchio.log3``/``exp3``; the tests compare
them on random rotations, near the identity and near a half turn).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

NEAR_HALF_TURN = 1e-2
"""log3 switches to the symmetric-part formula for angles above π − NEAR_HALF_TURN, where
the antisymmetric part (proportional to sin θ) no longer determines the axis accurately."""

SMALL_ANGLE = 1e-5
"""Below this angle the Rodrigues coefficients of exp3 use their Taylor series."""


@njit(cache=True)
def _log3(R):
    """(ωx, ωy, ωz) with exp3(ω) = R, |ω| <= π.

    With w = vee(R − Rᵀ) = 2 sin θ n and cos θ = (tr R − 1) / 2, the angle is
    θ = atan2(|w| / 2, cos θ), well conditioned at every angle (unlike acos near 0 and π).
    """
    wx = R[2, 1] - R[1, 2]
    wy = R[0, 2] - R[2, 0]
    wz = R[1, 0] - R[0, 1]
    cosine = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    theta = math.atan2(0.5 * norm, cosine)
    if theta < math.pi - NEAR_HALF_TURN:
        if norm == 0.0:
            return 0.0, 0.0, 0.0
        scale = theta / norm  # ω = θ n = θ w / |w|
        return scale * wx, scale * wy, scale * wz
    # Near a half turn: (R + Rᵀ)/2 − cos θ I = (1 − cos θ) n nᵀ. Its largest diagonal entry
    # gives the best conditioned component n_k, its column k the others; the sign of n
    # follows vee(R − Rᵀ) = 2 sin θ n (positive n_k at θ = π exactly).
    one_minus = 1.0 - cosine
    d0 = R[0, 0] - cosine
    d1 = R[1, 1] - cosine
    d2 = R[2, 2] - cosine
    if d0 >= d1 and d0 >= d2:
        nk = math.sqrt(d0 / one_minus)
        if wx < 0.0:
            nk = -nk
        scale = 0.5 / (one_minus * nk)
        n0, n1, n2 = nk, (R[0, 1] + R[1, 0]) * scale, (R[0, 2] + R[2, 0]) * scale
    elif d1 >= d2:
        nk = math.sqrt(d1 / one_minus)
        if wy < 0.0:
            nk = -nk
        scale = 0.5 / (one_minus * nk)
        n0, n1, n2 = (R[0, 1] + R[1, 0]) * scale, nk, (R[1, 2] + R[2, 1]) * scale
    else:
        nk = math.sqrt(d2 / one_minus)
        if wz < 0.0:
            nk = -nk
        scale = 0.5 / (one_minus * nk)
        n0, n1, n2 = (R[0, 2] + R[2, 0]) * scale, (R[1, 2] + R[2, 1]) * scale, nk
    return theta * n0, theta * n1, theta * n2


@njit(cache=True)
def log3(R):
    """The rotation vector ω (3,) of the rotation matrix R: exp3(ω) = R, |ω| <= π."""
    out = np.empty(3)
    out[0], out[1], out[2] = _log3(R)
    return out


@njit(cache=True)
def _exp3_into(wx, wy, wz, R):
    """R = exp([ω]×) (Rodrigues: I + a [ω]× + b [ω]×², a = sin θ / θ, b = (1 − cos θ) / θ²)."""
    theta2 = wx * wx + wy * wy + wz * wz
    theta = math.sqrt(theta2)
    if theta > SMALL_ANGLE:
        a = math.sin(theta) / theta
        b = (1.0 - math.cos(theta)) / theta2
    else:
        a = 1.0 - theta2 / 6.0
        b = 0.5 - theta2 / 24.0
    R[0, 0] = 1.0 - b * (wy * wy + wz * wz)
    R[1, 1] = 1.0 - b * (wx * wx + wz * wz)
    R[2, 2] = 1.0 - b * (wx * wx + wy * wy)
    R[0, 1] = b * wx * wy - a * wz
    R[1, 0] = b * wx * wy + a * wz
    R[0, 2] = b * wx * wz + a * wy
    R[2, 0] = b * wx * wz - a * wy
    R[1, 2] = b * wy * wz - a * wx
    R[2, 1] = b * wy * wz + a * wx


@njit(cache=True)
def exp3(w):
    """The rotation matrix (3, 3) exp([ω]×) of the rotation vector ω (3,)."""
    R = np.empty((3, 3))
    _exp3_into(w[0], w[1], w[2], R)
    return R


# ---------------------------------------------------------------- trajectories
@njit(cache=True)
def _min_jerk_locate(times, t):
    """(segment, s, ds/dt, d²s/dt²) of the piecewise minimum-jerk time scaling at t.

    The arithmetic of ``trajectories._Segments.locate`` and ``_min_jerk_profile``."""
    n = times.shape[0]
    if t <= times[0]:
        return 0, 0.0, 0.0, 0.0
    if t >= times[n - 1]:
        return n - 2, 1.0, 0.0, 0.0
    segment = 0
    while times[segment + 1] <= t:
        segment += 1
    duration = times[segment + 1] - times[segment]
    tau = (t - times[segment]) / duration
    tau2 = tau * tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2)
    return segment, s, ds / duration, dds / (duration * duration)


@njit(cache=True)
def min_jerk_sample(times, keyframes, deltas, t, out):
    """out = (x, ẋ, ẍ) (3, d) of the minimum-jerk interpolation of ``keyframes`` (n, d)
    at t; ``deltas`` (n − 1, d) are the keyframe differences."""
    segment, s, ds, dds = _min_jerk_locate(times, t)
    for i in range(keyframes.shape[1]):
        delta = deltas[segment, i]
        out[0, i] = keyframes[segment, i] + s * delta
        out[1, i] = ds * delta
        out[2, i] = dds * delta


@njit(cache=True)
def min_jerk_se3_sample(times, positions, position_deltas, rotations, rotation_deltas, t,
                        placement, motion):
    """The minimum-jerk placement at t: ``placement`` (4, 4) homogeneous, ``motion`` (2, 6)
    the world velocity and acceleration (linear, angular).

    R(t) = exp3(s ω_i) R_i, p(t) = p_i + s Δp_i, velocity (ṡ Δp_i, ṡ ω_i), acceleration
    (s̈ Δp_i, s̈ ω_i) on segment i (``trajectories.MinJerkSE3``)."""
    segment, s, ds, dds = _min_jerk_locate(times, t)
    step = np.empty((3, 3))
    _exp3_into(s * rotation_deltas[segment, 0], s * rotation_deltas[segment, 1],
               s * rotation_deltas[segment, 2], step)
    start = rotations[segment]
    for i in range(3):
        for j in range(3):
            placement[i, j] = (step[i, 0] * start[0, j] + step[i, 1] * start[1, j]
                               + step[i, 2] * start[2, j])
        delta = position_deltas[segment, i]
        placement[i, 3] = positions[segment, i] + s * delta
        placement[3, i] = 0.0
        motion[0, i] = ds * delta
        motion[1, i] = dds * delta
        motion[0, 3 + i] = ds * rotation_deltas[segment, i]
        motion[1, 3 + i] = dds * rotation_deltas[segment, i]
    placement[3, 3] = 1.0


# ---------------------------------------------------------------- tasks
@njit(cache=True)
def se3_desired(reference, reference_motion, placement, velocity, drift, kp, kd, local, out):
    """out (6,) = a_ref − J̇6 q̇ + kd (v_ref − v6) + kp e with e = (p_ref − p, log3(R_ref Rᵀ)),
    in world axes, or with ``local`` each of the three terms in the frame's axes (R6ᵀ ·,
    R6 = diag(R, R), R the frame's rotation) before the per-axis gains apply.

    ``reference``, ``placement``: (4, 4) homogeneous; ``reference_motion``: (2, 6) the
    reference velocity and acceleration (``SE3Task``)."""
    rotation_error = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            rotation_error[i, j] = (reference[i, 0] * placement[j, 0]
                                    + reference[i, 1] * placement[j, 1]
                                    + reference[i, 2] * placement[j, 2])
    error, velocity_error, feedforward = np.empty(6), np.empty(6), np.empty(6)
    error[3], error[4], error[5] = _log3(rotation_error)
    for i in range(6):
        if i < 3:
            error[i] = reference[i, 3] - placement[i, 3]
        velocity_error[i] = reference_motion[0, i] - velocity[i]
        feedforward[i] = reference_motion[1, i] - drift[i]
    if local:
        _to_frame_axes(placement, error)
        _to_frame_axes(placement, velocity_error)
        _to_frame_axes(placement, feedforward)
    for i in range(6):
        out[i] = feedforward[i] + kd[i] * velocity_error[i] + kp[i] * error[i]


@njit(cache=True)
def _to_frame_axes(placement, motion):
    """motion (6,) ← R6ᵀ motion: its linear and angular parts from world axes to the axes
    of the frame whose rotation is placement[:3, :3]."""
    for part in (0, 3):
        x, y, z = motion[part], motion[part + 1], motion[part + 2]
        for i in range(3):
            motion[part + i] = placement[0, i] * x + placement[1, i] * y + placement[2, i] * z


@njit(cache=True)
def se3_error(reference, placement, out):
    """out (6,) = (p_ref − p, log3(R_ref Rᵀ)) of two (4, 4) homogeneous placements."""
    error = np.empty((3, 3))
    for i in range(3):
        out[i] = reference[i, 3] - placement[i, 3]
        for j in range(3):
            error[i, j] = (reference[i, 0] * placement[j, 0] + reference[i, 1] * placement[j, 1]
                           + reference[i, 2] * placement[j, 2])
    out[3], out[4], out[5] = _log3(error)


@njit(cache=True)
def pd_desired(position_ref, velocity_ref, acceleration_ref, position, velocity, drift, kp, kd,
               out):
    """out = a_ref + kd (v_ref − v) + kp (x_ref − x) − drift, element-wise (the PD law of
    eq. (3)); a zero drift leaves the sum bitwise unchanged (x − 0.0 = x)."""
    for i in range(out.shape[0]):
        out[i] = (acceleration_ref[i] + kd[i] * (velocity_ref[i] - velocity[i])
                  + kp[i] * (position_ref[i] - position[i]) - drift[i])


@njit(cache=True)
def selected_rows(rows, jacobian, desired, E_out, desired_out):
    """E_out = rows @ jacobian and desired_out = rows @ desired (rows (m, k), jacobian
    (k, n), desired (k,)): a task's feature selected or combined by a constant matrix."""
    for i in range(rows.shape[0]):
        total = 0.0
        for k in range(rows.shape[1]):
            total += rows[i, k] * desired[k]
        desired_out[i] = total
        for j in range(jacobian.shape[1]):
            total = 0.0
            for k in range(rows.shape[1]):
                total += rows[i, k] * jacobian[k, j]
            E_out[i, j] = total


@njit(cache=True)
def joint_limit_bounds(q, v, horizon, dt, lower_position, upper_position, velocity_limit,
                       lower, upper):
    """The acceleration bounds of ``JointLimits.bounds``, joint by joint, into lower, upper."""
    h2 = horizon * horizon
    for i in range(q.shape[0]):
        vi = v[i]
        to_upper = upper_position[i] - q[i]
        to_lower = lower_position[i] - q[i]
        position_upper = 2.0 * (to_upper - vi * horizon) / h2
        position_lower = 2.0 * (to_lower - vi * horizon) / h2
        if to_upper > 0 and vi * horizon > 2.0 * to_upper:
            position_upper = max(-vi * vi * 0.5 / to_upper, -vi / dt)
            position_lower = min(position_lower, position_upper)
        elif to_lower < 0 and vi * horizon < 2.0 * to_lower:
            position_lower = min(-vi * vi * 0.5 / to_lower, -vi / dt)
            position_upper = max(position_upper, position_lower)
        velocity_lower = (-velocity_limit[i] - vi) / dt
        velocity_upper = (velocity_limit[i] - vi) / dt
        lower[i] = min(max(position_lower, velocity_lower), velocity_upper)
        upper[i] = min(max(position_upper, velocity_lower), velocity_upper)


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def gaze_rows(placement, velocity, drift, jacobian, basis, target, target_velocity,
              target_acceleration, kp, kd, E_out, desired_out):
    """The rows of ``GazeTask`` (its docstring has the formulas) into E_out (2, nv) and
    desired_out (2,); ``placement`` (4, 4) homogeneous, ``basis`` the camera rows P."""
    to_camera = np.empty((3, 3))  # P Rᵀ
    for i in range(3):
        for j in range(3):
            to_camera[i, j] = (basis[i, 0] * placement[j, 0] + basis[i, 1] * placement[j, 1]
                               + basis[i, 2] * placement[j, 2])
    w = np.empty(3)
    w_rate = np.empty(3)
    for i in range(3):
        w[i] = target[i] - placement[i, 3]
        w_rate[i] = target_velocity[i] - velocity[i]
    ax, ay, az = velocity[3], velocity[4], velocity[5]
    c0, c1, c2 = _cross(w[0], w[1], w[2], ax, ay, az)
    y = np.array([w_rate[0] + c0, w_rate[1] + c1, w_rate[2] + c2])
    d0, d1, d2 = _cross(w[0], w[1], w[2], drift[3], drift[4], drift[5])
    e0, e1, e2 = _cross(ax, ay, az, w_rate[0], w_rate[1], w_rate[2])
    y_drift = np.array([target_acceleration[0] - drift[0] + d0 - e0,
                        target_acceleration[1] - drift[1] + d1 - e1,
                        target_acceleration[2] - drift[2] + d2 - e2])
    f0, f1, f2 = _cross(ax, ay, az, y[0], y[1], y[2])
    y_drift[0] -= f0
    y_drift[1] -= f1
    y_drift[2] -= f2
    camera = np.zeros(3)
    camera_rate = np.zeros(3)
    camera_drift = np.zeros(3)
    for i in range(3):
        for k in range(3):
            camera[i] += to_camera[i, k] * w[k]
            camera_rate[i] += to_camera[i, k] * y[k]
            camera_drift[i] += to_camera[i, k] * y_drift[k]
    z = camera[2]
    feature = np.array([camera[0] / z, camera[1] / z])
    image = np.array([[1.0 / z, 0.0, -feature[0] / z], [0.0, 1.0 / z, -feature[1] / z]])
    for r in range(2):
        rate = 0.0
        acceleration = 0.0
        for k in range(3):
            rate += image[r, k] * camera_rate[k]
            acceleration += image[r, k] * camera_drift[k]
        acceleration -= 2.0 * (camera_rate[2] / z) * rate
        desired_out[r] = -kp[r] * feature[r] - kd[r] * rate - acceleration
        # Row t of to_image = image P Rᵀ; E = t [w]× J_ang − t J_lin with t [w]× = (t × w)ᵀ.
        t0, t1, t2 = 0.0, 0.0, 0.0
        for k in range(3):
            t0 += image[r, k] * to_camera[k, 0]
            t1 += image[r, k] * to_camera[k, 1]
            t2 += image[r, k] * to_camera[k, 2]
        s0, s1, s2 = _cross(t0, t1, t2, w[0], w[1], w[2])
        for j in range(jacobian.shape[1]):
            E_out[r, j] = (s0 * jacobian[3, j] + s1 * jacobian[4, j] + s2 * jacobian[5, j]
                           - (t0 * jacobian[0, j] + t1 * jacobian[1, j] + t2 * jacobian[2, j]))


@njit(cache=True)
def momentum_rows(base, com, A, b, v, gravity_wrench, momentum_ref, rate_ref, kd,
                  centroidal, desired):
    """The rows of ``MomentumTask`` (its docstring has the formulas): ``centroidal``
    (6, nv) = A_G = T A[:6] and ``desired`` (6,) = ḣ_ref + kd (h_ref − A_G v) − T b[:6]
    − (m g, 0), with T = [[R, 0], [−[c − o]× R, R]] and (R, o) = ``base`` (4, 4)."""
    d0, d1, d2 = com[0] - base[0, 3], com[1] - base[1, 3], com[2] - base[2, 3]
    drift = np.empty(6)
    n = A.shape[1]
    for j in range(n + 1):  # the columns of A[:6], then b[:6]
        if j < n:
            f0, f1, f2, m0, m1, m2 = A[0, j], A[1, j], A[2, j], A[3, j], A[4, j], A[5, j]
        else:
            f0, f1, f2, m0, m1, m2 = b[0], b[1], b[2], b[3], b[4], b[5]
        l0 = base[0, 0] * f0 + base[0, 1] * f1 + base[0, 2] * f2
        l1 = base[1, 0] * f0 + base[1, 1] * f1 + base[1, 2] * f2
        l2 = base[2, 0] * f0 + base[2, 1] * f1 + base[2, 2] * f2
        c0, c1, c2 = _cross(d0, d1, d2, l0, l1, l2)
        a0 = base[0, 0] * m0 + base[0, 1] * m1 + base[0, 2] * m2 - c0
        a1 = base[1, 0] * m0 + base[1, 1] * m1 + base[1, 2] * m2 - c1
        a2 = base[2, 0] * m0 + base[2, 1] * m1 + base[2, 2] * m2 - c2
        if j < n:
            centroidal[0, j], centroidal[1, j], centroidal[2, j] = l0, l1, l2
            centroidal[3, j], centroidal[4, j], centroidal[5, j] = a0, a1, a2
        else:
            drift[0], drift[1], drift[2], drift[3], drift[4], drift[5] = l0, l1, l2, a0, a1, a2
    for i in range(6):
        momentum = 0.0
        for j in range(n):
            momentum += centroidal[i, j] * v[j]
        desired[i] = (rate_ref[i] + kd[i] * (momentum_ref[i] - momentum)
                      - (drift[i] + gravity_wrench[i]))


# ---------------------------------------------------------------- rows in place
@njit(cache=True)
def _equalities(lower, upper):
    for r in range(lower.shape[0]):
        upper[r] = lower[r]


@njit(cache=True)
def se3_rows(reference, reference_motion, frame_H, frame_J, frame_v, frame_drift, slot, kp, kd,
             local, axes, E, lower, upper):
    """``SE3Task``'s rows into its block: E[r] = J6[axes[r]], lower = upper =
    (:func:`se3_desired`)[axes[r]], for the frame of row ``slot`` of the frame arrays
    (``Robot.frame_batch``); with ``local``, J6 and the desired acceleration are in the
    frame's axes (R6ᵀ J6, R6ᵀ (·))."""
    desired = np.empty(6)
    placement = frame_H[slot]
    se3_desired(reference, reference_motion, placement, frame_v[slot], frame_drift[slot],
                kp, kd, local, desired)
    jacobian = frame_J[slot]
    for r in range(axes.shape[0]):
        axis = axes[r]
        if local:
            part, column = (axis // 3) * 3, axis % 3
            E[r] = (placement[0, column] * jacobian[part] + placement[1, column] * jacobian[part + 1]
                    + placement[2, column] * jacobian[part + 2])
        else:
            E[r] = jacobian[axis]
        lower[r] = desired[axis]
        upper[r] = desired[axis]


@njit(cache=True)
def se3_keyframe_rows(times, positions, position_deltas, rotations, rotation_deltas, t,
                      frame_H, frame_J, frame_v, frame_drift, slot, kp, kd, local, axes, E,
                      lower, upper):
    """:func:`se3_rows` with the reference sampled at t from minimum-jerk keyframes
    (:func:`min_jerk_se3_sample`, ``trajectories.se3_keyframes``)."""
    reference, reference_motion = np.empty((4, 4)), np.empty((2, 6))
    min_jerk_se3_sample(times, positions, position_deltas, rotations, rotation_deltas, t,
                        reference, reference_motion)
    se3_rows(reference, reference_motion, frame_H, frame_J, frame_v, frame_drift, slot, kp, kd,
             local, axes, E, lower, upper)


@njit(cache=True)
def com_rows(com_ref, velocity_ref, acceleration_ref, com, com_velocity, com_drift, J_com, kp,
             kd, rows, E, lower, upper):
    """``ComTask``'s rows into its block: E = R J_com, lower = upper = R (the PD law of
    :func:`pd_desired` on the COM)."""
    desired = np.empty(3)
    pd_desired(com_ref, velocity_ref, acceleration_ref, com, com_velocity, com_drift, kp, kd,
               desired)
    selected_rows(rows, J_com, desired, E, lower)
    _equalities(lower, upper)


@njit(cache=True)
def joint_space_rows(position_ref, velocity_ref, acceleration_ref, q, v, idx_q, idx_v, kp, kd,
                     E, lower, upper):
    """``PostureTask``'s rows into its block: E[r, idx_v[r]] = 1, lower = upper =
    a_ref + kd (v_ref − v_j) + kp (q_ref − q_j)."""
    for r in range(idx_q.shape[0]):
        j = idx_v[r]
        E[r, j] = 1.0
        lower[r] = (acceleration_ref[r] + kd[r] * (velocity_ref[r] - v[j])
                    + kp[r] * (position_ref[r] - q[idx_q[r]]))
        upper[r] = lower[r]


@njit(cache=True)
def joint_space_rows_from_error(error, velocity_ref, acceleration_ref, v, idx_v, kp, kd, E,
                                lower, upper):
    """``PostureTask``'s rows for joints whose configuration is not coordinates, from the
    error e = q_ref ⊖ q per row: E[r, idx_v[r]] = 1, lower = upper =
    a_ref + kd (v_ref − v_j) + kp e."""
    for r in range(idx_v.shape[0]):
        j = idx_v[r]
        E[r, j] = 1.0
        lower[r] = acceleration_ref[r] + kd[r] * (velocity_ref[r] - v[j]) + kp[r] * error[r]
        upper[r] = lower[r]


@njit(cache=True)
def joint_limit_rows(q, v, idx_q, idx_v, horizon, dt, lower_position, upper_position,
                     velocity_limit, E, lower, upper):
    """``JointLimits``' rows into its block: E[r, idx_v[r]] = 1 and the bounds of
    :func:`joint_limit_bounds` at the selected joints' (q, v)."""
    m = idx_q.shape[0]
    position, speed = np.empty(m), np.empty(m)
    for r in range(m):
        position[r] = q[idx_q[r]]
        speed[r] = v[idx_v[r]]
        E[r, idx_v[r]] = 1.0
    joint_limit_bounds(position, speed, horizon, dt, lower_position, upper_position,
                       velocity_limit, lower, upper)


@njit(cache=True)
def contact_rhs(parameters, placement, velocity, drift, out):
    """out (6,) = −J̇6 q̇ − kd v6 + kp e: the right-hand side of a contact's motion rows
    J6 q̈ = rhs (eq. 10 with a corrector), e = :func:`se3_error` of the reference;
    ``parameters`` = (kp, kd, the reference (16, homogeneous, row-major), ...)
    (``Contact.corrector_parameters``); ``placement`` (4, 4) homogeneous."""
    kp, kd = parameters[0], parameters[1]
    for a in range(6):
        out[a] = -drift[a]
    if kd != 0.0:
        for a in range(6):
            out[a] = out[a] - kd * velocity[a]
    if kp != 0.0:
        error = np.empty(6)
        se3_error(parameters[2:18].reshape((4, 4)), placement, error)
        for a in range(6):
            out[a] = out[a] + kp * error[a]
