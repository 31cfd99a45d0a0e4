"""The joint-space tasks on joints with nq != nv (a continuous wheel, a spherical
shoulder) beside a revolute elbow: the posture error is pin.difference, its rows drive q
to q_ref on the manifold (integrated with pin.integrate), damping is −kd v on every dof,
and the joint limits bound only the velocity of the unbounded joints."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from robot.urdf_samples import random_state, wheel_and_ball_model

from dynstack.robot import Robot
from dynstack.tasks import DampingTask, JointLimits, PostureTask
from dynstack.tasks.trajectories import Constant


@pytest.fixture
def robot():
    model = wheel_and_ball_model()
    return Robot("wheel_and_ball", model, pin.neutral(model), {"tool": "tip"}, {})


def test_posture_error_is_pin_difference_and_its_rows_are_the_pd_law(robot):
    model = robot.model
    q, v = random_state(model, 1)
    q_ref, _ = random_state(model, 2)
    robot.update(q, v)
    task = PostureTask(robot, q_ref, kp=4.0, kd=1.5)
    rows = task.compute(robot, {}, 0.0)
    error = pin.difference(model, q, q_ref)
    np.testing.assert_allclose(task.error(robot, 0.0), error, atol=1e-12)
    reached = pin.integrate(model, q, task.error(robot, 0.0))
    np.testing.assert_allclose(pin.difference(model, reached, q_ref), 0.0, atol=1e-12)
    np.testing.assert_array_equal(rows.E_qdd, np.eye(model.nv))
    np.testing.assert_allclose(rows.lower, 4.0 * error - 1.5 * v, atol=1e-12)
    np.testing.assert_array_equal(rows.lower, rows.upper)
    # the wheel's error is the angle difference wrapped to (-pi, pi]
    wheel = np.arctan2(q_ref[1], q_ref[0]) - np.arctan2(q[1], q[0])
    assert error[0] == pytest.approx((wheel + np.pi) % (2 * np.pi) - np.pi, abs=1e-12)


def test_posture_on_the_spherical_joint_alone_takes_its_quaternion(robot):
    model = robot.model
    q, v = random_state(model, 3)
    q_ref, _ = random_state(model, 4)
    robot.update(q, v)
    ball = model.joints[model.getJointId("ball")]
    quaternion = q_ref[ball.idx_q:ball.idx_q + 4]
    for reference in (quaternion, q_ref, Constant(quaternion)):
        task = PostureTask(robot, reference, kp=2.0, kd=0.0, joints=["ball"])
        rows = task.compute(robot, {}, 0.0)
        assert rows.E_qdd.shape == (3, model.nv)
        np.testing.assert_array_equal(rows.E_qdd[:, ball.idx_v:ball.idx_v + 3], np.eye(3))
        # the rotation that takes the current shoulder to the reference, in its own frame
        expected = pin.log3(pin.Quaternion(q[ball.idx_q:ball.idx_q + 4]).matrix().T
                            @ pin.Quaternion(quaternion).matrix())
        np.testing.assert_allclose(rows.lower, 2.0 * expected, atol=1e-12)
    with pytest.raises(ValueError, match=r"expected \(7,\) a configuration.*\(4,\) the selected"):
        PostureTask(robot, np.zeros(3), joints=["ball"])


def test_posture_rows_bring_the_robot_to_q_ref_on_the_manifold(robot):
    model = robot.model
    q, _ = random_state(model, 5)
    q_ref, _ = random_state(model, 6)
    v = np.zeros(model.nv)
    robot.update(q, v)
    task = PostureTask(robot, q_ref, kp=25.0, kd=10.0)
    dt = 1e-3
    for i in range(3000):
        robot.update(q, v)
        qdd = task.compute(robot, {}, i * dt).lower
        v = v + dt * qdd
        q = pin.integrate(model, q, dt * v)
    assert np.abs(pin.difference(model, q, q_ref)).max() < 1e-3


def test_damping_is_minus_kd_v_on_every_dof(robot):
    q, v = random_state(robot.model, 7)
    robot.update(q, v)
    rows = DampingTask(robot, kd=3.0).compute(robot, {}, 0.0)
    np.testing.assert_array_equal(rows.E_qdd, np.eye(robot.nv))
    np.testing.assert_allclose(rows.lower, -3.0 * v, atol=1e-15)
    np.testing.assert_allclose(DampingTask(robot, kd=3.0).error(robot, 0.0), -v)


def test_joint_limits_bound_only_the_velocity_of_unbounded_joints(robot):
    model = robot.model
    q, v = random_state(model, 8)
    elbow = model.joints[model.getJointId("elbow")]
    q[elbow.idx_q] = 1.9  # near its upper limit 2.0
    v[elbow.idx_v] = 2.0
    robot.update(q, v)
    dt = 1e-3
    task = JointLimits(robot, dt=dt)
    rows = task.compute(robot, {}, 0.0)
    np.testing.assert_array_equal(rows.E_qdd, np.eye(model.nv))
    unbounded = [0, 1, 2, 3]  # the wheel's and the shoulder's dofs
    np.testing.assert_allclose(rows.lower[unbounded], (-5.0 - v[unbounded]) / dt)
    np.testing.assert_allclose(rows.upper[unbounded], (5.0 - v[unbounded]) / dt)
    # the elbow, 0.1 rad from its limit at 2 rad/s: the prediction over h = 10 dt
    h = 10 * dt
    assert rows.upper[4] == pytest.approx(2 * (0.1 - 2.0 * h) / h**2)
    np.testing.assert_array_equal(task.error(robot, 0.0), np.zeros(model.nv))


def test_a_biped_with_continuous_knees_lowers_its_com_on_the_red_cycle(tmp_path):
    from robot.urdf_samples import FEET, biped_urdf

    from dynstack import Contact, Controller, load_robot
    from dynstack.sim import RigidContactIntegrator
    from dynstack.tasks import ComTask

    path = tmp_path / "continuous_knees.urdf"
    path.write_text(biped_urdf(knee_kind="continuous"))
    bent = [np.cos(-0.4), np.sin(-0.4)]
    robot = load_robot(path, frames=FEET, posture={"l_hip": 0.2, "l_knee": bent, "l_ankle": 0.2,
                                                   "r_hip": 0.2, "r_knee": bent, "r_ankle": 0.2})
    controller = Controller(robot, formulation="red")
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole))
    controller.push_level("limits", JointLimits(robot, dt=1e-3))
    target = robot.com + [0.02, 0.0, -0.03]
    controller.push_level("com", ComTask(robot, reference=target, kp=20.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=5.0))
    feet = {frame: robot.placement(frame).homogeneous.copy() for frame in FEET.values()}
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    simulator = RigidContactIntegrator(robot, dt=1e-3)
    for i in range(1500):
        command = controller.step(q, v, i * 1e-3)
        assert command.ok, command.status
        q, v = simulator.step(q, v, command.qdd, controller.contacts.values())
    robot.update(q, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.com, target, atol=1e-3)
    for frame, start in feet.items():
        np.testing.assert_allclose(robot.placement(frame).homogeneous, start, atol=1e-6)
    for side in ("l", "r"):  # the knees bent further, their (cos, sin) still unit
        knee = robot.model.joints[robot.model.getJointId(f"{side}_knee")]
        cos, sin = q[knee.idx_q:knee.idx_q + 2]
        assert np.hypot(cos, sin) == pytest.approx(1.0, abs=1e-12)
        assert np.arctan2(sin, cos) < -0.5
