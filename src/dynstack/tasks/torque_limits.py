"""Actuator effort limits."""

from __future__ import annotations

import numpy as np

from dynstack.tasks.base import RowLayout, Task, TaskRows


class ConstantTorqueTask(Task):
    """A task whose rows are constant and on τ only (``self._rows``, built once by the
    subclass): the same rows every cycle."""

    _rows: TaskRows

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(self._rows.n_rows, on_tau=True, on_qdd=False)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        rows = self._rows
        block.E_tau[:] = rows.E_tau
        block.lower[:] = rows.lower
        block.upper[:] = rows.upper


class TorqueLimits(ConstantTorqueTask):
    """−τ_max <= τ <= τ_max on all actuated joints (E_tau = I), τ_max the URDF effort.

    An effort limit of 0 (unspecified in the URDF) is treated as unbounded.

    Args:
        robot: the Robot (``effort_limit``, (na,)).
        scale: multiplies the limits (e.g. 0.8 to keep a margin), > 0.
        name: default ``"torque_limits"``.
    """

    def __init__(self, robot, scale: float = 1.0, name="torque_limits"):
        super().__init__(robot, name)
        scale = float(scale)
        if not np.isfinite(scale) or scale <= 0:
            raise ValueError(f"scale must be a positive finite number, got {scale!r}")
        effort = np.asarray(robot.effort_limit, dtype=float)
        effort = scale * np.where(effort > 0, effort, np.inf)
        identity = np.eye(robot.na)
        identity.flags.writeable = False
        upper = effort.copy()
        lower = -effort
        upper.flags.writeable = False
        lower.flags.writeable = False
        self._rows = TaskRows.unchecked(E_tau=identity, lower=lower, upper=upper)
