"""numba kernel of :meth:`dynstack.robot.Robot.read_frames`: the frames' quantities from
the joints' quantities of one Pinocchio evaluation.

A frame is rigidly attached to its parent joint i by the constant placement
``iMf = (R_l, t_l)`` (``model.frames[id].placement``). From Pinocchio's joint placement
``oMi = (R_i, p_i)``, spatial velocity ``v_i = (ν_i, ω_i)`` and spatial acceleration at
q̈ = 0 ``a_i = (a_i, α_i)`` (both in the joint's local frame) and the joint Jacobians in
the world frame ``J`` (6 × nv, each column the spatial velocity at the world origin), the
frame's quantities in LOCAL_WORLD_ALIGNED are, with ``p_f = p_i + R_i t_l``:

- placement ``oMf = (R_i R_l, p_f)``;
- Jacobian: on the columns of the joints that support i, angular ``J_ω`` and linear
  ``J_ν + J_ω × p_f`` (the velocity moved from the world origin to p_f); zero elsewhere;
- velocity: angular ``ω = R_i ω_i``, linear ``ν = R_i (ν_i + ω_i × t_l)``;
- classical acceleration at q̈ = 0 (J̇q̇): angular ``R_i α_i``, linear
  ``R_i (a_i + α_i × t_l) + ω × ν`` (the second derivative of the frame's origin).

These are Pinocchio's ``updateFramePlacement``, ``getFrameJacobian``, ``getFrameVelocity``
and ``getFrameClassicalAcceleration`` in LOCAL_WORLD_ALIGNED; one call does every frame
of a cycle (the tests compare the two to rounding).
"""

from __future__ import annotations

import numpy as np
from numba import njit

JOINT_PLACEMENT_SIZE = 12
"""A joint placement row: R column-major (9), then the translation (3): Pinocchio's
storage of an SE3."""


@njit(cache=True)
def _cross_add(a, b, out):
    """out += a × b (3-vectors)."""
    out[0] += a[1] * b[2] - a[2] * b[1]
    out[1] += a[2] * b[0] - a[0] * b[2]
    out[2] += a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _rotate(R, x, out):
    """out = R x (R 3 × 3, x a 3-vector)."""
    for r in range(3):
        out[r] = R[r, 0] * x[0] + R[r, 1] * x[1] + R[r, 2] * x[2]


@njit(cache=True)
def frames_from_joints(joint_placements, joint_velocities, joint_accelerations,
                       joint_jacobians, parents, local_rotations, local_translations,
                       supports, homogeneous, jacobian, velocity, drift):
    """Write frame k's placement (homogeneous, 4 × 4), Jacobian (6 × nv), velocity (6)
    and classical acceleration at q̈ = 0 (6), LOCAL_WORLD_ALIGNED (module docstring),
    into row k of the outputs.

    joint_placements (n_joints, 12) (``JOINT_PLACEMENT_SIZE``), joint_velocities and
    joint_accelerations (n_joints, 6) (linear, angular; local frame), joint_jacobians
    (6, nv) (world frame); per frame: parents (n,) its joint, local_rotations (n, 3, 3)
    and local_translations (n, 3) its placement in that joint, supports (n, nv) 1 on the
    columns of the joints that support it.
    """
    R_i, R_f = np.empty((3, 3)), np.empty((3, 3))
    t_world, p_f, w, lin, local = (np.empty(3), np.empty(3), np.empty(3), np.empty(3),
                                   np.empty(3))
    nv = joint_jacobians.shape[1]
    for k in range(parents.shape[0]):
        i = parents[k]
        placement = joint_placements[i]
        for c in range(3):
            for r in range(3):
                R_i[r, c] = placement[3 * c + r]
        R_l, t_l = local_rotations[k], local_translations[k]
        for r in range(3):
            for c in range(3):
                R_f[r, c] = R_i[r, 0] * R_l[0, c] + R_i[r, 1] * R_l[1, c] + R_i[r, 2] * R_l[2, c]
        _rotate(R_i, t_l, t_world)
        for r in range(3):
            p_f[r] = placement[9 + r] + t_world[r]
        H = homogeneous[k]
        H[:, :] = 0.0
        H[:3, :3] = R_f
        H[:3, 3] = p_f
        H[3, 3] = 1.0

        Jk = jacobian[k]
        for j in range(nv):
            if supports[k, j]:
                for r in range(3):
                    Jk[r, j] = joint_jacobians[r, j]
                    Jk[3 + r, j] = joint_jacobians[3 + r, j]
                a0, a1, a2 = joint_jacobians[3, j], joint_jacobians[4, j], joint_jacobians[5, j]
                Jk[0, j] += a1 * p_f[2] - a2 * p_f[1]
                Jk[1, j] += a2 * p_f[0] - a0 * p_f[2]
                Jk[2, j] += a0 * p_f[1] - a1 * p_f[0]
            else:
                for r in range(6):
                    Jk[r, j] = 0.0

        motion = joint_velocities[i]
        local[:] = motion[:3]
        _cross_add(motion[3:], t_l, local)
        _rotate(R_i, local, lin)
        _rotate(R_i, motion[3:], w)
        velocity[k, :3] = lin
        velocity[k, 3:] = w

        acceleration = joint_accelerations[i]
        local[:] = acceleration[:3]
        _cross_add(acceleration[3:], t_l, local)
        _rotate(R_i, local, t_world)
        _cross_add(w, lin, t_world)
        drift[k, :3] = t_world
        _rotate(R_i, acceleration[3:], local)
        drift[k, 3:] = local
