"""RelativeSE3Task rows against finite differences of Pinocchio placements."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from shared_references import assert_close, random_state
from task_references import along, first_derivative, jacobian_fd, second_derivative

from dynstack.tasks import RelativeSE3Task


def relative_placement(reference, q, frame, relative_to) -> pin.SE3:
    """B in A by Pinocchio: oMa⁻¹ oMb."""
    return reference.placement(q, relative_to).actInv(reference.placement(q, frame))


def relative_rotation_difference(a, b):
    """log3(a bᵀ) of two relative rotations: the A-axes rotation vector from b to a."""
    return pin.log3(a @ b.T)


@pytest.mark.parametrize("frame_role, relative_role",
                         [("right_hand", "left_hand"), ("left_hand", "chest")])
def test_rows_are_the_relative_jacobian_and_drift(robot, reference, frame_role, relative_role):
    rng = np.random.default_rng(21)
    q, v = random_state(robot, rng)
    frame, relative_to = robot.frames[frame_role], robot.frames[relative_role]
    robot.update(q, v)
    task = RelativeSE3Task(robot, frame, relative_to, kp=0.0, kd=0.0)
    rows = task.compute(robot, {}, 0.0)

    def feature(qq):
        return relative_placement(reference, qq, frame, relative_to)

    linear = jacobian_fd(robot, q, lambda qq: feature(qq).translation)
    angular = jacobian_fd(robot, q, lambda qq: feature(qq).rotation, relative_rotation_difference)
    assert_close(rows.E_qdd, np.vstack((linear, angular)), what="J_AB")

    def angular_velocity(s):
        """ω_AB along the path, by a central difference of R_AB in s."""
        qs = along(robot, q, v, s)
        return first_derivative(lambda h: feature(along(robot, qs, v, h)).rotation,
                                difference=relative_rotation_difference)

    linear_drift = second_derivative(lambda s: feature(along(robot, q, v, s)).translation)
    angular_drift = first_derivative(angular_velocity, step=1e-4)
    assert_close(-rows.lower, np.concatenate((linear_drift, angular_drift)), what="drift_AB",
                 rtol=1e-4)

    placement, velocity, _, jacobian = task.relative_motion(robot)
    assert_close(placement, feature(q).homogeneous, what="H_AB")
    assert_close(velocity, jacobian @ v, what="v_AB = J_AB v")


def test_gains_mask_and_error(robot, reference):
    rng = np.random.default_rng(22)
    q, v = random_state(robot, rng)
    frame, relative_to = robot.frames["right_hand"], robot.frames["left_hand"]
    robot.update(q, v)
    current = relative_placement(reference, q, frame, relative_to)
    target = pin.SE3(pin.exp3(np.array([0.1, 0.2, -0.1])) @ current.rotation,
                     current.translation + [0.02, -0.05, 0.03])
    mask = (1, 1, 0, 1, 1, 1)
    kp, kd = np.arange(1.0, 7.0) * 5.0, np.arange(1.0, 7.0)
    task = RelativeSE3Task(robot, frame, relative_to, target, kp=kp, kd=kd, mask=mask)
    free = RelativeSE3Task(robot, frame, relative_to, target, kp=0.0, kd=0.0, mask=mask)
    rows, free_rows = task.compute(robot, {}, 0.0), free.compute(robot, {}, 0.0)
    error = np.concatenate((target.translation - current.translation,
                            pin.log3(target.rotation @ current.rotation.T)))
    velocity = task.relative_motion(robot)[1]
    selected = np.array(mask, bool)
    assert rows.n_rows == 5
    assert_close(rows.E_qdd, free_rows.E_qdd, what="E independent of the gains")
    assert_close(rows.lower - free_rows.lower, (kp * error - kd * velocity)[selected],
                 what="PD terms")
    assert_close(task.error(robot, 0.0), error[selected], what="error")


def test_closed_loop_reaches_the_relative_placement_while_both_frames_move(robot):
    """Least squares on a kinematic double integrator: the relative task, and under it a
    task that moves A, both met."""
    from dynstack.tasks import SE3Task

    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    robot.update(q, v)
    frame, relative_to = robot.frames["right_hand"], robot.frames["left_hand"]
    task = RelativeSE3Task(robot, frame, relative_to, kp=25.0, kd=10.0)
    target = task.relative_placement(robot)
    target.translation = target.translation + [0.04, 0.06, -0.03]
    task.reference = target
    left = robot.placement(relative_to)
    left.translation = left.translation + [0.05, 0.0, 0.05]
    mover = SE3Task(robot, relative_to, left, kp=25.0, kd=10.0, mask=(1, 1, 1, 0, 0, 0))
    initial = np.linalg.norm(task.error(robot, 0.0))
    dt = 0.01
    for _ in range(200):
        robot.update(q, v)
        primary = task.compute(robot, {}, 0.0)
        secondary = mover.compute(robot, {}, 0.0)
        qdd = np.linalg.lstsq(primary.E_qdd, primary.lower, rcond=None)[0]
        null = np.eye(robot.nv) - np.linalg.pinv(primary.E_qdd) @ primary.E_qdd
        qdd += np.linalg.lstsq(secondary.E_qdd @ null,
                               secondary.lower - secondary.E_qdd @ qdd, rcond=None)[0]
        v = v + dt * qdd
        q = pin.integrate(robot.model, q, dt * v)
    robot.update(q, v)
    assert np.linalg.norm(task.error(robot, 0.0)) < 0.02 * initial
    assert np.linalg.norm(mover.error(robot, 0.0)) < 5e-3


def test_bad_inputs(robot):
    frame = robot.frames["left_hand"]
    with pytest.raises(ValueError, match="both"):
        RelativeSE3Task(robot, frame, frame)
    with pytest.raises(ValueError, match="mask"):
        RelativeSE3Task(robot, frame, robot.frames["chest"], mask=(1, 1))
    with pytest.raises(ValueError, match="reference"):
        RelativeSE3Task(robot, frame, robot.frames["chest"], reference=np.eye(4))
    with pytest.raises(ValueError, match="unknown frame"):
        RelativeSE3Task(robot, frame, "no_such_frame")


class _SampleOnly:
    """A user trajectory with ``sample`` only: its rows come from the Python sampler."""

    def __init__(self, trajectory):
        self.trajectory = trajectory

    def sample(self, t):
        return self.trajectory.sample(t)


def test_minimum_jerk_reference_sampled_in_the_kernel_as_by_its_sample(robot):
    from dynstack.tasks.trajectories import MinJerkSE3

    rng = np.random.default_rng(23)
    robot.update(*random_state(robot, rng))
    frame, relative_to = robot.frames["right_hand"], robot.frames["chest"]
    start = RelativeSE3Task(robot, frame, relative_to).relative_placement(robot)
    goal = pin.SE3(pin.exp3(np.array([0.3, -0.1, 0.2])) @ start.rotation,
                   start.translation + [0.1, 0.0, -0.05])
    path = MinJerkSE3([0.0, 1.0], [start, goal])
    in_kernel = RelativeSE3Task(robot, frame, relative_to, path, kp=9.0, kd=4.0)
    by_sample = RelativeSE3Task(robot, frame, relative_to, _SampleOnly(path), kp=9.0, kd=4.0)
    for t in (0.0, 0.4, 1.3):
        a, b = in_kernel.compute(robot, {}, t), by_sample.compute(robot, {}, t)
        np.testing.assert_array_equal(a.E_qdd, b.E_qdd)
        assert_close(a.lower, b.lower, rtol=1e-12, atol=1e-12, what=f"rows at t = {t}")
