"""ComTask against Pinocchio's COM and finite differences."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from task_references import along, jacobian_fd, second_derivative
from shared_references import assert_close, random_state

from dynstack.tasks import ComTask


def test_rows_are_the_com_jacobian_and_drift(robot, reference):
    q, v = random_state(robot, np.random.default_rng(4))
    robot.update(q, v)
    rows = ComTask(robot, kp=0.0, kd=0.0).compute(robot, {}, 0.0)
    data = robot.model.createData()
    assert_close(
        rows.E_qdd, pin.jacobianCenterOfMass(robot.model, data, q), what="J_com vs pinocchio"
    )
    assert_close(
        rows.E_qdd, jacobian_fd(robot, q, reference.com), what="J_com vs finite differences"
    )
    drift = second_derivative(lambda s: reference.com(along(robot, q, v, s)))
    assert_close(-rows.lower, drift, what="COM drift")


def test_gains_mask_and_rows(robot, reference):
    q, v = random_state(robot, np.random.default_rng(5))
    robot.update(q, v)
    com = reference.com(q)
    data = robot.model.createData()
    pin.centerOfMass(robot.model, data, q, v)
    com_velocity = data.vcom[0].copy()
    target = com + np.array([0.01, -0.02, 0.03])
    free = ComTask(robot, target, kp=0.0, kd=0.0).compute(robot, {}, 0.0)
    rows = ComTask(robot, target, kp=4.0, kd=1.5, mask=(True, False, True)).compute(robot, {}, 0.0)
    expected = 4.0 * (target - com) - 1.5 * com_velocity
    assert_close(rows.lower - free.lower[[0, 2]], expected[[0, 2]], what="PD on x, z")
    selection = np.array([[1.0, 1.0, 0.0]])
    rows = ComTask(robot, target, kp=4.0, kd=0.0, rows=selection).compute(robot, {}, 0.0)
    assert_close(rows.E_qdd, selection @ free.E_qdd, what="row selection")
    assert_close(
        rows.lower - selection @ free.lower, selection @ (4.0 * (target - com)), what="selected PD"
    )


def test_on_segment_keeps_the_com_on_the_vertical_plane(robot):
    p_a, p_b = np.array([0.0, 0.1, 0.0]), np.array([0.2, -0.1, 0.0])
    task = ComTask.on_segment(robot, p_a, p_b, kp=1.0, kd=0.0)
    normal = task.rows[0]
    assert task.rows.shape == (1, 3)
    assert abs(normal @ (p_b - p_a)) < 1e-12 and abs(normal[2]) < 1e-12
    assert abs(np.linalg.norm(normal) - 1.0) < 1e-12
    robot.update(robot.q_ref, np.zeros(robot.nv))
    offset = normal @ (robot.com - p_a)
    assert_close(task.error(robot, 0.0), [-offset], what="distance to the plane")
    feet = ComTask.on_segment(robot, robot.frames["left_foot"], robot.frames["right_foot"])
    left = robot.placement(robot.frames["left_foot"]).translation
    assert_close(
        feet.rows @ (robot.placement(robot.frames["right_foot"]).translation - left), [0.0]
    )
    with pytest.raises(ValueError, match="segment"):
        ComTask.on_segment(robot, p_a, p_a + [0, 0, 1])


def test_bad_inputs(robot):
    with pytest.raises(ValueError, match="reference"):
        ComTask(robot, reference=[0.0, 0.0])
    with pytest.raises(ValueError, match="reference"):
        ComTask(robot, reference=[0.0, np.nan, 0.0])
    with pytest.raises(ValueError, match="kd"):
        ComTask(robot, kd=-0.1)
    with pytest.raises(ValueError, match="rows"):
        ComTask(robot, rows=np.ones((2, 2)))
    with pytest.raises(ValueError, match="mask"):
        ComTask(robot, mask=(1, 0))
    with pytest.raises(ValueError, match="not both"):
        ComTask(robot, mask=(1, 0, 0), rows=[[1.0, 0, 0]])
