"""The numba kernels of the task rows against Pinocchio and the plain numpy formulas.

``numpy_*`` below are the numpy evaluations the tasks used before their arithmetic moved
into ``dynstack.tasks._kernels``; the kernels must give the same rows (bitwise for the
element-wise formulas, to 1e-12 relative where small matrix products or log3/exp3 enter).
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pinocchio as pin
import pytest
from shared_references import random_state

from dynstack.tasks import (
    ComTask,
    DampingTask,
    GazeTask,
    JointLimits,
    MomentumTask,
    PostureTask,
    SE3Task,
)
from dynstack.tasks._kernels import exp3, log3
from dynstack.tasks.trajectories import Constant, MinJerk, MinJerkSE3

TIMES = [0.0, 0.4, 1.0, 1.7]


def _axis(rng):
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis)


def _close(actual, expected, rtol=1e-12):
    """|actual − expected| <= rtol (1 + max |expected|) entrywise."""
    expected = np.asarray(expected, dtype=float)
    scale = 1.0 + (np.abs(expected).max() if expected.size else 0.0)
    np.testing.assert_allclose(actual, expected, rtol=0.0, atol=rtol * scale)


# ---------------------------------------------------------------- log3 / exp3
@pytest.mark.parametrize(
    ("label", "low", "high", "tolerance_to_pinocchio"),
    [
        ("near identity", 1e-12, 1e-3, 1e-15),
        ("general", 1e-3, np.pi - 0.1, 1e-12),
        ("near a half turn", np.pi - 0.1, np.pi - 1e-8, 1e-10),
    ],
)
def test_log3_is_the_exact_inverse_of_exp3_and_matches_pinocchio(label, low, high,
                                                                  tolerance_to_pinocchio):
    rng = np.random.default_rng(0)
    angles = np.concatenate((np.geomspace(low, high, 300), rng.uniform(low, high, 300)))
    for angle in angles:
        omega = angle * _axis(rng)
        rotation = pin.exp3(omega)
        logarithm = log3(rotation)
        np.testing.assert_allclose(logarithm, omega, rtol=0, atol=1e-13, err_msg=label)
        np.testing.assert_allclose(logarithm, pin.log3(rotation), rtol=0,
                                   atol=tolerance_to_pinocchio, err_msg=label)


def test_log3_at_the_identity_and_at_a_half_turn():
    np.testing.assert_array_equal(log3(np.eye(3)), np.zeros(3))
    rng = np.random.default_rng(1)
    for _ in range(50):
        axis = _axis(rng)
        rotation = pin.exp3(np.pi * axis)
        logarithm = log3(rotation)
        # ±π n are both logarithms of a half turn.
        assert abs(np.linalg.norm(logarithm) - np.pi) < 1e-13
        np.testing.assert_allclose(np.abs(logarithm @ axis), np.pi, atol=1e-13)
        np.testing.assert_allclose(pin.exp3(logarithm), rotation, atol=1e-14)


def test_exp3_matches_pinocchio():
    rng = np.random.default_rng(2)
    np.testing.assert_array_equal(exp3(np.zeros(3)), np.eye(3))
    for angle in np.concatenate((np.geomspace(1e-12, 1e-3, 50), rng.uniform(0, np.pi, 200))):
        omega = angle * _axis(rng)
        np.testing.assert_allclose(exp3(omega), pin.exp3(omega), rtol=0, atol=1e-15)


# ---------------------------------------------------------------- trajectories
def _sample_times():
    return np.concatenate(([-0.5, 0.0, 0.4, 1.0, 1.7, 3.0], np.linspace(0.01, 1.69, 41)))


def _numpy_locate(times, t):
    times = np.asarray(times, dtype=float)
    if t <= times[0]:
        return 0, 0.0, 0.0, 0.0
    if t >= times[-1]:
        return len(times) - 2, 1.0, 0.0, 0.0
    segment = int(np.searchsorted(times, t, side="right")) - 1
    duration = np.diff(times)[segment]
    tau = (t - times[segment]) / duration
    tau2 = tau * tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2)
    return segment, s, ds / duration, dds / (duration * duration)


@pytest.mark.parametrize("shape", [(4, 3), (4,)])
def test_min_jerk_samples_are_the_numpy_formula_bitwise(shape):
    keyframes = np.random.default_rng(3).normal(size=shape)
    trajectory = MinJerk(TIMES, keyframes)
    deltas = np.diff(keyframes, axis=0)
    for t in _sample_times():
        segment, s, ds, dds = _numpy_locate(TIMES, t)
        expected = (keyframes[segment] + s * deltas[segment], ds * deltas[segment],
                    dds * deltas[segment])
        for value, reference in zip(trajectory.sample(t), expected, strict=True):
            assert np.shape(value) == np.shape(reference)
            np.testing.assert_array_equal(value, reference)


def test_min_jerk_se3_samples_are_the_pinocchio_formula():
    rng = np.random.default_rng(4)
    placements = [pin.SE3(pin.exp3(rng.uniform(-1.5, 1.5, 3)), rng.normal(size=3))
                  for _ in TIMES]
    trajectory = MinJerkSE3(TIMES, placements)
    rotation_deltas = [pin.log3(b.rotation @ a.rotation.T)
                       for a, b in pairwise(placements)]
    for t in _sample_times():
        segment, s, ds, dds = _numpy_locate(TIMES, t)
        delta_p = placements[segment + 1].translation - placements[segment].translation
        delta_r = rotation_deltas[segment]
        rotation = pin.exp3(s * delta_r) @ placements[segment].rotation
        position = placements[segment].translation + s * delta_p
        placement, velocity, acceleration = trajectory.sample(t)
        assert isinstance(placement, pin.SE3)
        np.testing.assert_allclose(placement.rotation, rotation, rtol=0, atol=1e-14)
        np.testing.assert_array_equal(placement.translation, position)
        np.testing.assert_array_equal(velocity, np.concatenate((ds * delta_p, ds * delta_r)))
        np.testing.assert_array_equal(acceleration,
                                      np.concatenate((dds * delta_p, dds * delta_r)))
        homogeneous, motion = trajectory.sample_homogeneous(t)
        np.testing.assert_array_equal(homogeneous, placement.homogeneous)
        np.testing.assert_array_equal(motion, [velocity, acceleration])


def test_constant_placement_samples_as_arrays():
    placement = pin.SE3.Random()
    homogeneous, motion = Constant(placement).sample_homogeneous(1.0)
    np.testing.assert_array_equal(homogeneous, placement.homogeneous)
    np.testing.assert_array_equal(motion, np.zeros((2, 6)))
    with pytest.raises(TypeError, match="pin.SE3"):
        Constant([1.0, 2.0]).sample_homogeneous(0.0)


# ---------------------------------------------------------------- task rows
def placement_error(reference, placement):
    """(p_ref − p, log3(R_ref Rᵀ)) by Pinocchio's log3: the reference of the kernels."""
    return np.concatenate((reference.translation - placement.translation,
                           pin.log3(reference.rotation @ placement.rotation.T)))


