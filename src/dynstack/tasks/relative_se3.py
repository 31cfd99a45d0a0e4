"""Placement of one frame relative to another (hand to hand, hand to torso)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.tasks._common import Gain, compact_index
from dynstack.tasks._relative_kernels import (relative_jacobian_rows, relative_motion,
                                              relative_se3_keyframe_rows, relative_se3_rows)
from dynstack.tasks._kernels import se3_error
from dynstack.tasks.base import RowLayout, Task
from dynstack.tasks.se3 import axis_mask, placement_reference
from dynstack.tasks.trajectories import se3_keyframes


class RelativeSE3Task(Task):
    """Drive the placement of ``frame`` (B) in ``relative_to`` (A) to a reference.

    Everything is in A's axes: the relative placement (p_AB, R_AB) = (R_Aᵀ (p_B − p_A),
    R_Aᵀ R_B), its velocity (ṗ_AB, ω_AB) = J_AB q̇ and its drift (formulas in
    :mod:`dynstack.tasks._relative_kernels`). The rows are eq. (3) on that feature with
    the PD law of :class:`~dynstack.tasks.SE3Task`::

        J_AB[mask] q̈ = (a_ref − drift_AB + kd (v_ref − v_AB) + kp e)[mask],
        e = (p_ref − p_AB, log3(R_ref R_ABᵀ))

    A moving A carries the target along: both frames' joints take part.

    Args:
        robot: the Robot.
        frame: the controlled frame B.
        relative_to: the frame A the placement is measured in.
        reference: a ``pin.SE3`` (B in A, constant) or a trajectory ``sample(t) -> (SE3,
            vel6, acc6)`` in A's axes; default: the current relative placement.
        kp, kd: non-negative gains, scalars or (6,) per axis; kd defaults to 2√kp.
        mask: 6 booleans on A's (x, y, z, rx, ry, rz); default all True.
        name: default ``"relative_<frame>_in_<relative_to>"``.
    """

    kp = Gain(6)
    kd = Gain(6)

    def __init__(self, robot, frame: str, relative_to: str, reference=None, kp=10.0, kd=None,
                 mask=None, name=None):
        if frame == relative_to:
            raise ValueError(f"frame and relative_to are both {frame!r}: a frame relative to "
                             "itself does not move")
        super().__init__(robot, name or f"relative_{frame}_in_{relative_to}",
                         (frame, relative_to))
        self.frame, self.relative_to = frame, relative_to
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        self.mask = axis_mask(mask)
        self._axes = np.flatnonzero(self.mask)
        self._rows = compact_index(self._axes)
        self._slot_b, self._slot_a = robot.frame_slot(frame), robot.frame_slot(relative_to)
        self.reference = self.relative_placement(robot) if reference is None else reference

    @property
    def reference(self):
        """The reference trajectory of B in A (a constant pin.SE3 is wrapped in
        ``Constant``)."""
        return self._reference

    @reference.setter
    def reference(self, value):
        self._reference, self._sample = placement_reference(value)
        self._keyframes = se3_keyframes(self._reference)

    def relative_motion(self, robot):
        """(placement H_AB (4, 4), velocity (6,), drift (6,), Jacobian (6, nv)) of B in A at
        the robot's last update, in A's axes."""
        frame_H, frame_J, frame_v, frame_drift = robot.frame_batch()
        placement, velocity, drift = np.empty((4, 4)), np.empty(6), np.empty(6)
        jacobian = np.empty((6, robot.nv))
        relative_motion(frame_H, frame_v, frame_drift, self._slot_a, self._slot_b, placement,
                        velocity, drift)
        relative_jacobian_rows(frame_H, frame_J, self._slot_a, self._slot_b, np.arange(6),
                               jacobian)
        return placement, velocity, drift, jacobian

    def relative_placement(self, robot):
        """The placement of B in A (a pin.SE3) at the robot's last update."""
        return pin.SE3(self.relative_motion(robot)[0])

    def error(self, robot, t: float) -> np.ndarray:
        """The masked error (p_ref − p_AB, log3(R_ref R_ABᵀ))[mask], in A's axes."""
        reference, _ = self._sample(t)
        error = np.empty(6)
        se3_error(reference, self.relative_motion(robot)[0], error)
        return error[self._rows]

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(self._axes.size)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        if self._keyframes is not None:  # a MinJerkSE3 or a constant: sampled in the kernel
            relative_se3_keyframe_rows(*self._keyframes, float(t), *robot.frame_batch(),
                                       self._slot_a, self._slot_b, self.kp, self.kd,
                                       self._axes, block.E_qdd, block.lower, block.upper)
            return
        reference, reference_motion = self._sample(t)
        relative_se3_rows(reference, reference_motion, *robot.frame_batch(), self._slot_a,
                          self._slot_b, self.kp, self.kd, self._axes, block.E_qdd, block.lower,
                          block.upper)
