"""Joint posture: actuated joint positions towards a reference."""

from __future__ import annotations

import numpy as np

from dynstack.tasks._common import (
    Gain,
    actuated_joints,
    array_sampler,
    compact_index,
    is_trajectory,
)
from dynstack.tasks._kernels import joint_space_rows
from dynstack.tasks.base import RowLayout, Task
from dynstack.tasks.trajectories import Constant


class PostureTask(Task):
    """Rows on q̈ of the selected actuated joints (one-angle joints)::

        q̈_j = a_ref + kd (v_ref − v_j) + kp (q_ref − q_j)

    Args:
        robot: the Robot.
        q_ref: the reference: a full configuration (nq,) (e.g. ``robot.q_ref``), the
            actuated positions (na,), the positions of ``joints`` (len(joints),), or a
            trajectory ``sample(t) -> (q, v, a)`` of the positions of ``joints``.
        kp, kd: non-negative gains, scalars or per joint; kd defaults to 2√kp.
        joints: actuated joint names (default: all of them, in velocity order).
        name: default ``"posture"``.
    """

    kp = Gain(lambda task: len(task.joints))
    kd = Gain(lambda task: len(task.joints))

    def __init__(self, robot, q_ref, kp=1.0, kd=None, joints=None, name="posture"):
        super().__init__(robot, name)
        self._actuated, idx_q, idx_v = actuated_joints(robot, joints)
        self._q_indices, self._v_indices = idx_q.astype(np.int64), idx_v.astype(np.int64)
        self._idx_q, self._idx_v = compact_index(idx_q), compact_index(idx_v)
        self.joints = [robot.actuated_joint_names[i] for i in self._actuated]
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        self._nq, self._na = robot.nq, robot.na
        self.q_ref = q_ref

    @property
    def q_ref(self):
        """The reference trajectory of the selected joints' positions."""
        return self._q_ref

    @q_ref.setter
    def q_ref(self, value):
        if not is_trajectory(value):
            value = Constant(self._selected_positions(value))
        self._q_ref = value
        self._sample = array_sampler(value, len(self.joints))

    def _selected_positions(self, value) -> np.ndarray:
        value = np.array(value, dtype=float)
        n = len(self.joints)
        if value.shape == (self._nq,):
            value = value[self._idx_q]
        elif value.shape == (self._na,) and n != self._na:
            value = value[self._actuated]
        elif value.shape != (n,):
            raise ValueError(
                f"q_ref has shape {value.shape}, expected ({self._nq},) a configuration, "
                f"({self._na},) the actuated positions or ({n},) the selected joints"
            )
        if not np.isfinite(value).all():
            raise ValueError("q_ref contains NaN or inf")
        return value

    def error(self, robot, t: float) -> np.ndarray:
        """q_ref − q on the selected joints."""
        position_ref, _, _ = self._q_ref.sample(t)
        return position_ref - robot.q[self._idx_q]

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(len(self.joints))

    def write_rows(self, robot, contacts, t: float, block) -> None:
        position_ref, velocity_ref, acceleration_ref = self._sample(t)
        joint_space_rows(position_ref, velocity_ref, acceleration_ref, robot.q, robot.v,
                         self._q_indices, self._v_indices, self.kp, self.kd, block.E_qdd,
                         block.lower, block.upper)
