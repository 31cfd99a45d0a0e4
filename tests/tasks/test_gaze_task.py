"""GazeTask: feature against Pinocchio, rows against finite differences of the feature."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from task_references import along
from shared_references import assert_close, random_state

from dynstack.tasks import GazeTask
from dynstack.tasks.trajectories import MinJerk

AXIS = np.array([0.0, 0.0, 1.0])


def _camera(robot):
    return robot.frames["camera"]


def _target_in_front(placement, rng, axis=AXIS):
    """A world point about 1 m along the camera axis, off the axis by up to ~0.3 m."""
    sideways = 0.3 * rng.standard_normal(3)
    sideways -= (sideways @ axis) * axis
    return placement.translation + placement.rotation @ (axis + sideways)


def test_feature_is_the_tangent_of_the_gaze_angle(robot, reference):
    rng = np.random.default_rng(9)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    placement = reference.placement(q, _camera(robot))
    target = _target_in_front(placement, rng)
    task = GazeTask(robot, _camera(robot), target, axis=AXIS)
    direction = target - placement.translation
    axis_world = placement.rotation @ AXIS
    angle = np.arccos(direction @ axis_world / np.linalg.norm(direction))
    assert_close(np.linalg.norm(task.feature(robot, 0.0)), np.tan(angle), what="|s| = tan(angle)")
    assert_close(task.error(robot, 0.0), -task.feature(robot, 0.0))


@pytest.mark.parametrize("moving_target", [False, True])
@pytest.mark.parametrize("axis", [AXIS, np.array([1.0, -1.0, 0.0]) / np.sqrt(2.0)])
def test_rows_are_the_feature_jacobian_and_drift(robot, moving_target, axis):
    rng = np.random.default_rng(10)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    camera = _camera(robot)
    start = _target_in_front(robot.placement(camera), rng, axis)
    target = MinJerk([0.0, 1.0], [start, start + [0.3, -0.2, 0.1]]) if moving_target else start
    t0 = 0.4
    task = GazeTask(robot, camera, target, axis=axis, kp=0.0, kd=0.0)
    rows = task.compute(robot, {}, t0)

    def feature_at(qq, t=t0):
        robot.update(qq, v)
        return task.feature(robot, t)

    step = 1e-5
    columns = [
        (feature_at(along(robot, q, e, step)) - feature_at(along(robot, q, e, -step))) / (2 * step)
        for e in np.eye(robot.nv)
    ]
    assert_close(rows.E_qdd, np.array(columns).T, what="gaze Jacobian")
    h = 1e-4
    path = [feature_at(along(robot, q, v, s), t0 + s) for s in (-h, 0.0, h)]
    second = (path[0] - 2 * path[1] + path[2]) / h**2
    assert_close(-rows.lower, second, rtol=3e-4, what="gaze drift")
    first = (path[2] - path[0]) / (2 * h)
    robot.update(q, v)
    damped = GazeTask(robot, camera, target, axis=axis, kp=2.0, kd=3.0).compute(robot, {}, t0)
    assert_close(damped.lower - rows.lower, -2.0 * path[1] - 3.0 * first, what="PD on the feature")


def test_closed_loop_centres_the_target(robot):
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    robot.update(q, v)
    camera = _camera(robot)
    placement = robot.placement(camera)
    target = placement.translation + placement.rotation @ np.array([0.3, -0.2, 1.0])
    task = GazeTask(robot, camera, target, kp=25.0, kd=10.0)
    initial = np.linalg.norm(task.error(robot, 0.0))
    dt = 0.01
    for _ in range(150):
        robot.update(q, v)
        rows = task.compute(robot, {}, 0.0)
        v = v + dt * np.linalg.lstsq(rows.E_qdd, rows.lower, rcond=None)[0]
        q = pin.integrate(robot.model, q, dt * v)
    robot.update(q, v)
    assert np.linalg.norm(task.error(robot, 0.0)) < 0.02 * initial


def test_bad_inputs(robot):
    camera = _camera(robot)
    with pytest.raises(ValueError, match="axis"):
        GazeTask(robot, camera, [1.0, 0.0, 0.0], axis=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="target"):
        GazeTask(robot, camera, [1.0, 0.0])
    with pytest.raises(ValueError, match="kp"):
        GazeTask(robot, camera, [1.0, 0.0, 0.0], kp=-2.0)
    with pytest.raises(ValueError, match="camera"):
        GazeTask(robot, "camera_frame_that_does_not_exist", [1.0, 0.0, 0.0])
