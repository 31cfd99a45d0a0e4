"""The three formulations agree with each other and with the physics (issue 4).

* RED and the explicit HQP reach the same violation at every level (the hierarchy's
  optimal violations are unique, whatever the variable);
* without inequalities, PINV, HQP and RED give the same task-space accelerations;
* every Command is physically consistent, checked against Pinocchio's own algorithms
  (centroidal momentum rate) and the contact constraints.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack import Contact, Controller
from dynstack.tasks import ComTask, DampingTask, SE3Task

from formulation_cases import FEET, offset_placement, random_state, seven_level_controller


def assert_physically_consistent(robot, controller, command, unilateral=True):
    """Dynamics, contact, unilaterality and the centroidal wrench balance of a Command."""
    A, b = robot.A, robot.b
    generalized_contact = np.zeros(robot.nv)
    for name, contact in controller.contacts.items():
        generalized_contact += contact.jacobian(robot).T @ command.forces[name].ravel()
    actuation = np.zeros(robot.nv)
    actuation[robot.nv - robot.na :] = command.tau
    residual = A @ command.qdd + b - actuation - generalized_contact
    assert np.linalg.norm(residual) <= 1e-7 * (1 + np.linalg.norm(b))
    for name, contact in controller.contacts.items():
        J6, rhs = contact.motion_rows(robot)
        assert np.allclose(J6 @ command.qdd, rhs, atol=1e-7 * (1 + np.linalg.norm(rhs)))
        if unilateral:
            normal_forces = command.forces[name] @ contact.normal
            assert normal_forces.min() >= -1e-9 * (1 + robot.mass * 9.81)
    if robot.has_free_flyer:
        # Σ contact wrench about the COM = ḣ_G − (m g, 0): Pinocchio's centroidal dynamics.
        data = robot.model.createData()
        pin.computeCentroidalMomentumTimeVariation(robot.model, data, robot.q, robot.v, command.qdd)
        com = data.com[0]
        total = np.zeros(6)
        for name, contact in controller.contacts.items():
            points = contact.point_positions(robot)
            f = command.forces[name]
            total[:3] += f.sum(axis=0)
            total[3:] += np.cross(points - com, f).sum(axis=0)
        expected = data.dhg.vector.copy()
        expected[:3] -= robot.mass * robot.model.gravity.linear
        assert np.allclose(total, expected, atol=1e-6 * (1 + robot.mass * 9.81))


def level_norms(command):
    return np.array([report.norm for report in command.levels])


@pytest.mark.parametrize("robot_name", ["talos", "romeo", "g1"])
@pytest.mark.parametrize("feet", [FEET, FEET[:1]], ids=["two_feet", "one_foot"])
def test_red_and_explicit_hqp_reach_the_same_violations(robots, robot_name, feet):
    robot = robots(robot_name)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        q, v = random_state(robot, rng)
        commands = {}
        for formulation in ("red", "hqp"):
            controller = seven_level_controller(
                robot, q, v, np.random.default_rng(100 + seed), feet=feet, formulation=formulation
            )
            commands[formulation] = controller.step(q, v, 0.0)
            assert commands[formulation].ok, commands[formulation].status
            assert_physically_consistent(robot, controller, commands[formulation])
        red, hqp = level_norms(commands["red"]), level_norms(commands["hqp"])
        assert np.all(np.abs(red - hqp) <= 1e-6 * np.abs(hqp) + 1e-9), (red, hqp)
        # The stack is not trivially met: some lower level must be in conflict.
        assert red.max() > 1e-6


def balancing_com_task(robot, foot_frame, kp=5.0):
    """A COM task whose acceleration puts the ZMP under the centre of ``foot_frame``.

    With no vertical COM acceleration, ZMP = c − (c_z / g) c̈: asking
    c̈_xy = (g / c_z)(c − p_foot)_xy keeps the one-foot stance physically possible.
    """
    task = ComTask(robot, reference=robot.com, kp=kp, mask=(True, True, False))
    kd = task.kd[0]
    foot = robot.placement(foot_frame).translation
    wanted = 9.81 / robot.com[2] * (robot.com[:2] - foot[:2])
    reference = robot.com.copy()
    reference[:2] += (wanted + kd * robot.com_velocity[:2]) / kp
    task.reference = reference
    return task


def equality_stack(robot, controller, rng, feet):
    """COM, hands and damping: equality rows only, references that keep the forces positive."""
    frames = robot.frames
    if len(feet) == 1:
        com = balancing_com_task(robot, robot.surfaces[feet[0]].frame)
    else:
        com = ComTask(robot, reference=robot.com, kp=5.0, mask=(True, True, False))
    controller.push_level("com", com)
    for side in ("right_hand", "left_hand"):
        reference = offset_placement(robot.placement(frames[side]), rng, distance=0.02, angle=0.05)
        controller.push_level(side, SE3Task(robot, frames[side], reference=reference, kp=10.0, name=side))
    controller.push_level("damping", DampingTask(robot, kd=2.0))
    for surface in feet:
        controller.add_contact(Contact.from_surface(robot, surface))


@pytest.mark.parametrize("feet", [FEET, FEET[:1]], ids=["two_feet", "one_foot"])
def test_pinv_hqp_red_agree_without_inequalities(robots, feet):
    robot = robots("talos")
    rng = np.random.default_rng(7)
    q, v = random_state(robot, rng, joint_noise=0.02, velocity_noise=0.02)
    robot.update(q, v)
    commands = {}
    for formulation in ("pinv", "hqp", "red"):
        controller = Controller(robot, formulation=formulation)
        equality_stack(robot, controller, np.random.default_rng(11), feet)
        commands[formulation] = controller.step(q, v, 0.0)
        # the force inequality is not active: PINV does not know it, the others meet it
        assert_physically_consistent(robot, controller, commands[formulation])
    reference = commands["red"]
    for name in ("pinv", "hqp"):
        other = commands[name]
        assert np.allclose(level_norms(other), level_norms(reference), rtol=1e-6, atol=1e-9)
        # same q̈ on the task space: every level's rows see the same accelerations
        assert np.allclose(other.qdd, reference.qdd, atol=1e-6 * (1 + np.abs(reference.qdd).max()))


def test_pinv_refuses_inequalities_unless_asked_to_drop_them(robots):
    robot = robots("talos")
    rng = np.random.default_rng(3)
    q, v = random_state(robot, rng)
    controller = seven_level_controller(robot, q, v, rng, formulation="pinv")
    with pytest.raises(ValueError, match="inequalit"):
        controller.step(q, v, 0.0)
    controller = seven_level_controller(robot, q, v, rng, formulation="pinv", drop_inequalities=True)
    command = controller.step(q, v, 0.0)
    assert any("joint_limits" in item for item in command.skipped)
    assert_physically_consistent(robot, controller, command, unilateral=False)


def test_contact_switching_keeps_the_command_consistent(robots):
    """Remove a foot, add a hand contact, mid-run: every command stays consistent."""
    robot = robots("talos")
    rng = np.random.default_rng(5)
    q, v = random_state(robot, rng, joint_noise=0.02, velocity_noise=0.05)
    for formulation in ("red", "hqp"):
        controller = seven_level_controller(robot, q, v, np.random.default_rng(9), formulation=formulation)
        assert_physically_consistent(robot, controller, controller.step(q, v, 0.0))
        controller.remove_contact("right_sole")
        command = controller.step(q, v, 0.001)
        assert set(command.forces) == {"left_sole"}
        assert_physically_consistent(robot, controller, command)
        controller.add_contact(Contact.from_surface(robot, "left_hand"))
        command = controller.step(q, v, 0.002)
        assert set(command.forces) == {"left_sole", "left_hand"}
        assert_physically_consistent(robot, controller, command)
