"""Gaze: a camera axis of a frame points at a 3D target."""

from __future__ import annotations

import numpy as np

from dynstack.tasks._common import Gain, VectorReference, vector
from dynstack.tasks._kernels import gaze_rows
from dynstack.tasks.base import RowLayout, Task


def _camera_basis(axis: np.ndarray) -> np.ndarray:
    """Rows (u1, u2, axis): a right-handed orthonormal basis whose third vector is axis.

    u1 = normalised(y × axis) (z × axis when axis is close to y): for axis = z the basis
    is the frame's own (x, y, z), the pinhole convention of an optical frame.
    """
    helper = np.array([0.0, 1.0, 0.0]) if abs(axis[1]) < 0.9 else np.array([0.0, 0.0, 1.0])
    u1 = np.cross(helper, axis)
    u1 /= np.linalg.norm(u1)
    u2 = np.cross(axis, u1)
    return np.array([u1, u2, axis])


class GazeTask(Task):
    """Image-plane gaze: the projection of the target on the camera's image is centred.

    The target in camera coordinates is c = (x, y, z) = P Rᵀ (p_t − p), with (R, p) the
    frame placement and P the rows (u1, u2, axis) of a camera basis around ``axis``
    (given in the frame). The feature is the perspective projection (2 rows)::

        s = (x / z, y / z),   driven to 0:   s̈ = −kp s − kd ṡ

    Its derivatives, with (v, ω) the frame's LWA velocity, w = p_t − p and
    y = ṗ_t − v + w × ω (world)::

        ċ = P Rᵀ y,   c̈ = P Rᵀ (ẏ − ω × y),   ẏ = p̈_t − a + ẇ × ω + w × ω̇
        ṡ = L ċ,      s̈ = L c̈ − 2 (ż / z) ṡ,   L = [[1/z, 0, −x/z²], [0, 1/z, −y/z²]]

    so the rows are  L P Rᵀ [−I₃, [w]×] J6 q̈ = −kp s − kd ṡ − drift_s, where drift_s is
    s̈ at q̈ = 0 (exact, including the second-order terms of the frame velocity).

    The feature is defined for a target in front of the camera (z > 0); with the target
    behind (z < 0) the same rows centre it behind, so start with the target visible.

    Args:
        robot: the Robot.
        frame: the camera frame.
        target: (3,) world point or a trajectory ``sample(t) -> (p, ṗ, p̈)``.
        axis: the optical axis in the frame's coordinates (normalised), default z.
        kp, kd: non-negative gains (scalars or (2,)); kd defaults to 2√kp.
        name: default ``"gaze_<frame>"``.
    """

    kp = Gain(2)
    kd = Gain(2)

    target = VectorReference(3)

    def __init__(
        self, robot, frame: str, target, axis=(0.0, 0.0, 1.0), kp=10.0, kd=None, name=None
    ):
        super().__init__(robot, name or f"gaze_{frame}", (frame,))
        self.frame = frame
        axis = vector("axis", axis, 3)
        norm = np.linalg.norm(axis)
        if norm < 1e-12:
            raise ValueError("axis must be non-zero")
        self.axis = axis / norm
        self._basis = _camera_basis(self.axis)
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        self.target = target


    def feature(self, robot, t: float) -> np.ndarray:
        """s = (x/z, y/z) of the target in camera coordinates."""
        target, _, _ = self._target.sample(t)
        placement = robot.placement(self.frame)
        camera = self._basis @ (placement.rotation.T @ (target - placement.translation))
        return camera[:2] / camera[2]

    def error(self, robot, t: float) -> np.ndarray:
        """0 − s: the reference (image centre) minus the feature."""
        return -self.feature(robot, t)

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(2)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        target, target_velocity, target_acceleration = self._target_sample(t)
        homogeneous, jacobian, velocity, drift = robot.frame_motion(self.frame)
        gaze_rows(homogeneous, velocity, drift, jacobian, self._basis, target, target_velocity,
                  target_acceleration, self.kp, self.kd, block.E_qdd, block.lower)
        block.upper[:] = block.lower
