"""Levels on τ and f, one-sided bounds, mixed levels: the stacked projection and the reports.

Each Command's level reports must be the violation of the task's own rows evaluated on the
decoded physical variables, E_qdd q̈ + E_tau τ + Σ E_f f, computed here independently of
the projection on x.
"""

from __future__ import annotations

import numpy as np
import pytest
from formulation_cases import random_state, seven_level_controller

from dynstack.hqp import row_violation
from dynstack.tasks import ForceRegularization, TorqueLimits
from dynstack.tasks.base import Task, TaskRows


class _TorqueCeiling(Task):
    """One-sided rows τ_j ≤ ceiling_j on a few joints, lower = −inf."""

    def __init__(self, robot, joints, ceilings):
        super().__init__(robot, "torque_ceiling")
        self.joints, self.ceilings = np.asarray(joints), np.asarray(ceilings, dtype=float)

    def compute(self, robot, contacts, t):
        E_tau = np.zeros((self.joints.size, robot.na))
        E_tau[np.arange(self.joints.size), self.joints] = 1.0
        return TaskRows(E_tau=E_tau, lower=np.full(self.joints.size, -np.inf), upper=self.ceilings)


def _physical_values(rows, command):
    value = np.zeros(rows.lower.shape[0])
    if rows.E_qdd is not None:
        value += rows.E_qdd @ command.qdd
    if rows.E_tau is not None:
        value += rows.E_tau @ command.tau
    for name, block in (rows.E_f or {}).items():
        value += block @ command.forces[name].ravel()
    return value


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_reports_are_the_physical_violations_with_torque_and_force_levels(robots, formulation):
    robot = robots("talos")
    rng = np.random.default_rng(8)
    q, v = random_state(robot, rng)
    controller = seven_level_controller(robot, q, v, rng, formulation=formulation)
    controller.insert_level("torque_limits", TorqueLimits(robot), after="joint_limits")
    controller.push_level("forces", ForceRegularization(robot, weight=1e-3))
    natural = controller.step(q, v, 0.0).tau
    joints = np.argsort(-np.abs(natural))[:3]
    # binding ceilings, 5 N·m below the torques the stack gives without them
    controller.insert_level("torque_ceiling", _TorqueCeiling(robot, joints, natural[joints] - 5.0),
                            before="com")
    command = controller.step(q, v, 0.0)
    assert command.ok, command.status
    assert np.all(command.tau[joints] <= natural[joints] - 5.0 + 1e-6)
    robot.update(q, v)
    for level, report in zip(controller.stack, command.levels):
        assert report.name == level.name
        rows = level.tasks[0].compute(robot, controller.contacts, 0.0)
        expected = row_violation(_physical_values(rows, command), rows.lower, rows.upper)
        scale = 1.0 + np.abs(np.where(np.isfinite(rows.upper), rows.upper, 0.0)).max()
        np.testing.assert_allclose(report.violation, expected, atol=1e-7 * scale)
    assert np.isfinite(command.tau).all()
    assert command.level("torque_ceiling").norm == pytest.approx(0.0, abs=1e-6)
