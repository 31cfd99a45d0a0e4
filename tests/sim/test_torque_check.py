"""The torque-driven check: Pinocchio's rigid-contact dynamics under the commanded τ gives
back the commanded q̈ (and the contact wrenches), and a perturbed τ does not."""

import numpy as np
import pytest

from dynstack.scenarios import make
from dynstack.sim import ConstrainedDynamics, run_with_torque_check, torque_check

RELATIVE_TOLERANCE = 1e-6


@pytest.fixture(scope="module")
def waist_run():
    scenario = make("waist", duration=0.05)
    return scenario, run_with_torque_check(scenario)


def test_torque_check_is_zero_on_a_short_waist_run(waist_run):
    scenario, log = waist_run
    assert len(log) == 50
    check = log["torque_check"]
    assert check.shape == (50,) and np.isfinite(check).all()
    scale = np.maximum(1.0, np.linalg.norm(log["qdd"], axis=1))
    assert np.all(check <= RELATIVE_TOLERANCE * scale), check.max()
    assert "record" not in vars(scenario)  # the run leaves the scenario as it found it


def test_perturbed_torque_is_detected(waist_run):
    scenario, log = waist_run
    robot, contacts = scenario.robot, list(scenario.controller.contacts.values())
    i = 30
    q, v, tau, qdd = log["q"][i], log["v"][i], log["tau"][i], log["qdd"][i]
    tolerance = RELATIVE_TOLERANCE * max(1.0, np.linalg.norm(qdd))
    assert torque_check(robot, q, v, tau, contacts, qdd) <= tolerance
    perturbed = tau.copy()
    perturbed[robot.na // 2] += 1.0  # one N·m on one joint
    assert torque_check(robot, q, v, perturbed, contacts, qdd) > 1e-2
    assert torque_check(robot, q, v, tau, contacts[:1], qdd) > 1e-2  # a foot let go


def test_wrenches_match_the_command():
    scenario = make("waist", duration=0.01)
    robot, controller = scenario.robot, scenario.controller
    q, v = scenario.q0.copy(), scenario.v0.copy()
    for i in range(5):
        command = controller.step(q, v, i * scenario.dt)
        q, v = scenario.integrator.step(q, v, command.qdd, controller.contacts.values())
    command = controller.step(q, v, 5 * scenario.dt)
    dynamics = ConstrainedDynamics(robot)
    qdd, wrenches = dynamics.accelerations(q, v, command.tau, controller.contacts.values())
    np.testing.assert_allclose(qdd, command.qdd, atol=1e-8)
    assert set(wrenches) == set(command.wrenches)
    for name, wrench in wrenches.items():
        np.testing.assert_allclose(wrench, command.wrenches[name], atol=1e-6 * robot.mass * 9.81)


def test_free_fall_without_contacts():
    scenario = make("waist", duration=0.01)
    robot = scenario.robot
    dynamics = ConstrainedDynamics(robot)
    qdd, wrenches = dynamics.accelerations(scenario.q0, scenario.v0, np.zeros(robot.na), [])
    assert wrenches == {}
    np.testing.assert_allclose(qdd[:3], robot.gravity, atol=1e-9)  # the base falls with g


def test_shapes_are_checked():
    scenario = make("waist", duration=0.01)
    robot = scenario.robot
    with pytest.raises(ValueError, match="tau has shape"):
        ConstrainedDynamics(robot).accelerations(scenario.q0, scenario.v0, np.zeros(robot.nv), [])