def numpy_se3_rows(task, robot, t):
    placement_ref, velocity_ref, acceleration_ref = task.reference.sample(t)
    rows = np.flatnonzero(task.mask)
    error = placement_error(placement_ref, robot.placement(task.frame))
    desired = (acceleration_ref + task.kd * (velocity_ref - robot.velocity(task.frame))
               + task.kp * error - robot.drift(task.frame))[rows]
    return robot.jacobian(task.frame)[rows], desired


class _SampleOnly:
    """A user trajectory with ``sample`` only (no ``sample_homogeneous``)."""

    def __init__(self, trajectory):
        self.trajectory = trajectory

    def sample(self, t):
        return self.trajectory.sample(t)


@pytest.mark.parametrize("mask", [None, (1, 1, 1, 0, 0, 0), (0, 1, 1, 1, 1, 1), (1, 0, 1, 0, 0, 1)])
def test_se3_rows_match_numpy(robot, mask):
    rng = np.random.default_rng(5)
    frame = robot.frames["left_hand"]
    start = robot.placement(frame)
    goal = pin.SE3(start.rotation @ pin.exp3(rng.uniform(-1, 1, 3)),
                   start.translation + rng.uniform(-0.2, 0.2, 3))
    path = MinJerkSE3([0.0, 1.0], [start, goal])
    kp, kd = rng.uniform(1, 100, 6), rng.uniform(0, 20, 6)
    for reference in (goal, path, _SampleOnly(path)):
        task = SE3Task(robot, frame, reference=reference, kp=kp, kd=kd, mask=mask)
        for t in (0.0, 0.3, 0.77, 2.0):
            robot.update(*random_state(robot, rng))
            rows = task.compute(robot, {}, t)
            E_qdd, desired = numpy_se3_rows(task, robot, t)
            np.testing.assert_array_equal(rows.E_qdd, E_qdd)
            _close(rows.lower, desired)
            np.testing.assert_array_equal(rows.upper, rows.lower)
            _close(task.error(robot, t),
                   placement_error(task.reference.sample(t)[0], robot.placement(frame))[
                       np.flatnonzero(task.mask)])


