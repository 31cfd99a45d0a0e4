"""SE3Task rows against finite differences of Pinocchio placements."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from shared_references import assert_close, random_state
from task_references import (
    along,
    first_derivative,
    jacobian_fd,
    rotation_difference,
    second_derivative,
)

from dynstack.tasks import SE3Task
from dynstack.tasks.trajectories import MinJerkSE3


@pytest.mark.parametrize("role", ["left_hand", "right_foot", "head"])
def test_rows_are_the_jacobian_and_drift(robot, reference, role):
    rng = np.random.default_rng(1)
    q, v = random_state(robot, rng)
    frame = robot.frames[role]
    robot.update(q, v)
    task = SE3Task(robot, frame, kp=0.0, kd=0.0)
    rows = task.compute(robot, {}, 0.0)
    assert rows.is_equality and rows.E_tau is None and rows.E_f is None

    linear = jacobian_fd(robot, q, lambda qq: reference.placement(qq, frame).translation)
    angular = jacobian_fd(
        robot, q, lambda qq: reference.placement(qq, frame).rotation, rotation_difference
    )
    assert_close(rows.E_qdd, np.vstack((linear, angular)), what="E_qdd")

    linear_drift = second_derivative(
        lambda s: reference.placement(along(robot, q, v, s), frame).translation
    )
    angular_drift = first_derivative(
        lambda s: reference.velocity(along(robot, q, v, s), v, frame)[3:]
    )
    # rows: E q̈ = −drift when the gains and the reference acceleration are zero.
    assert_close(-rows.lower, np.concatenate((linear_drift, angular_drift)), what="drift")


def test_gains_and_mask(robot, reference):
    rng = np.random.default_rng(2)
    q, v = random_state(robot, rng)
    frame = robot.frames["right_hand"]
    robot.update(q, v)
    current = reference.placement(q, frame)
    target = pin.SE3(
        pin.exp3(np.array([0.1, -0.2, 0.3])) @ current.rotation,
        current.translation + [0.05, 0, -0.02],
    )
    mask = (True, True, False, False, False, True)
    free = SE3Task(robot, frame, target, kp=0.0, kd=0.0, mask=mask).compute(robot, {}, 0.0)
    task = SE3Task(robot, frame, target, kp=7.0, kd=3.0, mask=mask)
    rows = task.compute(robot, {}, 0.0)
    error = np.concatenate(
        (target.translation - current.translation, pin.log3(target.rotation @ current.rotation.T))
    )
    selected = np.array(mask)
    assert rows.n_rows == 3
    assert_close(rows.E_qdd, free.E_qdd, what="E_qdd independent of gains")
    expected = 7.0 * error - 3.0 * reference.velocity(q, v, frame)
    assert_close(rows.lower - free.lower, expected[selected], what="PD terms")
    assert_close(task.error(robot, 0.0), error[selected], what="error")


def test_trajectory_feed_forward(robot):
    q, v = random_state(robot, np.random.default_rng(3))
    frame = robot.frames["left_hand"]
    robot.update(q, v)
    start = robot.placement(frame)
    goal = pin.SE3(
        pin.exp3(np.array([0.0, 0.0, 0.5])) @ start.rotation, start.translation + [0.1, 0.1, 0.0]
    )
    trajectory = MinJerkSE3([0.0, 1.0], [start, goal])
    placement_ref, velocity_ref, acceleration_ref = trajectory.sample(0.4)
    without = SE3Task(robot, frame, placement_ref, kp=5.0, kd=2.0).compute(robot, {}, 0.4)
    task = SE3Task(robot, frame, robot.placement(frame), kp=5.0, kd=2.0)
    task.reference = trajectory
    rows = task.compute(robot, {}, 0.4)
    assert_close(
        rows.lower - without.lower, acceleration_ref + 2.0 * velocity_ref, what="feed-forward"
    )


def test_closed_loop_converges(robot):
    """Following the rows (least squares on a kinematic double integrator) reaches the target."""
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    frame = robot.frames["right_hand"]
    robot.update(q, v)
    start = robot.placement(frame)
    target = pin.SE3(
        pin.exp3(np.array([0.2, 0.0, -0.2])) @ start.rotation,
        start.translation + [0.05, -0.03, 0.04],
    )
    task = SE3Task(robot, frame, target, kp=25.0, kd=10.0)
    initial = np.linalg.norm(task.error(robot, 0.0))
    dt = 0.01
    for _ in range(150):
        robot.update(q, v)
        rows = task.compute(robot, {}, 0.0)
        qdd = np.linalg.lstsq(rows.E_qdd, rows.lower, rcond=None)[0]
        v = v + dt * qdd
        q = pin.integrate(robot.model, q, dt * v)
    robot.update(q, v)
    assert np.linalg.norm(task.error(robot, 0.0)) < 0.02 * initial


def test_bad_inputs(robot):
    frame = robot.frames["left_hand"]
    with pytest.raises(ValueError, match="kp"):
        SE3Task(robot, frame, kp=-1.0)
    with pytest.raises(ValueError, match="kd"):
        SE3Task(robot, frame, kd=[1.0, 2.0])
    with pytest.raises(ValueError, match="kp"):
        SE3Task(robot, frame, kp=np.nan)
    with pytest.raises(ValueError, match="mask"):
        SE3Task(robot, frame, mask=(1, 1, 1))
    with pytest.raises(ValueError, match="mask"):
        SE3Task(robot, frame, mask=(0,) * 6)
    with pytest.raises(ValueError, match="reference"):
        SE3Task(robot, frame, reference=np.eye(4))
    misspelt = frame[:-1] + ("x" if frame[-1] != "x" else "y")
    with pytest.raises(ValueError, match=frame):
        SE3Task(robot, misspelt)


def _in_frame_axes(rotation, six):
    """R6ᵀ six: a (6,) or (6, n) in world axes, in the axes of a frame of rotation R."""
    return np.concatenate((rotation.T @ six[:3], rotation.T @ six[3:]))


@pytest.mark.parametrize("mask", [None, (0, 0, 1, 0, 0, 0), (1, 0, 1, 0, 1, 1)])
def test_local_axes_rows_are_the_jacobian_and_drift_in_the_frame(robot, reference, mask):
    rng = np.random.default_rng(11)
    q, v = random_state(robot, rng)
    frame = robot.frames["left_foot"]
    robot.update(q, v)
    rows = SE3Task(robot, frame, kp=0.0, kd=0.0, mask=mask, local=True).compute(robot, {}, 0.0)
    selected = np.ones(6, bool) if mask is None else np.array(mask, bool)
    rotation = reference.placement(q, frame).rotation

    linear = jacobian_fd(robot, q, lambda qq: reference.placement(qq, frame).translation)
    angular = jacobian_fd(
        robot, q, lambda qq: reference.placement(qq, frame).rotation, rotation_difference
    )
    assert_close(rows.E_qdd, _in_frame_axes(rotation, np.vstack((linear, angular)))[selected],
                 what="E_qdd in the frame's axes")
    linear_drift = second_derivative(
        lambda s: reference.placement(along(robot, q, v, s), frame).translation
    )
    angular_drift = first_derivative(
        lambda s: reference.velocity(along(robot, q, v, s), v, frame)[3:]
    )
    drift = _in_frame_axes(rotation, np.concatenate((linear_drift, angular_drift)))
    assert_close(-rows.lower, drift[selected], what="drift in the frame's axes")


def test_local_axes_gains_weigh_the_frames_axes(robot, reference):
    rng = np.random.default_rng(12)
    q, v = random_state(robot, rng)
    frame = robot.frames["right_hand"]
    robot.update(q, v)
    current = reference.placement(q, frame)
    target = pin.SE3(pin.exp3(np.array([0.2, 0.1, -0.3])) @ current.rotation,
                     current.translation + [0.03, -0.04, 0.05])
    kp, kd = np.array([1.0, 20.0, 300.0, 4.0, 50.0, 6.0]), np.array([2.0, 0.5, 9.0, 1.0, 3.0, 7.0])
    mask = (1, 1, 1, 1, 0, 1)
    task = SE3Task(robot, frame, target, kp=kp, kd=kd, mask=mask, local=True)
    free = SE3Task(robot, frame, target, kp=0.0, kd=0.0, mask=mask, local=True)
    rows, free_rows = task.compute(robot, {}, 0.0), free.compute(robot, {}, 0.0)
    error = np.concatenate((target.translation - current.translation,
                            pin.log3(target.rotation @ current.rotation.T)))
    local_error = _in_frame_axes(current.rotation, error)
    local_velocity = _in_frame_axes(current.rotation, reference.velocity(q, v, frame))
    selected = np.array(mask, bool)
    assert_close(rows.lower - free_rows.lower,
                 (kp * local_error - kd * local_velocity)[selected], what="PD terms, frame axes")
    assert_close(task.error(robot, 0.0), local_error[selected], what="error in the frame's axes")
    world = SE3Task(robot, frame, target, kp=kp, kd=kd, mask=mask)
    assert not np.allclose(world.compute(robot, {}, 0.0).lower, rows.lower)


def test_local_must_be_a_boolean(robot):
    with pytest.raises(ValueError, match="local must be True or False"):
        SE3Task(robot, robot.frames["left_hand"], local="yes")
