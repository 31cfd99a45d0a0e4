"""Joint posture: actuated joint positions towards a reference."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.tasks._common import (
    Gain,
    actuated_joints,
    array_sampler,
    compact_index,
    is_trajectory,
)
from dynstack.tasks._kernels import joint_space_rows, joint_space_rows_from_error
from dynstack.tasks.base import RowLayout, Task
from dynstack.tasks.trajectories import Constant


class PostureTask(Task):
    """Rows on q̈ of the selected actuated joints, one per velocity dof::

        q̈_j = a_ref + kd (v_ref − v_j) + kp (q_ref ⊖ q)_j

    where q_ref ⊖ q = ``pin.difference(model, q, q_ref)`` on the selected dofs: q_ref − q
    for joints with nq = nv; in the tangent space for a continuous joint (the angle
    difference, wrapped to (−π, π]) or a spherical one (the rotation vector of
    R(q)ᵀ R(q_ref)).

    Args:
        robot: the Robot.
        q_ref: the reference: a full configuration (nq,) (e.g. ``robot.q_ref``), the
            actuated joints' configuration (nq − 7 with a free flyer, else nq), the
            configuration of ``joints`` (their nq coordinates, joint after joint), or a
            trajectory ``sample(t) -> (q, v, a)``: q the configuration of ``joints``, v and
            a one entry per row.
        kp, kd: non-negative gains, scalars or one per row; kd defaults to 2√kp.
        joints: actuated joint names (default: all of them, in velocity order).
        name: default ``"posture"``.
    """

    kp = Gain(lambda task: task._rows)
    kd = Gain(lambda task: task._rows)

    def __init__(self, robot, q_ref, kp=1.0, kd=None, joints=None, name="posture"):
        super().__init__(robot, name)
        selection = actuated_joints(robot, joints)
        self._selection, self._vector_space = selection, selection.vector_space
        self._rows = len(selection.idx_v)
        self._q_indices, self._v_indices = selection.idx_q, selection.idx_v
        self._idx_q, self._idx_v = compact_index(selection.idx_q), compact_index(selection.idx_v)
        self.joints = list(selection.joints)
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        self._nq, self._root_nq = robot.nq, 7 if robot.has_free_flyer else 0
        self.q_ref = q_ref

    @property
    def q_ref(self):
        """The reference trajectory of the selected joints' configuration."""
        return self._q_ref

    @q_ref.setter
    def q_ref(self, value):
        if not is_trajectory(value):
            value = Constant(self._selected_configuration(value))
        self._q_ref = value
        self._sample = self._sampler(value)

    def _sampler(self, trajectory):
        """``sample(t)`` -> (configuration (k,), velocity (m,), acceleration (m,))."""
        rows, size = self._rows, len(self._selection.configuration)
        if size == rows:
            return array_sampler(trajectory, rows)
        if isinstance(trajectory, Constant):
            zeros = np.zeros(rows)
            zeros.flags.writeable = False
            return lambda t: (trajectory.value, zeros, zeros)

        def sample(t: float):
            position, velocity, acceleration = trajectory.sample(t)
            return (np.broadcast_to(np.asarray(position, dtype=float), (size,)),
                    np.broadcast_to(np.asarray(velocity, dtype=float), (rows,)),
                    np.broadcast_to(np.asarray(acceleration, dtype=float), (rows,)))

        return sample

    def _selected_configuration(self, value) -> np.ndarray:
        value = np.array(value, dtype=float)
        coordinates = self._selection.configuration
        n, actuated = len(coordinates), self._nq - self._root_nq
        if value.shape == (self._nq,):
            value = value[coordinates]
        elif value.shape == (actuated,) and n != actuated:
            value = value[coordinates - self._root_nq]
        elif value.shape != (n,):
            raise ValueError(
                f"q_ref has shape {value.shape}, expected ({self._nq},) a configuration, "
                f"({actuated},) the actuated joints' configuration or ({n},) the selected "
                "joints'"
            )
        if not np.isfinite(value).all():
            raise ValueError("q_ref contains NaN or inf")
        return value

    def _difference(self, robot, position_ref) -> np.ndarray:
        """q_ref ⊖ q on the selected dofs, through ``pin.difference``."""
        target = robot.q.copy()
        target[self._selection.configuration] = position_ref
        return pin.difference(robot.model, robot.q, target)[self._v_indices]

    def error(self, robot, t: float) -> np.ndarray:
        """q_ref ⊖ q on the selected dofs (q_ref − q for nq = nv joints)."""
        position_ref, _, _ = self._q_ref.sample(t)
        if self._vector_space:
            return position_ref - robot.q[self._idx_q]
        return self._difference(robot, np.asarray(position_ref, dtype=float))

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(self._rows)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        position_ref, velocity_ref, acceleration_ref = self._sample(t)
        if self._vector_space:
            joint_space_rows(position_ref, velocity_ref, acceleration_ref, robot.q, robot.v,
                             self._q_indices, self._v_indices, self.kp, self.kd, block.E_qdd,
                             block.lower, block.upper)
        else:
            joint_space_rows_from_error(self._difference(robot, position_ref), velocity_ref,
                                        acceleration_ref, robot.v, self._v_indices, self.kp,
                                        self.kd, block.E_qdd, block.lower, block.upper)
