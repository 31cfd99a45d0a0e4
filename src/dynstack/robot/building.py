"""The edits a robot description makes to its Pinocchio model and reference posture:
added frames, replaced position limits, the standing posture, a forward camera, locked
joints. Each takes names already checked by :mod:`dynstack.robot.loader`."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

OPTICAL_FROM_FORWARD = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation of an optical frame (z forward, x right, y down) in a link frame whose x
axis points forward and z axis up."""


def add_frame(model: pin.Model, name: str, parent: str, translation, rotation=None) -> None:
    """Add the operational frame ``name`` fixed on frame ``parent`` at (rotation,
    translation) in it."""
    parent_frame = model.frames[model.getFrameId(parent)]
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    placement = parent_frame.placement * pin.SE3(rotation, np.asarray(translation, dtype=float))
    model.addFrame(pin.Frame(name, parent_frame.parentJoint, model.getFrameId(parent),
                             placement, pin.FrameType.OP_FRAME))


def add_forward_camera(model: pin.Model, q_ref: np.ndarray, parent: str) -> None:
    """Add the optical frame "camera" on ``parent``, looking along world +x at q_ref."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    parent_rotation = data.oMf[model.getFrameId(parent)].rotation
    add_frame(model, "camera", parent, (0.0, 0.0, 0.0), parent_rotation.T @ OPTICAL_FROM_FORWARD)


def replace_position_limits(model: pin.Model, limits: dict[str, tuple[float, float]]) -> None:
    """Set the position limits of the one-coordinate joints named in ``limits``."""
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for joint, (low, high) in limits.items():
        index = model.joints[model.getJointId(joint)].idx_q
        lower[index], upper[index] = low, high
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def neutral_within_limits(model: pin.Model) -> np.ndarray:
    """``pin.neutral(model)`` with each one-coordinate joint clipped into its limits."""
    q = pin.neutral(model)
    for joint in model.joints[1:]:
        if joint.nq == joint.nv == 1:
            i = joint.idx_q
            q[i] = min(max(q[i], model.lowerPositionLimit[i]), model.upperPositionLimit[i])
    return q


def set_joint_values(model: pin.Model, q: np.ndarray, values: dict) -> None:
    """Write joint name -> value (a number, or the joint's nq coordinates) into q."""
    for name, value in values.items():
        joint = model.joints[model.getJointId(name)]
        q[joint.idx_q:joint.idx_q + joint.nq] = value


def stand_on_ground(model: pin.Model, q: np.ndarray, soles: tuple[str, str],
                    sole_heights: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
    """Move the free-flyer base so that the soles lie flat on z = 0.

    The base is rotated so that the mean orientation of the two sole frames becomes the
    identity (sole z axes vertical, robot facing +x), then translated so that the
    midpoint of the sole frames' origins is at x = y = 0 and the lowest sole plane at
    z = 0; each sole plane lies ``sole_heights`` along its frame's z axis (the z of its
    contact points in the frame). The joint posture is untouched: whether both soles
    then lie on the ground is a property of the posture, checked by the tests.
    """
    q = np.array(q, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    left, right = (data.oMf[model.getFrameId(sole)] for sole in soles)
    mean_rotation = left.rotation @ pin.exp3(0.5 * pin.log3(left.rotation.T @ right.rotation))
    correction = mean_rotation.T
    base = pin.XYZQUATToSE3(q[:7])
    levelled_base = pin.SE3(correction @ base.rotation, correction @ base.translation)
    left_origin = correction @ left.translation
    right_origin = correction @ right.translation
    shift = -np.array([0.5 * (left_origin[0] + right_origin[0]),
                       0.5 * (left_origin[1] + right_origin[1]),
                       min(left_origin[2] + sole_heights[0], right_origin[2] + sole_heights[1])])
    levelled_base.translation = levelled_base.translation + shift
    q[:7] = pin.SE3ToXYZQUAT(levelled_base)
    return q


def lock_joints(model: pin.Model, q: np.ndarray,
                joints: list[str]) -> tuple[pin.Model, np.ndarray]:
    """The model without ``joints`` (fixed at their value in q) and q without them."""
    reduced = pin.buildReducedModel(model, [model.getJointId(joint) for joint in joints], q)
    reduced_q = np.empty(reduced.nq)
    for joint_id in range(1, reduced.njoints):
        joint = reduced.joints[joint_id]
        source = model.joints[model.getJointId(reduced.names[joint_id])]
        reduced_q[joint.idx_q:joint.idx_q + joint.nq] = q[source.idx_q:source.idx_q + source.nq]
    return reduced, reduced_q
