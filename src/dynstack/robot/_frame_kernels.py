"""numba kernels of :class:`dynstack.robot.Robot`: the frames' quantities
(:meth:`~dynstack.robot.Robot.read_frames`) and the COM's terms from the joints'
quantities of one Pinocchio evaluation.

A frame is rigidly attached to its parent joint i by the constant placement
``iMf = (R_l, t_l)`` (``model.frames[id].placement``). From Pinocchio's joint placement
``oMi = (R_i, p_i)``, spatial velocity ``v_i = (ν_i, ω_i)`` and spatial acceleration at
q̈ = 0 with gravity ``a_gf,i = (a_i, α_i)`` (both in the joint's local frame: what
``nonLinearEffects`` leaves in ``data.v`` and ``data.a_gf``) and the joint Jacobians in
the world frame ``J`` (6 × nv, each column the spatial velocity at the world origin), the
frame's quantities in LOCAL_WORLD_ALIGNED are, with ``p_f = p_i + R_i t_l``:

- placement ``oMf = (R_i R_l, p_f)``;
- Jacobian: on the columns of the joints that support i, angular ``J_ω`` and linear
  ``J_ν + J_ω × p_f`` (the velocity moved from the world origin to p_f); zero elsewhere;
- velocity: angular ``ω = R_i ω_i``, linear ``ν = R_i (ν_i + ω_i × t_l)``;
- classical acceleration at q̈ = 0 (J̇q̇): angular ``R_i α_i``, linear
  ``R_i (a_i + α_i × t_l) + ω × ν + g`` (the second derivative of the frame's origin).

``a_gf`` is the acceleration of the joint frames when the world accelerates by −g (RNEA's
way of adding gravity: ``a_gf,0 = −g``, no angular part), so the acceleration at q̈ = 0
without gravity is ``a_gf`` with the world's g added back: ``+ g`` on the linear part,
in world axes, and nothing on the angular part. g is read from ``a_gf,0`` itself (the
universe's row of the same views), so it is the gravity of the evaluation that wrote
``a_gf``, whatever ``model.gravity`` was set to. ``forwardKinematics(q, v, 0)``, whose
only product the update would need is that acceleration, is then not run.

These are Pinocchio's ``updateFramePlacement``, ``getFrameJacobian``, ``getFrameVelocity``
and ``getFrameClassicalAcceleration`` in LOCAL_WORLD_ALIGNED; one call does every frame
of a cycle (the tests compare the two to rounding). :func:`com_terms_from_joints` is
Pinocchio's ``centerOfMass`` at the acceleration level and ``jacobianCenterOfMass`` on the
same joint quantities.
"""

from __future__ import annotations

import numpy as np
from numba import njit

JOINT_PLACEMENT_SIZE = 12
"""A joint placement row: R column-major (9), then the translation (3): Pinocchio's
storage of an SE3."""


