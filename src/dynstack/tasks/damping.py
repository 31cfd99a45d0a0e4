"""The paper's "friction" task: joint velocity damping."""

from __future__ import annotations

import numpy as np

from dynstack.tasks.posture import PostureTask


class DampingTask(PostureTask):
    """q̈_j = −kd v_j (+ kp (q_ref ⊖ q)_j with a posture) on the actuated joints, one row
    per velocity dof (``PostureTask``'s rows).

    The "friction" task that fills the bottom of the paper's stacks (Sec. III-D, IV-A):
    it limits the velocity without constraining the posture (kp = 0, the default).

    Args:
        robot: the Robot.
        kd: non-negative damping gain, scalar or one per row.
        joints: actuated joint names (default: all of them).
        posture: optional posture reference (as ``PostureTask.q_ref``); required when kp > 0.
        kp: non-negative posture gain, default 0.
        name: default ``"damping"``.
    """

    def __init__(self, robot, kd=1.0, joints=None, posture=None, kp=0.0, name="damping"):
        if posture is None and np.any(np.asarray(kp, dtype=float) != 0):
            raise ValueError("kp > 0 needs a posture reference (posture=...)")
        super().__init__(
            robot,
            robot.q_ref if posture is None else posture,
            kp=kp,
            kd=kd,
            joints=joints,
            name=name,
        )

    def error(self, robot, t: float) -> np.ndarray:
        """−v on the selected dofs when there is no posture term, else q_ref ⊖ q."""
        if not self.kp.any():
            return -robot.v[self._idx_v]
        return super().error(robot, t)
