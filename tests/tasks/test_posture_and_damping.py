"""PostureTask and DampingTask rows."""

from __future__ import annotations

import numpy as np
import pytest
from shared_references import assert_close, random_state

from dynstack.tasks import DampingTask, PostureTask
from dynstack.tasks.trajectories import MinJerk


def _velocity_index(robot, joint):
    model = robot.model
    return model.joints[model.getJointId(joint)].idx_v, model.joints[model.getJointId(joint)].idx_q


def test_posture_rows_on_a_joint_subset(robot):
    q, v = random_state(robot, np.random.default_rng(6))
    robot.update(q, v)
    joints = [robot.actuated_joint_names[i] for i in (5, 0, 9)]
    task = PostureTask(robot, robot.q_ref, kp=3.0, kd=0.5, joints=joints)
    rows = task.compute(robot, {}, 0.0)
    assert rows.E_qdd.shape == (3, robot.nv)
    for row, joint in enumerate(joints):
        idx_v, idx_q = _velocity_index(robot, joint)
        expected_row = np.zeros(robot.nv)
        expected_row[idx_v] = 1.0
        assert_close(rows.E_qdd[row], expected_row, what=f"row of {joint}")
        expected = 3.0 * (robot.q_ref[idx_q] - q[idx_q]) - 0.5 * v[idx_v]
        assert_close(rows.lower[row], expected, what=f"desired acceleration of {joint}")
        assert_close(task.error(robot, 0.0)[row], robot.q_ref[idx_q] - q[idx_q])


def test_posture_accepts_actuated_vector_and_trajectory(robot):
    q, v = random_state(robot, np.random.default_rng(7))
    robot.update(q, v)
    actuated = q[robot.nq - robot.na :]
    full = PostureTask(robot, q, kp=2.0, kd=0.0).compute(robot, {}, 0.0)
    assert_close(full.lower, np.zeros(robot.na), what="zero error at q_ref = q")
    joints = robot.actuated_joint_names[:2]
    trajectory = MinJerk([0.0, 1.0], [actuated[:2], actuated[:2] + 0.5])
    value, velocity, acceleration = trajectory.sample(0.3)
    rows = PostureTask(robot, trajectory, kp=2.0, kd=1.0, joints=joints).compute(robot, {}, 0.3)
    idx_v = [_velocity_index(robot, joint)[0] for joint in joints]
    assert_close(rows.lower, acceleration + (velocity - v[idx_v]) + 2.0 * (value - actuated[:2]))


def test_damping_is_friction_on_all_actuated_joints(robot):
    q, v = random_state(robot, np.random.default_rng(8))
    robot.update(q, v)
    rows = DampingTask(robot, kd=2.0).compute(robot, {}, 0.0)
    assert rows.E_qdd.shape == (robot.na, robot.nv)
    assert_close(rows.E_qdd[:, robot.nv - robot.na :], np.eye(robot.na))
    assert_close(rows.lower, -2.0 * v[robot.nv - robot.na :])
    with_posture = DampingTask(robot, kd=2.0, posture=robot.q_ref, kp=1.0).compute(robot, {}, 0.0)
    expected = -2.0 * v[robot.nv - robot.na :] + (robot.q_ref - q)[robot.nq - robot.na :]
    assert_close(with_posture.lower, expected)


def test_bad_inputs(robot):
    with pytest.raises(ValueError, match="q_ref"):
        PostureTask(robot, np.zeros(3))
    with pytest.raises(ValueError, match="q_ref"):
        PostureTask(robot, np.full(robot.nq, np.nan))
    name = robot.actuated_joint_names[0]
    with pytest.raises(ValueError, match=name):
        PostureTask(robot, robot.q_ref, joints=[name + "x"])
    with pytest.raises(ValueError, match="repeated"):
        PostureTask(robot, robot.q_ref, joints=[name, name])
    with pytest.raises(ValueError, match="kp"):
        PostureTask(robot, robot.q_ref, kp=-1.0)
    with pytest.raises(ValueError, match="kd"):
        DampingTask(robot, kd=-1.0)
    with pytest.raises(ValueError, match="posture"):
        DampingTask(robot, kd=1.0, kp=1.0)
