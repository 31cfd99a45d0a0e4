"""The one control cycle: a user's task, written either way, runs on it and gives the
commands of the built-in task it reproduces; a wrong task is named; time is never 0 by
default."""

from __future__ import annotations

import numpy as np
import pytest

from dynstack import Contact, Controller, load_robot
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import ComTask, JointLimits, PostureTask, SE3Task, Task, TaskRows


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


class SubclassPosture(PostureTask):
    """The first extension a user writes: ``compute`` overridden, calling ``super()``."""

    calls = 0

    def compute(self, robot, contacts, t):
        SubclassPosture.calls += 1
        return super().compute(robot, contacts, t)


class ScratchPosture(Task):
    """PostureTask(kp, kd) on every actuated joint, from scratch on the public API."""

    def __init__(self, robot, kp, kd):
        super().__init__(robot, "scratch_posture")
        self.kp, self.kd = kp, kd
        self.E = np.zeros((robot.na, robot.nv))
        self.E[:, robot.nv - robot.na:] = np.eye(robot.na)

    def compute(self, robot, contacts, t):
        desired = (self.kp * (robot.q_ref[7:] - robot.q[7:])
                   - self.kd * robot.v[robot.nv - robot.na:])
        return TaskRows(E_qdd=self.E, lower=desired, upper=desired)


def _controller(robot, posture, formulation="red", solver="active_set"):
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot, formulation=formulation, solver=solver)
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole))
    controller.push_level("limits", JointLimits(robot, dt=1e-3))
    hand = robot.placement(robot.frames["right_hand"])
    hand.translation[2] += 0.05
    controller.push_level("hand", SE3Task(robot, robot.frames["right_hand"], reference=hand,
                                          kp=50.0, mask=(1, 1, 1, 0, 0, 0)))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy(), kp=30.0))
    controller.push_level("posture", posture)
    return controller


def _run(robot, controller, cycles=60):
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    simulator = RigidContactIntegrator(robot, dt=1e-3)
    commands = []
    for i in range(cycles):
        command = controller.step(q, v, i * 1e-3)
        commands.append(command)
        q, v = simulator.step(q, v, command.qdd, controller.contacts.values())
    return commands


@pytest.mark.parametrize("formulation,solver", [("red", "active_set"), ("red", "daqp"),
                                                ("hqp", "active_set")])
def test_a_users_task_gives_the_built_in_tasks_commands(talos, formulation, solver):
    built_in = _run(talos, _controller(talos, PostureTask(talos, talos.q_ref, kp=4.0, kd=4.0),
                                       formulation, solver))
    SubclassPosture.calls = 0
    subclass = _run(talos, _controller(talos, SubclassPosture(talos, talos.q_ref, kp=4.0,
                                                              kd=4.0), formulation, solver))
    assert SubclassPosture.calls >= 60  # its compute ran at every cycle
    scratch = _run(talos, _controller(talos, ScratchPosture(talos, 4.0, 4.0), formulation,
                                      solver))
    for mine in (subclass, scratch):
        for a, b in zip(built_in, mine):
            assert b.ok and b.status == "OPTIMAL"
            np.testing.assert_allclose(b.tau, a.tau, rtol=0, atol=1e-9 * np.abs(a.tau).max())
            np.testing.assert_allclose(b.qdd, a.qdd, rtol=0, atol=1e-9 * np.abs(a.qdd).max())


class _Rows(Task):
    """A task returning whatever rows it is given."""

    def __init__(self, robot, make):
        super().__init__(robot, "mine")
        self.make = make

    def compute(self, robot, contacts, t):
        return self.make(robot)


def _wrong_task_message(robot, make, formulation="red"):
    controller = _controller(robot, _Rows(robot, make), formulation)
    with pytest.raises(ValueError) as error:
        controller.step(robot.q_ref, np.zeros(robot.nv), 0.0)
    return str(error.value)


