"""Joint position and velocity limits as acceleration bounds."""

from __future__ import annotations

import numpy as np

from dynstack.tasks._common import actuated_joints, compact_index, positive
from dynstack.tasks._kernels import joint_limit_bounds, joint_limit_rows
from dynstack.tasks.base import RowLayout, Task

#: Default position-limit horizon, in control steps: h = DEFAULT_HORIZON_STEPS · dt.
DEFAULT_HORIZON_STEPS = 10


class JointLimits(Task):
    """Bounds on the actuated q̈ keeping q and v within their limits (inequality rows).

    Position: the constant-acceleration prediction over a horizon h stays inside,
    q + v h + ½ q̈ h² ∈ [q_l, q_u], i.e.::

        2 (q_l − q − v h) / h²  <=  q̈  <=  2 (q_u − q − v h) / h²

    The end-of-horizon prediction alone lets a fast joint overshoot the limit inside the
    horizon (the parabola's apex lies before h when the distance to the limit d is below
    v h / 2); there the bound becomes the braking deceleration that stops the joint
    exactly at the limit, q̈ <= −v² / (2 d) (resp. q̈ >= v² / (2 d) towards q_l). Both
    expressions agree at d = v h / 2, so the bound is continuous. The braking bound never
    asks more than the deceleration that stops the joint within one control step,
    v / dt (reached for d < v dt / 2): closer to the limit, −v² / (2 d) grows without
    bound as d → 0 and would throw a joint resting on its limit backwards (a joint at
    1e-12 rad from its limit at 1e-4 rad/s was asked −2460 rad/s² in arm_step). While
    braking, the opposite limit's prediction (which extrapolates the motion past the
    stop) yields to the braking bound.

    Velocity: one control step keeps |v + q̈ dt| <= v_max, i.e.
    (−v_max − v)/dt <= q̈ <= (v_max − v)/dt.

    The bounds are the intersection of the two intervals. When they do not overlap (the
    state already violates a limit, or is moving too fast to stop within h), the
    position interval is clipped into the velocity interval: the result is the velocity
    bound closest to what the position limit asks, so lower <= upper always and the
    joint is brought back as fast as the velocity limit allows. A longer horizon h
    starts braking earlier (smaller decelerations); h = dt would allow the joint to
    reach the limit at full speed. Infinite limits give infinite bounds; a velocity
    limit of 0 (unspecified in the URDF) is treated as no velocity limit.

    One row per velocity dof of the selected joints. A dof of an nq ≠ nv joint
    (continuous, spherical, planar) has infinite position limits
    (:attr:`Robot.lower_position_limit`): only its velocity limit bounds it.

    Args:
        robot: the Robot (limits from ``lower_position_limit``, ``upper_position_limit``,
            ``velocity_limit``).
        dt: the control period (s).
        horizon: h (s), default ``DEFAULT_HORIZON_STEPS · dt``; must be >= dt.
        joints: actuated joint names (default all).
        name: default ``"joint_limits"``.
    """

    def __init__(
        self, robot, dt: float, horizon: float | None = None, joints=None, name="joint_limits"
    ):
        super().__init__(robot, name)
        self.dt = positive("dt", dt)
        self.horizon = (
            DEFAULT_HORIZON_STEPS * self.dt if horizon is None else positive("horizon", horizon)
        )
        if self.horizon < self.dt:
            raise ValueError(f"horizon ({self.horizon}) must be at least dt ({self.dt})")
        selection = actuated_joints(robot, joints)
        actuated = selection.dofs
        self._q_indices, self._v_indices = selection.idx_q, selection.idx_v
        self._idx_q = compact_index(selection.idx_q)
        self.joints = list(selection.joints)
        self.lower_position = np.asarray(robot.lower_position_limit, dtype=float)[actuated]
        self.upper_position = np.asarray(robot.upper_position_limit, dtype=float)[actuated]
        velocity_limit = np.asarray(robot.velocity_limit, dtype=float)[actuated]
        self.velocity_limit = np.where(velocity_limit > 0, velocity_limit, np.inf)

    def bounds(self, q_joints: np.ndarray, v_joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) on q̈ of the rows at positions ``q[idx_q]`` and velocities
        ``v[idx_v]`` of each row (a dof of an nq ≠ nv joint: any finite position).

        Evaluated joint by joint by ``_kernels.joint_limit_bounds``.
        """
        q_joints = np.asarray(q_joints, dtype=float)
        v_joints = np.asarray(v_joints, dtype=float)
        lower, upper = np.empty(q_joints.shape[0]), np.empty(q_joints.shape[0])
        joint_limit_bounds(q_joints, v_joints, self.horizon, self.dt, self.lower_position,
                           self.upper_position, self.velocity_limit, lower, upper)
        return lower, upper

    def error(self, robot, t: float) -> np.ndarray:
        """Signed position-limit violation per row (q − q_u above, q − q_l below, else 0;
        0 for a dof of an nq ≠ nv joint)."""
        q = robot.q[self._idx_q]
        return np.maximum(q - self.upper_position, 0.0) + np.minimum(q - self.lower_position, 0.0)

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(len(self._v_indices))

    def write_rows(self, robot, contacts, t: float, block) -> None:
        joint_limit_rows(robot.q, robot.v, self._q_indices, self._v_indices, self.horizon,
                         self.dt, self.lower_position, self.upper_position, self.velocity_limit,
                         block.E_qdd, block.lower, block.upper)
