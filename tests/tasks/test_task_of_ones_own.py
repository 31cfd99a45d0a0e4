"""The task of one's own of docs/interfaces.md, as written there: its row against finite
differences of the hands' heights, and a run in which it holds the hands level while the
right hand is driven up (both on the one cycle)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynstack import Contact, Controller, load_robot
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import ComTask, DampingTask, SE3Task

@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


DOC = Path(__file__).resolve().parents[2] / "docs" / "interfaces.md"


def same_height_class():
    text = DOC.read_text(encoding="utf-8")
    (code,) = [block for block in re.findall(r"```python\n(.*?)```", text, flags=re.S)
               if "class SameHeight" in block]
    namespace = {"__name__": "interfaces_example"}
    exec(compile(code, str(DOC), "exec"), namespace)
    return namespace["SameHeight"]


def _heights(robot, q, frames):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return [data.oMf[robot.model.getFrameId(frame)].translation[2] for frame in frames]


def test_its_row_is_the_second_derivative_of_the_height_difference(talos):
    robot = talos
    rng = np.random.default_rng(3)
    q = pin.integrate(robot.model, robot.q_ref, 0.1 * rng.standard_normal(robot.nv))
    v, a = rng.standard_normal(robot.nv), rng.standard_normal(robot.nv)
    frames = (robot.frames["left_hand"], robot.frames["right_hand"])
    task = same_height_class()(robot, *frames, kp=0.0, kd=0.0)
    robot.update(q, v)
    rows = task.compute(robot, {}, 0.0)
    # d²/dt² (z_a − z_b) along q(t) = q ⊕ (v t + a t²/2) is E a − (rows' right-hand side)
    h = 1e-4
    along = [pin.integrate(robot.model, q, v * s + a * s * s / 2) for s in (-h, 0.0, h)]
    difference = [np.subtract(*_heights(robot, point, frames)) for point in along]
    second = (difference[0] - 2 * difference[1] + difference[2]) / h**2
    drift = -rows.lower[0]
    np.testing.assert_allclose(rows.E_qdd[0] @ a + drift, second, rtol=1e-4, atol=1e-4)


def test_it_holds_the_hands_level_on_the_cycle(talos):
    robot = talos
    robot.update(robot.q_ref, np.zeros(robot.nv))
    left, right = robot.frames["left_hand"], robot.frames["right_hand"]
    controller = Controller(robot)
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole))
    controller.push_level("level_hands", same_height_class()(robot, left, right, kp=100.0))
    target = robot.placement(right)
    target.translation[2] += 0.05
    controller.push_level("right_hand", SE3Task(robot, right, reference=target, kp=50.0,
                                                mask=(0, 0, 1, 0, 0, 0)))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy(), kp=30.0))
    controller.push_level("damping", DampingTask(robot, kd=10.0))
    start = _heights(robot, robot.q_ref, (left, right))
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    simulator = RigidContactIntegrator(robot, dt=1e-3)
    for i in range(600):
        command = controller.step(q, v, i * 1e-3)
        assert command.ok, command.status
        q, v = simulator.step(q, v, command.qdd, controller.contacts.values())
    z_left, z_right = _heights(robot, q, (left, right))
    assert z_right - start[1] > 0.04  # the right hand went up ...
    assert abs(z_left - z_right) < 1e-3  # ... and the left one with it
