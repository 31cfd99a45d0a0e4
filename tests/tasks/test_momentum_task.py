"""MomentumTask against Pinocchio's centroidal functions and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from task_references import along, first_derivative
from shared_references import assert_close, random_state

from dynstack.robot import load_robot
from dynstack.tasks import MomentumTask


def test_rows_against_pinocchio_centroidal_dynamics(robot):
    q, v = random_state(robot, np.random.default_rng(30))
    robot.update(q, v)
    task = MomentumTask(robot, kd=0.0)
    rows = task.compute(robot, {}, 0.0)
    data = robot.model.createData()
    centroidal_map = pin.computeCentroidalMap(robot.model, data, q)
    assert_close(rows.E_qdd, centroidal_map, what="A_G")
    momentum = pin.computeCentroidalMomentum(robot.model, data, q, v).vector
    assert_close(task.momentum(robot), momentum, what="h_G")
    pin.computeCentroidalMomentumTimeVariation(robot.model, data, q, v, np.zeros(robot.nv))
    assert_close(-rows.lower, data.dhg.vector, what="ḣ_G at q̈ = 0 (Ȧ_G v)")


def test_drift_is_the_momentum_rate_along_constant_velocity(robot):
    q, v = random_state(robot, np.random.default_rng(31))
    robot.update(q, v)
    task = MomentumTask(robot, kd=0.0)
    rows = task.compute(robot, {}, 0.0)
    data = robot.model.createData()

    def momentum(s):
        return pin.computeCentroidalMomentum(
            robot.model, data, along(robot, q, v, s), v
        ).vector.copy()

    assert_close(-rows.lower, first_derivative(momentum), what="ḣ_G at q̈ = 0")
    assert_close(rows.E_qdd[:3], robot.mass * robot.J_com, what="linear rows = m J_com")


def test_gain_mask_and_reference(robot):
    q, v = random_state(robot, np.random.default_rng(32))
    robot.update(q, v)
    free = MomentumTask(robot, kd=0.0).compute(robot, {}, 0.0)
    reference = np.arange(6.0)
    task = MomentumTask(robot, reference=reference, kd=2.0, mask=(0, 0, 0, 1, 1, 1))
    rows = task.compute(robot, {}, 0.0)
    error = reference - MomentumTask(robot).momentum(robot)
    assert_close(rows.lower - free.lower[3:], 2.0 * error[3:])
    assert_close(task.error(robot, 0.0), error[3:])


def test_bad_inputs(robot):
    with pytest.raises(ValueError, match="kd"):
        MomentumTask(robot, kd=-1.0)
    with pytest.raises(ValueError, match="reference"):
        MomentumTask(robot, reference=np.zeros(3))
    with pytest.raises(ValueError, match="mask"):
        MomentumTask(robot, mask=(1, 1))
    with pytest.raises(ValueError, match="free-flyer"):
        MomentumTask(load_robot("ur5"))