def numpy_joint_limit_bounds(task, q, v):
    h = task.horizon
    to_upper = task.upper_position - q
    to_lower = task.lower_position - q
    position_upper = 2.0 * (to_upper - v * h) / (h * h)
    position_lower = 2.0 * (to_lower - v * h) / (h * h)
    braking_up = (to_upper > 0) & (v * h > 2.0 * to_upper)
    braking_down = (to_lower < 0) & (v * h < 2.0 * to_lower)
    with np.errstate(divide="ignore", invalid="ignore"):
        braking = -v * v * 0.5
        stop = -v / task.dt  # at most the deceleration that stops the joint in one step
        position_upper = np.where(braking_up, np.maximum(braking / to_upper, stop),
                                  position_upper)
        position_lower = np.where(braking_down, np.minimum(braking / to_lower, stop),
                                  position_lower)
    position_lower = np.where(braking_up, np.minimum(position_lower, position_upper),
                              position_lower)
    position_upper = np.where(braking_down, np.maximum(position_upper, position_lower),
                              position_upper)
    velocity_lower = (-task.velocity_limit - v) / task.dt
    velocity_upper = (task.velocity_limit - v) / task.dt
    lower = np.minimum(np.maximum(position_lower, velocity_lower), velocity_upper)
    upper = np.minimum(np.maximum(position_upper, velocity_lower), velocity_upper)
    return lower, upper


def test_joint_limit_bounds_match_numpy_bitwise(robot):
    rng = np.random.default_rng(6)
    task = JointLimits(robot, dt=0.002)
    n = len(task.joints)
    braking = 0
    for _ in range(40):
        # States inside, at and beyond the limits, slow and fast (braking and not).
        span = task.upper_position - task.lower_position
        q = task.lower_position + span * rng.uniform(-0.1, 1.1, n)
        v = rng.normal(scale=rng.choice([0.1, 3.0, 20.0]), size=n)
        lower, upper = task.bounds(q, v)
        expected_lower, expected_upper = numpy_joint_limit_bounds(task, q, v)
        np.testing.assert_array_equal(lower, expected_lower)
        np.testing.assert_array_equal(upper, expected_upper)
        braking += int(((task.upper_position - q > 0)
                        & (v * task.horizon > 2 * (task.upper_position - q))).sum())
    assert braking > 0  # the braking branch was exercised
    robot.update(*random_state(robot, rng))
    rows = task.compute(robot, {}, 0.0)
    model_joints = [robot.model.joints[robot.model.getJointId(j)] for j in task.joints]
    q = robot.q[[joint.idx_q for joint in model_joints]]
    v = robot.v[[joint.idx_v for joint in model_joints]]
    np.testing.assert_array_equal(rows.lower, numpy_joint_limit_bounds(task, q, v)[0])
    np.testing.assert_array_equal(rows.upper, numpy_joint_limit_bounds(task, q, v)[1])


def test_joint_limits_of_a_joint_subset_read_the_right_joints(robot):
    joints = list(robot.actuated_joint_names[3:9:2])
    task = JointLimits(robot, dt=0.002, joints=joints)
    robot.update(*random_state(robot, np.random.default_rng(7)))
    model_joints = [robot.model.joints[robot.model.getJointId(j)] for j in joints]
    q = robot.q[[joint.idx_q for joint in model_joints]]
    v = robot.v[[joint.idx_v for joint in model_joints]]
    rows = task.compute(robot, {}, 0.0)
    np.testing.assert_array_equal(rows.lower, numpy_joint_limit_bounds(task, q, v)[0])


