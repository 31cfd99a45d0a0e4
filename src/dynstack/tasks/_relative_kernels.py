"""The numba kernel of :class:`~dynstack.tasks.relative_se3.RelativeSE3Task`: the
placement of a frame B in a frame A, its velocity, its drift and its Jacobian in A's axes.

With the world placements (R_A, p_A), (R_B, p_B), their LOCAL_WORLD_ALIGNED velocities
(v, ω), Jacobians J = (J_lin; J_ang) and drifts (classical accelerations at q̈ = 0),
d = p_B − p_A and w = v_B − v_A − ω_A × d:

    p_AB = R_Aᵀ d,                    R_AB = R_Aᵀ R_B
    ṗ_AB = R_Aᵀ w,                    ω_AB = R_Aᵀ (ω_B − ω_A)   (Ṙ_AB = [ω_AB]× R_AB)
    J_AB = R_Aᵀ (J_B,lin − J_A,lin + [d]× J_A,ang ;  J_B,ang − J_A,ang)
    drift_AB = R_Aᵀ (a_B − a_A + d × α_A − ω_A × (v_B − v_A) − ω_A × w ;
                     α_B − α_A − ω_A × (ω_B − ω_A))              (a, α: the drifts)

so that (p̈_AB, ω̇_AB) = J_AB q̈ + drift_AB.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack.tasks._kernels import min_jerk_se3_sample, se3_error


@njit(cache=True)
def relative_motion(frame_H, frame_v, frame_drift, slot_a, slot_b, placement, velocity, drift):
    """placement (4, 4) = H_A⁻¹ H_B, velocity (6,) and drift (6,): the relative motion of
    the module docstring, for the frames of rows ``slot_a`` (A) and ``slot_b`` (B) of the
    frame arrays (``Robot.frame_batch``)."""
    H_a, H_b = frame_H[slot_a], frame_H[slot_b]
    v_a, v_b = frame_v[slot_a], frame_v[slot_b]
    a_a, a_b = frame_drift[slot_a], frame_drift[slot_b]
    d = np.empty(3)
    for i in range(3):
        d[i] = H_b[i, 3] - H_a[i, 3]
    omega = v_a[3:]
    w, world = np.empty(3), np.empty(6)
    w[0] = v_b[0] - v_a[0] - (omega[1] * d[2] - omega[2] * d[1])
    w[1] = v_b[1] - v_a[1] - (omega[2] * d[0] - omega[0] * d[2])
    w[2] = v_b[2] - v_a[2] - (omega[0] * d[1] - omega[1] * d[0])
    for i in range(3):  # world[:3] = a_B − a_A + d × α_A − ω_A × (v_B − v_A) − ω_A × w
        j, k = (i + 1) % 3, (i + 2) % 3
        rate_j, rate_k = v_b[j] - v_a[j], v_b[k] - v_a[k]
        world[i] = (a_b[i] - a_a[i] + d[j] * a_a[3 + k] - d[k] * a_a[3 + j]
                    - (omega[j] * rate_k - omega[k] * rate_j)
                    - (omega[j] * w[k] - omega[k] * w[j]))
        spin_j, spin_k = v_b[3 + j] - v_a[3 + j], v_b[3 + k] - v_a[3 + k]
        world[3 + i] = a_b[3 + i] - a_a[3 + i] - (omega[j] * spin_k - omega[k] * spin_j)
    for i in range(3):
        drift[i] = H_a[0, i] * world[0] + H_a[1, i] * world[1] + H_a[2, i] * world[2]
        drift[3 + i] = H_a[0, i] * world[3] + H_a[1, i] * world[4] + H_a[2, i] * world[5]
        velocity[i] = H_a[0, i] * w[0] + H_a[1, i] * w[1] + H_a[2, i] * w[2]
        velocity[3 + i] = (H_a[0, i] * (v_b[3] - v_a[3]) + H_a[1, i] * (v_b[4] - v_a[4])
                           + H_a[2, i] * (v_b[5] - v_a[5]))
        placement[i, 3] = H_a[0, i] * d[0] + H_a[1, i] * d[1] + H_a[2, i] * d[2]
        for j in range(3):
            placement[i, j] = (H_a[0, i] * H_b[0, j] + H_a[1, i] * H_b[1, j]
                               + H_a[2, i] * H_b[2, j])
        placement[3, i] = 0.0
    placement[3, 3] = 1.0


@njit(cache=True)
def relative_jacobian_rows(frame_H, frame_J, slot_a, slot_b, axes, E):
    """E[r] = J_AB[axes[r]] (module docstring), written column by column."""
    H_a, H_b = frame_H[slot_a], frame_H[slot_b]
    J_a, J_b = frame_J[slot_a], frame_J[slot_b]
    d0, d1, d2 = H_b[0, 3] - H_a[0, 3], H_b[1, 3] - H_a[1, 3], H_b[2, 3] - H_a[2, 3]
    world = np.empty(6)
    for k in range(J_a.shape[1]):
        wx, wy, wz = J_a[3, k], J_a[4, k], J_a[5, k]
        world[0] = J_b[0, k] - J_a[0, k] + d1 * wz - d2 * wy
        world[1] = J_b[1, k] - J_a[1, k] + d2 * wx - d0 * wz
        world[2] = J_b[2, k] - J_a[2, k] + d0 * wy - d1 * wx
        for i in range(3, 6):
            world[i] = J_b[i, k] - J_a[i, k]
        for r in range(axes.shape[0]):
            part, i = (axes[r] // 3) * 3, axes[r] % 3
            E[r, k] = (H_a[0, i] * world[part] + H_a[1, i] * world[part + 1]
                       + H_a[2, i] * world[part + 2])


@njit(cache=True)
def relative_se3_rows(reference, reference_motion, frame_H, frame_J, frame_v, frame_drift,
                      slot_a, slot_b, kp, kd, axes, E, lower, upper):
    """``RelativeSE3Task``'s rows into its block: E[r] = J_AB[axes[r]], lower = upper =
    (a_ref − drift_AB + kd (v_ref − v_AB) + kp e)[axes[r]] with e = (p_ref − p_AB,
    log3(R_ref R_ABᵀ)), all in A's axes (``reference``: (4, 4), ``reference_motion``:
    (2, 6) its velocity and acceleration)."""
    placement, velocity, drift = np.empty((4, 4)), np.empty(6), np.empty(6)
    relative_motion(frame_H, frame_v, frame_drift, slot_a, slot_b, placement, velocity, drift)
    relative_jacobian_rows(frame_H, frame_J, slot_a, slot_b, axes, E)
    error = np.empty(6)
    se3_error(reference, placement, error)
    for r in range(axes.shape[0]):
        axis = axes[r]
        lower[r] = (reference_motion[1, axis] - drift[axis]
                    + kd[axis] * (reference_motion[0, axis] - velocity[axis])
                    + kp[axis] * error[axis])
        upper[r] = lower[r]


@njit(cache=True)
def relative_se3_keyframe_rows(times, positions, position_deltas, rotations, rotation_deltas,
                               t, frame_H, frame_J, frame_v, frame_drift, slot_a, slot_b, kp,
                               kd, axes, E, lower, upper):
    """:func:`relative_se3_rows` with the reference sampled at t from minimum-jerk
    keyframes (``trajectories.se3_keyframes``)."""
    reference, reference_motion = np.empty((4, 4)), np.empty((2, 6))
    min_jerk_se3_sample(times, positions, position_deltas, rotations, rotation_deltas, t,
                        reference, reference_motion)
    relative_se3_rows(reference, reference_motion, frame_H, frame_J, frame_v, frame_drift,
                      slot_a, slot_b, kp, kd, axes, E, lower, upper)
