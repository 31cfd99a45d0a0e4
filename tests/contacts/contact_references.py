"""Pinocchio references for the contact tests (on a private Data, independent of the Robot)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def frame_placement(robot, q, frame) -> pin.SE3:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.model.getFrameId(frame)].copy()


def frame_velocity(robot, q, v, frame) -> np.ndarray:
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, v)
    frame_id = robot.model.getFrameId(frame)
    return pin.getFrameVelocity(robot.model, data, frame_id, pin.LOCAL_WORLD_ALIGNED).vector.copy()