def numpy_posture_desired(task, robot, t):
    position_ref, velocity_ref, acceleration_ref = task.q_ref.sample(t)
    joints = [robot.model.joints[robot.model.getJointId(j)] for j in task.joints]
    q = robot.q[[joint.idx_q for joint in joints]]
    v = robot.v[[joint.idx_v for joint in joints]]
    return acceleration_ref + task.kd * (velocity_ref - v) + task.kp * (position_ref - q)


def test_posture_and_damping_rows_match_numpy_bitwise(robot):
    rng = np.random.default_rng(8)
    subset = list(robot.actuated_joint_names[2:7])
    path = MinJerk([0.0, 1.0], [robot.q_ref[[robot.model.joints[robot.model.getJointId(j)].idx_q
                                             for j in subset]], rng.normal(size=len(subset))])
    tasks = [
        PostureTask(robot, robot.q_ref, kp=rng.uniform(1, 10, robot.na), kd=3.0),
        PostureTask(robot, path, kp=4.0, joints=subset),
        PostureTask(robot, _SampleOnly(path), kp=4.0, joints=subset),
        PostureTask(robot, robot.q_ref, kp=2.0, joints=list(reversed(subset))),
        DampingTask(robot, kd=10.0),
    ]
    for t in (0.0, 0.35, 2.0):
        robot.update(*random_state(robot, rng))
        for task in tasks:
            rows = task.compute(robot, {}, t)
            np.testing.assert_array_equal(rows.lower, numpy_posture_desired(task, robot, t))
            np.testing.assert_array_equal(rows.upper, rows.lower)


def test_posture_of_one_joint_with_a_scalar_trajectory(robot):
    joint = robot.actuated_joint_names[4]
    task = PostureTask(robot, MinJerk([0.0, 1.0], [0.1, 0.4]), kp=5.0, joints=[joint])
    robot.update(*random_state(robot, np.random.default_rng(9)))
    rows = task.compute(robot, {}, 0.5)
    np.testing.assert_array_equal(rows.lower, numpy_posture_desired(task, robot, 0.5))


def numpy_com_rows(task, robot, t):
    com_ref, velocity_ref, acceleration_ref = task.reference.sample(t)
    desired = task.rows @ (acceleration_ref + task.kd * (velocity_ref - robot.com_velocity)
                           + task.kp * (com_ref - robot.com) - robot.com_drift)
    return task.rows @ robot.J_com, desired


def test_com_rows_match_numpy(robot):
    rng = np.random.default_rng(10)
    com = robot.com.copy()
    path = MinJerk([0.0, 1.0], [com, com + rng.uniform(-0.05, 0.05, 3)])
    tasks = [
        ComTask(robot, kp=10.0),
        ComTask(robot, reference=path, kp=[5.0, 6.0, 7.0], mask=(1, 1, 0)),
        ComTask(robot, reference=_SampleOnly(path), kp=5.0, mask=(1, 0, 1)),
        ComTask.on_segment(robot, [0.0, 0.1, 0.0], [0.05, -0.1, 0.0], kp=10.0),
        ComTask(robot, reference=path, rows=rng.normal(size=(2, 3))),
    ]
    for t in (0.0, 0.6, 3.0):
        robot.update(*random_state(robot, rng))
        for task in tasks:
            rows = task.compute(robot, {}, t)
            E_qdd, desired = numpy_com_rows(task, robot, t)
            _close(rows.E_qdd, E_qdd)
            _close(rows.lower, desired)
            if task.rows.shape[0] < 3 and np.isin(task.rows, (0.0, 1.0)).all():
                np.testing.assert_array_equal(rows.E_qdd, E_qdd)  # a mask: exact selection
                np.testing.assert_array_equal(rows.lower, desired)


