"""Regularization of the joint torques relative to the motors' efforts."""

from __future__ import annotations

import numpy as np

from dynstack.tasks.base import TaskRows
from dynstack.tasks.torque_limits import ConstantTorqueTask


class EffortRegularization(ConstantTorqueTask):
    """τ_j / τmax_j = 0 for every actuated joint j (E_tau = diag(1 / τmax)).

    τmax is the URDF effort (``Robot.effort_limit``); a joint whose effort is
    unspecified (+inf) gets a zero row: it is not regularized. At the bottom of a stack
    (below the posture, which fixes what is left of q̈) it picks, among the contact
    forces the levels above leave free (the internal forces of two or more contacts),
    the ones that ask the least of the motors relative to their efforts: the least
    Σ_j (τ_j / τmax_j)².

    Args:
        robot: the Robot (``effort_limit``, (na,)).
        name: default ``"effort"``.
    """

    def __init__(self, robot, name="effort"):
        super().__init__(robot, name)
        effort = np.asarray(robot.effort_limit, dtype=float)
        scale = np.zeros(robot.na)
        finite = np.isfinite(effort) & (effort > 0)
        scale[finite] = 1.0 / effort[finite]
        rows, zero = np.diag(scale), np.zeros(robot.na)
        for array in (rows, zero):
            array.flags.writeable = False
        self._rows = TaskRows.unchecked(E_tau=rows, lower=zero, upper=zero)
