"""The joints' configuration spaces: which joints dynstack supports, their unit-norm
coordinates and their position limits in velocity order.

A joint whose configuration has as many coordinates as its velocity (nq = nv: revolute,
prismatic, their unaligned variants, helical, universal, spherical ZYX, translation) is
a vector space: its q is coordinates, ``q_ref − q`` is ``pin.difference``, and its
position limits are the model's, coordinate by coordinate. A joint with nq ≠ nv stores a
unit vector among its coordinates (a continuous joint: (cos θ, sin θ); a spherical joint
and a free flyer: a quaternion; a planar joint: x, y, cos θ, sin θ); its configuration
differs through ``pin.difference`` only and it has no position limit in velocity order
(±inf: such a joint turns without bound).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

UNIT_NORM_COORDINATES: dict[str, tuple[int, int]] = {
    "JointModelFreeFlyer": (3, 7),
    "JointModelSpherical": (0, 4),
    "JointModelRUBX": (0, 2),
    "JointModelRUBY": (0, 2),
    "JointModelRUBZ": (0, 2),
    "JointModelRevoluteUnboundedUnaligned": (0, 2),
    "JointModelPlanar": (2, 4),
}
"""The joints with nq ≠ nv that dynstack supports: shortname -> (first, stop) of the
coordinates (relative to the joint's first configuration index) that form a unit vector."""


def check_supported(model: pin.Model, label: str) -> None:
    """Raise ValueError naming the joints of ``model`` that dynstack cannot handle: a joint
    without velocity (a mimic joint), a composite joint, or an nq ≠ nv joint outside
    :data:`UNIT_NORM_COORDINATES`."""
    unsupported = []
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        kind = joint.shortname()
        if (joint.nv == 0 or "Mimic" in kind or "Composite" in kind
                or (joint.nq != joint.nv and kind not in UNIT_NORM_COORDINATES)):
            unsupported.append(f"{model.names[joint_id]} ({kind}, nq={joint.nq}, nv={joint.nv})")
    if unsupported:
        raise ValueError(f"{label} has unsupported joints: {', '.join(unsupported)}; expected "
                         "joints with nq == nv or one of " + ", ".join(UNIT_NORM_COORDINATES))


def unit_norm_slices(model: pin.Model, first_joint: int = 1) -> list[tuple[str, int, int]]:
    """(joint name, start, stop) in q of every unit-norm coordinate group of the joints
    ``first_joint`` onwards (see :data:`UNIT_NORM_COORDINATES`)."""
    slices = []
    for joint_id in range(first_joint, model.njoints):
        joint = model.joints[joint_id]
        if joint.nq != joint.nv:
            first, stop = UNIT_NORM_COORDINATES[joint.shortname()]
            slices.append((model.names[joint_id], joint.idx_q + first, joint.idx_q + stop))
    return slices


def position_limits_in_velocity_order(model: pin.Model,
                                      first_dof: int) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper), each (nv − first_dof,): the position limits of the velocity dofs
    ``first_dof`` onwards. A dof of an nq = nv joint has its coordinate's limits; a dof of
    an nq ≠ nv joint has ±inf."""
    lower = np.full(model.nv - first_dof, -np.inf)
    upper = np.full(model.nv - first_dof, np.inf)
    for joint_id in range(1, model.njoints):
        joint = model.joints[joint_id]
        if joint.idx_v < first_dof or joint.nq != joint.nv:
            continue
        rows = slice(joint.idx_v - first_dof, joint.idx_v - first_dof + joint.nv)
        lower[rows] = model.lowerPositionLimit[joint.idx_q:joint.idx_q + joint.nq]
        upper[rows] = model.upperPositionLimit[joint.idx_q:joint.idx_q + joint.nq]
    return lower, upper