def _skew(r):
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def numpy_gaze_rows(task, robot, t):
    target, target_velocity, target_acceleration = task.target.sample(t)
    placement = robot.placement(task.frame)
    velocity, drift = robot.velocity(task.frame), robot.drift(task.frame)
    linear, angular = velocity[:3], velocity[3:]
    to_camera = task._basis @ placement.rotation.T
    offset = target - placement.translation
    offset_rate = target_velocity - linear
    offset_skew = _skew(offset)
    y = offset_rate + offset_skew @ angular
    camera = to_camera @ offset
    camera_rate = to_camera @ y
    angular_skew = _skew(angular)
    y_drift = (target_acceleration - drift[:3] + offset_skew @ drift[3:]
               - angular_skew @ offset_rate)
    camera_drift = to_camera @ (y_drift - angular_skew @ y)
    z = camera[2]
    feature = camera[:2] / z
    image = np.array([[1.0, 0.0, -feature[0]], [0.0, 1.0, -feature[1]]]) / z
    feature_rate = image @ camera_rate
    feature_drift = image @ camera_drift - 2.0 * (camera_rate[2] / z) * feature_rate
    jacobian = robot.jacobian(task.frame)
    to_image = image @ to_camera
    E_qdd = (to_image @ offset_skew) @ jacobian[3:] - to_image @ jacobian[:3]
    return E_qdd, -task.kp * feature - task.kd * feature_rate - feature_drift


def test_gaze_rows_match_numpy(robot):
    rng = np.random.default_rng(11)
    frame = robot.frames["head"]
    targets = MinJerk([0.0, 1.0], [[2.0, 0.3, 1.2], [1.5, -0.5, 0.8]])
    tasks = [GazeTask(robot, frame, [2.0, 0.1, 1.0], kp=[10.0, 20.0]),
             GazeTask(robot, frame, targets, axis=(1.0, 0.2, 0.1), kp=5.0)]
    for t in (0.0, 0.4, 2.0):
        robot.update(*random_state(robot, rng))
        for task in tasks:
            rows = task.compute(robot, {}, t)
            E_qdd, desired = numpy_gaze_rows(task, robot, t)
            _close(rows.E_qdd, E_qdd)
            _close(rows.lower, desired)


def numpy_momentum_rows(task, robot, t, mask):
    momentum_ref, rate_ref, _ = task.reference.sample(t)
    base = robot.placement(task.base_frame)
    transform = np.zeros((6, 6))
    transform[:3, :3] = base.rotation
    transform[3:, 3:] = base.rotation
    transform[3:, :3] = -_skew(robot.com - base.translation) @ base.rotation
    centroidal = transform @ robot.A[:6]
    drift = transform @ robot.b[:6] + task._gravity_wrench
    rows = np.flatnonzero(mask)
    desired = (rate_ref + task.kd * (momentum_ref - centroidal @ robot.v) - drift)[rows]
    return centroidal[rows], desired


def test_momentum_rows_match_numpy(robot):
    rng = np.random.default_rng(12)
    path = MinJerk([0.0, 1.0], [np.zeros(6), rng.normal(size=6)])
    masks = [np.ones(6), (0, 0, 0, 1, 1, 1), (1, 0, 1, 0, 1, 0)]
    tasks = [MomentumTask(robot, kd=rng.uniform(0, 5, 6)),
             MomentumTask(robot, reference=path, kd=2.0, mask=masks[1]),
             MomentumTask(robot, reference=path, kd=2.0, mask=masks[2])]
    for t in (0.0, 0.5, 2.0):
        robot.update(*random_state(robot, rng))
        for task, mask in zip(tasks, masks, strict=True):
            rows = task.compute(robot, {}, t)
            E_qdd, desired = numpy_momentum_rows(task, robot, t, mask)
            _close(rows.E_qdd, E_qdd)
            _close(rows.lower, desired)


def test_gains_assigned_between_cycles_are_validated_and_used(robot):
    robot.update(*random_state(robot, np.random.default_rng(13)))
    frame = robot.frames["left_hand"]
    goal = pin.SE3(robot.placement(frame).rotation, robot.placement(frame).translation + 0.1)
    tasks = [SE3Task(robot, frame, reference=goal), ComTask(robot, reference=robot.com + 0.1),
             PostureTask(robot, robot.q_ref), MomentumTask(robot),
             GazeTask(robot, robot.frames["head"], [2.0, 0.0, 1.0])]
    for task in tasks:
        task.kd = 0.0
        if hasattr(task, "kp"):
            task.kp = 3.0
            assert task.kp.shape == task.kd.shape and (task.kp == 3.0).all()
            with pytest.raises(ValueError, match="kp must be non-negative"):
                task.kp = -1.0
        before = task.compute(robot, {}, 0.0).lower.copy()
        task.kd = 7.0  # a scalar, broadcast by the setter
        assert (task.kd == 7.0).all()
        after = task.compute(robot, {}, 0.0).lower
        assert not np.array_equal(before, after)