@njit(cache=True)
def frames_from_joints(joint_placements, joint_velocities, joint_accelerations,
                       joint_jacobians, parents, local_rotations, local_translations,
                       supports, homogeneous, jacobian, velocity, drift):
    """Write frame k's placement (homogeneous, 4 × 4), Jacobian (6 × nv), velocity (6)
    and classical acceleration at q̈ = 0 (6), LOCAL_WORLD_ALIGNED (module docstring),
    into row k of the outputs.

    joint_placements (n_joints, 12) (``JOINT_PLACEMENT_SIZE``), joint_velocities and
    joint_accelerations (n_joints, 6) (linear, angular; local frame; the accelerations
    with gravity, ``a_gf``: row 0 is −g), joint_jacobians (6, nv) (world frame); per
    frame: parents (n,) its joint, local_rotations (n, 3, 3)
    and local_translations (n, 3) its placement in that joint, supports (n, nv) 1 on the
    columns of the joints that support it.

    Scalar code on the 3-vectors, without temporaries, slices or helper calls: a first
    version with them took 3.6 µs for the waist cycle's 5 frames, this one 1.6.
    """
    nv = joint_jacobians.shape[1]
    g0, g1, g2 = -joint_accelerations[0, 0], -joint_accelerations[0, 1], -joint_accelerations[0, 2]
    for k in range(parents.shape[0]):
        i = parents[k]
        P = joint_placements[i]  # R_i column-major (R_i[r, c] = P[3 c + r]), then p_i
        L = local_rotations[k]
        H = homogeneous[k]
        for r in range(3):
            for c in range(3):
                H[r, c] = P[r] * L[0, c] + P[3 + r] * L[1, c] + P[6 + r] * L[2, c]
        t0, t1, t2 = local_translations[k, 0], local_translations[k, 1], local_translations[k, 2]
        # p_f = p_i + R_i t_l
        p0 = P[9] + P[0] * t0 + P[3] * t1 + P[6] * t2
        p1 = P[10] + P[1] * t0 + P[4] * t1 + P[7] * t2
        p2 = P[11] + P[2] * t0 + P[5] * t1 + P[8] * t2
        H[0, 3], H[1, 3], H[2, 3] = p0, p1, p2
        H[3, 0] = H[3, 1] = H[3, 2] = 0.0
        H[3, 3] = 1.0

        Jk = jacobian[k]
        for j in range(nv):
            if supports[k, j]:
                a0, a1, a2 = joint_jacobians[3, j], joint_jacobians[4, j], joint_jacobians[5, j]
                Jk[0, j] = joint_jacobians[0, j] + a1 * p2 - a2 * p1
                Jk[1, j] = joint_jacobians[1, j] + a2 * p0 - a0 * p2
                Jk[2, j] = joint_jacobians[2, j] + a0 * p1 - a1 * p0
                Jk[3, j], Jk[4, j], Jk[5, j] = a0, a1, a2
            else:
                for r in range(6):
                    Jk[r, j] = 0.0

        V = joint_velocities[i]
        w0, w1, w2 = V[3], V[4], V[5]
        # velocity of the frame's origin in the joint frame: ν_i + ω_i × t_l
        u0 = V[0] + w1 * t2 - w2 * t1
        u1 = V[1] + w2 * t0 - w0 * t2
        u2 = V[2] + w0 * t1 - w1 * t0
        lin0 = P[0] * u0 + P[3] * u1 + P[6] * u2  # ν = R_i (ν_i + ω_i × t_l)
        lin1 = P[1] * u0 + P[4] * u1 + P[7] * u2
        lin2 = P[2] * u0 + P[5] * u1 + P[8] * u2
        om0 = P[0] * w0 + P[3] * w1 + P[6] * w2  # ω = R_i ω_i
        om1 = P[1] * w0 + P[4] * w1 + P[7] * w2
        om2 = P[2] * w0 + P[5] * w1 + P[8] * w2
        velocity[k, 0], velocity[k, 1], velocity[k, 2] = lin0, lin1, lin2
        velocity[k, 3], velocity[k, 4], velocity[k, 5] = om0, om1, om2

        Acc = joint_accelerations[i]
        al0, al1, al2 = Acc[3], Acc[4], Acc[5]
        # a_i + α_i × t_l, rotated, + ω × ν + g
        e0 = Acc[0] + al1 * t2 - al2 * t1
        e1 = Acc[1] + al2 * t0 - al0 * t2
        e2 = Acc[2] + al0 * t1 - al1 * t0
        drift[k, 0] = P[0] * e0 + P[3] * e1 + P[6] * e2 + om1 * lin2 - om2 * lin1 + g0
        drift[k, 1] = P[1] * e0 + P[4] * e1 + P[7] * e2 + om2 * lin0 - om0 * lin2 + g1
        drift[k, 2] = P[2] * e0 + P[5] * e1 + P[8] * e2 + om0 * lin1 - om1 * lin0 + g2
        drift[k, 3] = P[0] * al0 + P[3] * al1 + P[6] * al2  # R_i α_i
        drift[k, 4] = P[1] * al0 + P[4] * al1 + P[7] * al2
        drift[k, 5] = P[2] * al0 + P[5] * al1 + P[8] * al2


