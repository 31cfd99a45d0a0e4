"""Section II-A: a fixed-base arm (ur5) without contact, one task.

All three formulations meet J q̈ = ë* − J̇ q̇ exactly; each spends the redundancy as its
closed form says:

* RED minimises ‖u‖ = ‖B⁻¹ q̈‖, i.e. q̈ᵀ A q̈: the inertia-weighted solution of eq. (8),
  q̈ = A⁻¹ Jᵀ (J A⁻¹ Jᵀ)⁻¹ a;
* the explicit HQP (last level τ = 0, eq. 20) and PINV (pseudo-inverse on τ) give the
  minimal-torque solution of eq. (7), τ = (J A⁻¹)⁺ (a + J A⁻¹ b).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack import Controller
from dynstack.tasks import SE3Task


@pytest.fixture
def arm(robots):
    robot = robots("ur5")
    rng = np.random.default_rng(2)
    q = robot.q_ref + 0.2 * rng.standard_normal(robot.nq)
    v = 0.3 * rng.standard_normal(robot.nv)
    robot.update(q, v)
    return robot, q, v


def position_task(robot):
    frame = robot.frames["tool"]
    placement = robot.placement(frame)
    reference = pin.SE3(placement.rotation, placement.translation + np.array([0.05, -0.02, 0.03]))
    return SE3Task(robot, frame, reference=reference, kp=30.0, mask=(1, 1, 1, 0, 0, 0), name="tool")


@pytest.mark.parametrize("formulation", ["red", "hqp", "pinv"])
def test_fixed_base_task_is_met_with_the_closed_form_redundancy(arm, formulation):
    robot, q, v = arm
    assert not robot.has_free_flyer and robot.na == robot.nv
    task = position_task(robot)
    controller = Controller(robot, formulation=formulation)
    controller.push_level("tool", task)
    command = controller.step(q, v, 0.0)
    rows = task.compute(robot, {}, 0.0)
    J, a = rows.E_qdd, rows.lower
    assert np.allclose(J @ command.qdd, a, atol=1e-9 * (1 + np.abs(a).max()))
    assert np.allclose(robot.A @ command.qdd + robot.b, command.tau, atol=1e-8 * (1 + np.abs(robot.b).max()))
    A_inv = np.linalg.inv(robot.A)
    if formulation == "red":
        expected_qdd = A_inv @ J.T @ np.linalg.solve(J @ A_inv @ J.T, a)
        assert np.allclose(command.qdd, expected_qdd, atol=1e-8 * (1 + np.abs(expected_qdd).max()))
    else:
        expected_tau = np.linalg.pinv(J @ A_inv) @ (a + J @ A_inv @ robot.b)
        assert np.allclose(command.tau, expected_tau, atol=1e-7 * (1 + np.abs(expected_tau).max()))
