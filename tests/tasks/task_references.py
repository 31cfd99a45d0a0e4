"""Pinocchio and finite-difference references for the task tests.

The references below call Pinocchio on their own ``Data`` (never the Robot's cache), so
they are independent of ``dynstack.robot``. Finite differences run along the path
q(s) = integrate(q, v s): with Pinocchio's convention this path has q̈ = 0 (constant v),
so the second derivative of a feature along it is the feature's drift.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

FIRST_STEP = 1e-5
"""Central-difference step of first derivatives."""
SECOND_STEP = 1e-4
"""Step of second differences (round-off grows as eps / h²)."""


class Reference:
    """Pinocchio quantities of one robot model on a private Data."""

    def __init__(self, model):
        self.model = model
        self.data = model.createData()

    def placement(self, q, frame) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.model.getFrameId(frame)].copy()

    def velocity(self, q, v, frame) -> np.ndarray:
        """LOCAL_WORLD_ALIGNED frame velocity (linear, angular)."""
        pin.forwardKinematics(self.model, self.data, q, v)
        frame_id = self.model.getFrameId(frame)
        return pin.getFrameVelocity(
            self.model, self.data, frame_id, pin.LOCAL_WORLD_ALIGNED
        ).vector.copy()

    def com(self, q) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, q).copy()


def along(robot, q, direction, s):
    return pin.integrate(robot.model, q, direction * s)


def first_derivative(feature, step=FIRST_STEP, difference=np.subtract):
    """d feature(s)/ds at s = 0 by central differences; ``difference(a, b)`` ~ a − b."""
    return np.asarray(difference(feature(step), feature(-step))) / (2.0 * step)


def second_derivative(feature, step=SECOND_STEP):
    """d² feature(s)/ds² at s = 0 by the second central difference."""
    return (feature(step) - 2.0 * feature(0.0) + feature(-step)) / (step * step)


def jacobian_fd(robot, q, feature, difference=np.subtract):
    """Columns d feature(integrate(q, s e_j))/ds, j < nv."""
    basis = np.eye(robot.nv)
    columns = [
        first_derivative(lambda s, e=e: feature(along(robot, q, e, s)), difference=difference)
        for e in basis
    ]
    return np.array(columns).T


def rotation_difference(a, b):
    """World-axes rotation vector from b to a: log3(a bᵀ)."""
    return pin.log3(a @ b.T)