@njit(cache=True)
def com_terms_from_joints(joint_placements, joint_velocities, joint_accelerations,
                          joint_jacobians, masses, levers, joint_parents, joint_first_dof,
                          joint_dofs, com, com_velocity, com_drift, J_com):
    """The COM's position, velocity, acceleration at q̈ = 0 (J̇_com q̇) and Jacobian
    (3 × nv), world axes, into com, com_velocity, com_drift (3,) and J_com, from the joint
    quantities of :func:`frames_from_joints` and, per joint i (row 0 the universe), the
    mass m_i and centre of mass c_i (in the joint's frame) of the bodies moving with it
    (``model.inertias``), its parent joint and its velocity columns (first, count).

    With the body's COM at p_i + R_i c_i, moving at R_i u_i (u_i = ν_i + ω_i × c_i) and
    accelerating at R_i (a_i + α_i × c_i + ω_i × u_i) (joint frame, the acceleration with
    gravity, hence the + g, g = −row 0 of the accelerations), the COM terms are their
    mass-weighted means: Pinocchio's ``centerOfMass`` at the acceleration level. Column j
    of J_com, of a dof of joint i, is (M_i ν_j + ω_j × (M_i c_i⁺)) / M, with (ν_j, ω_j)
    column j of the world-frame joint Jacobians (the velocity at the world origin), M_i
    and c_i⁺ the mass and COM of the subtree of i: Pinocchio's ``jacobianCenterOfMass``.
    Scalar code, as :func:`frames_from_joints`."""
    n_joints = masses.shape[0]
    subtree = np.zeros((n_joints, 4))  # M_i, then M_i c_i⁺ (world)
    position0 = position1 = position2 = 0.0
    velocity0 = velocity1 = velocity2 = 0.0
    drift0 = drift1 = drift2 = 0.0
    mass = 0.0
    for i in range(1, n_joints):
        m = masses[i]
        if m == 0.0:
            continue
        c0, c1, c2 = levers[i, 0], levers[i, 1], levers[i, 2]
        v = joint_velocities[i]
        a = joint_accelerations[i]
        R = joint_placements[i]  # R column-major: R[r, col] = R[3 col + r], then p
        w0, w1, w2 = v[3], v[4], v[5]
        # the body's COM (p + R c), its velocity (ν + ω × c) and acceleration, joint frame
        x0 = R[9] + R[0] * c0 + R[3] * c1 + R[6] * c2
        x1 = R[10] + R[1] * c0 + R[4] * c1 + R[7] * c2
        x2 = R[11] + R[2] * c0 + R[5] * c1 + R[8] * c2
        u0 = v[0] + w1 * c2 - w2 * c1
        u1 = v[1] + w2 * c0 - w0 * c2
        u2 = v[2] + w0 * c1 - w1 * c0
        l0 = a[0] + a[4] * c2 - a[5] * c1 + w1 * u2 - w2 * u1
        l1 = a[1] + a[5] * c0 - a[3] * c2 + w2 * u0 - w0 * u2
        l2 = a[2] + a[3] * c1 - a[4] * c0 + w0 * u1 - w1 * u0
        position0 += m * x0
        position1 += m * x1
        position2 += m * x2
        velocity0 += m * (R[0] * u0 + R[3] * u1 + R[6] * u2)
        velocity1 += m * (R[1] * u0 + R[4] * u1 + R[7] * u2)
        velocity2 += m * (R[2] * u0 + R[5] * u1 + R[8] * u2)
        drift0 += m * (R[0] * l0 + R[3] * l1 + R[6] * l2)
        drift1 += m * (R[1] * l0 + R[4] * l1 + R[7] * l2)
        drift2 += m * (R[2] * l0 + R[5] * l1 + R[8] * l2)
        mass += m
        subtree[i, 0] += m
        subtree[i, 1] += m * x0
        subtree[i, 2] += m * x1
        subtree[i, 3] += m * x2
    com[0], com[1], com[2] = position0 / mass, position1 / mass, position2 / mass
    com_velocity[0] = velocity0 / mass
    com_velocity[1] = velocity1 / mass
    com_velocity[2] = velocity2 / mass
    com_drift[0] = drift0 / mass - joint_accelerations[0, 0]
    com_drift[1] = drift1 / mass - joint_accelerations[0, 1]
    com_drift[2] = drift2 / mass - joint_accelerations[0, 2]
    for i in range(n_joints - 1, 0, -1):  # children after their parents: leaves first
        parent = joint_parents[i]
        if parent > 0:
            for r in range(4):
                subtree[parent, r] += subtree[i, r]
    for i in range(1, n_joints):
        M_i, h0, h1, h2 = subtree[i, 0], subtree[i, 1], subtree[i, 2], subtree[i, 3]
        for j in range(joint_first_dof[i], joint_first_dof[i] + joint_dofs[i]):
            a0, a1, a2 = joint_jacobians[3, j], joint_jacobians[4, j], joint_jacobians[5, j]
            J_com[0, j] = (M_i * joint_jacobians[0, j] + a1 * h2 - a2 * h1) / mass
            J_com[1, j] = (M_i * joint_jacobians[1, j] + a2 * h0 - a0 * h2) / mass
            J_com[2, j] = (M_i * joint_jacobians[2, j] + a0 * h1 - a1 * h0) / mass