@pytest.mark.parametrize("formulation", ["red", "hqp", "pinv"])
def test_a_row_block_of_the_wrong_width_is_named(talos, formulation):
    message = _wrong_task_message(
        talos, lambda robot: TaskRows.unchecked(E_qdd=np.ones((2, robot.nv + 1)),
                                                lower=np.zeros(2), upper=np.zeros(2)),
        formulation)
    assert "task 'mine'" in message and "level 'posture'" in message
    assert f"(2, {talos.nv + 1})" in message and f"(2, {talos.nv})" in message


@pytest.mark.parametrize("make", [
    lambda robot: TaskRows.unchecked(E_qdd=np.full((1, robot.nv), np.nan), lower=np.zeros(1),
                                     upper=np.zeros(1)),
    lambda robot: TaskRows.unchecked(E_qdd=np.ones((1, robot.nv)), lower=np.array([np.nan]),
                                     upper=np.zeros(1)),
    lambda robot: TaskRows.unchecked(E_tau=np.ones((1, robot.na + 2)), lower=np.zeros(1),
                                     upper=np.zeros(1)),
    lambda robot: np.zeros((1, robot.nv)),
], ids=["nan_row", "nan_bound", "tau_width", "not_rows"])
def test_a_wrong_task_is_named_with_its_level(talos, make):
    message = _wrong_task_message(talos, make)
    assert "task 'mine'" in message and "level 'posture'" in message


def test_a_task_whose_row_count_changes_is_planned_again(talos):
    sizes = iter([1, 1, 3, 3, 3, 2, 2, 2])  # layout, rows; then rows, layout, rows twice

    def rows(robot):
        m = next(sizes)
        E = np.zeros((m, robot.nv))
        E[np.arange(m), robot.nv - 1 - np.arange(m)] = 1.0
        return TaskRows(E_qdd=E, lower=np.zeros(m), upper=np.zeros(m))

    controller = _controller(talos, _Rows(talos, rows))
    q, v = talos.q_ref, np.zeros(talos.nv)
    for i, m in enumerate([1, 3, 2]):
        command = controller.step(q, v, i * 1e-3)
        assert command.ok and command.levels[-1].violation.shape == (m,)
        assert np.abs(command.qdd[talos.nv - m:]).max() < 1e-9  # its rows were solved


def test_time_is_required_unless_the_controller_keeps_its_clock(talos):
    controller = _controller(talos, PostureTask(talos, talos.q_ref))
    with pytest.raises(ValueError, match="needs the time t"):
        controller.step(talos.q_ref, np.zeros(talos.nv))
    clocked = Controller(talos, dt=2e-3)
    clocked.push_level("posture", PostureTask(talos, talos.q_ref))
    times = [clocked.step(talos.q_ref, np.zeros(talos.nv)).t for _ in range(3)]
    assert times == [0.0, 2e-3, 4e-3]
    assert clocked.step(talos.q_ref, np.zeros(talos.nv), t=1.0).t == 1.0
    assert clocked.step(talos.q_ref, np.zeros(talos.nv)).t == 1.0 + 2e-3


def test_a_released_contact_unloads_on_the_controllers_clock(talos):
    """Without t, the controller's own clock runs the release ramp to its end."""
    robot = talos
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot, dt=1e-3)
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy(), kp=10.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref))
    q, v = robot.q_ref, np.zeros(robot.nv)
    controller.step(q, v)
    controller.release_contact("right_sole", duration=0.05)
    for _ in range(60):
        controller.step(q, v)
    assert "right_sole" not in controller.contacts


def test_an_unknown_solver_or_a_nan_reference_is_refused_at_construction(talos):
    with pytest.raises(ValueError, match="gurobi"):
        Controller(talos, solver="gurobi")
    placement = talos.placement(talos.frames["right_hand"])
    broken = placement.copy()
    broken.translation = np.array([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="NaN"):
        SE3Task(talos, talos.frames["right_hand"], reference=broken)
