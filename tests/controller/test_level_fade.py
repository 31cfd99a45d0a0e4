"""Levels that fade in and out (dynstack.level_fade) against the same levels switched
at once: Talos stands, a right-hand level is inserted at INSERT_AT and removed at
REMOVE_AT; the largest per-cycle torque step around each switch."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import dynstack
from dynstack import Contact, Controller
from dynstack.level_fade import LevelFade
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import ComTask, DampingTask, PostureTask, SE3Task

DT = 0.005
INSERT_AT, REMOVE_AT, END = 0.3, 1.6, 2.4
FADE = 0.2
CONTACT_RAMP_TORQUE_STEP = 0.8
"""N·m: the largest torque step of a contact released over 0.2 s at this dt
(docs/reliability.md, tests/controller/test_contact_transition.py)."""
# Here the posture pulls the hand back home: removing the hand level at once jumps.


def run(fade: float, formulation: str = "red"):
    robot = dynstack.load_robot("talos")
    controller = Controller(robot, formulation=formulation)
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, surface))
    controller.push_level("com", ComTask(robot, kp=20.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=20.0))
    frame = robot.frames["right_hand"]
    start = robot.placement(frame)
    hand = SE3Task(robot, frame, pin.SE3(start.rotation, start.translation + [0.10, 0.0, 0.05]),
                   kp=50.0, mask=(1, 1, 1, 0, 0, 0), name="hand")
    integrator = RigidContactIntegrator(robot, DT)
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    torques, hand_rows = [], []
    for i in range(int(round(END / DT))):
        t = i * DT
        if abs(t - INSERT_AT) < DT / 2:
            controller.insert_level("hand", hand, before="posture", fade_in=fade)
        if abs(t - REMOVE_AT) < DT / 2:
            controller.remove_level("hand", fade_out=fade)
        command = controller.step(q, v, t)
        assert command.ok, command.status
        torques.append(command.tau)
        hand_rows.append("hand" in controller.stack.names)
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
    steps = np.abs(np.diff(np.array(torques), axis=0)).max(axis=1)
    around = {
        "insert": steps[int(INSERT_AT / DT) - 1 : int((INSERT_AT + FADE + 0.2) / DT)].max(),
        "remove": steps[int(REMOVE_AT / DT) - 1 : int((REMOVE_AT + FADE + 0.2) / DT)].max(),
        "still": steps[int(0.1 / DT) : int(INSERT_AT / DT) - 2].max(),
    }
    robot.update(q, v)
    return around, np.array(hand_rows), hand.error(robot, END)


@pytest.fixture(scope="module")
def runs():
    return {"abrupt": run(0.0), "faded": run(FADE)}


def test_faded_switches_divide_the_torque_steps(runs):
    abrupt, faded = runs["abrupt"][0], runs["faded"][0]
    print(f"\nlargest per-cycle torque step (N·m, dt = {DT * 1e3:.0f} ms): insert "
          f"{abrupt['insert']:.2f} -> {faded['insert']:.2f}, remove {abrupt['remove']:.2f} "
          f"-> {faded['remove']:.2f}; standing still {faded['still']:.3f}")
    for switch in ("insert", "remove"):
        assert faded[switch] < 0.25 * abrupt[switch], switch
        assert faded[switch] <= CONTACT_RAMP_TORQUE_STEP, switch


def test_the_level_is_there_during_its_fades_and_met_in_between(runs):
    _, rows, _ = runs["faded"]
    i_insert, i_remove = int(round(INSERT_AT / DT)), int(round(REMOVE_AT / DT))
    assert not rows[:i_insert].any()
    assert rows[i_insert : i_remove + int(FADE / DT) - 1].all()  # present while fading out
    assert not rows[i_remove + int(FADE / DT) + 1 :].any()  # then removed


def test_the_faded_level_reaches_its_target_between_the_fades():
    """The hand level, once faded in, is met as if inserted at once (same error later)."""
    robot = dynstack.load_robot("talos")
    controller = Controller(robot)
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, surface))
    controller.push_level("com", ComTask(robot, kp=20.0))
    frame = robot.frames["right_hand"]
    start = robot.placement(frame)
    hand = SE3Task(robot, frame, pin.SE3(start.rotation, start.translation + [0.1, 0.0, 0.05]),
                   kp=50.0, mask=(1, 1, 1, 0, 0, 0), name="hand")
    controller.push_level("hand", hand, fade_in=FADE)
    controller.push_level("damping", DampingTask(robot, kd=5.0))
    integrator = RigidContactIntegrator(robot, DT)
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    for i in range(int(1.5 / DT)):
        command = controller.step(q, v, i * DT)
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
    robot.update(q, v)
    assert np.linalg.norm(hand.error(robot, 0.0)) < 2e-3
    assert not controller._fades  # the fade ended


def test_relaxed_bounds_contain_the_previous_value_and_close():
    y = np.array([1.0, -2.0, 0.5])
    lower, upper = np.array([0.0, 0.0, -np.inf]), np.array([0.0, 1.0, 0.0])
    fade = LevelFade("in", 1.0)
    first_lower, first_upper = lower.copy(), upper.copy()
    fade.relax(0.0, first_lower, first_upper, y)
    assert np.all(first_lower <= y) and np.all(y <= first_upper)
    end_lower, end_upper = lower.copy(), upper.copy()
    fade.relax(1.0, end_lower, end_upper, y)
    np.testing.assert_array_equal(end_lower, lower)
    np.testing.assert_array_equal(end_upper, upper)
    out = LevelFade("out", 1.0)
    widths = []
    for t in (0.0, 0.5, 0.9, 0.99):
        lo, up = lower.copy(), upper.copy()
        out.relax(t, lo, up, y)
        widths.append(up[:2] - lo[:2])
    assert np.all(np.diff(np.array(widths), axis=0) > 0)  # always widening
    with pytest.raises(ValueError, match="positive"):
        LevelFade("in", -1.0)
