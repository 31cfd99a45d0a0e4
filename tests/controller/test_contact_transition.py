"""Contact switching without jumps (issue 8; TSID users' complaint tsid#88).

Talos shifts its COM over the left foot, then lets go of the right foot either
abruptly (remove_contact) or smoothly (release_contact: the right foot's normal force
ramped to zero over 0.2 s). The largest per-cycle step of the torques and of the left
foot's force must be much smaller with the ramp.
"""

from __future__ import annotations

import numpy as np
import pytest

import dynstack
from dynstack import Contact, Controller
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import ComTask, DampingTask, SE3Task
from dynstack.tasks.trajectories import MinJerk

DT = 0.005
SHIFT_TIME = 1.5
RELEASE_AT = 1.6
RAMP = 0.2
END = 2.0


def run(release: bool):
    robot = dynstack.load_robot("talos")
    controller = Controller(robot)
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, surface))
    left = robot.placement(robot.surfaces["left_sole"].frame).translation
    target = np.array([left[0], left[1], robot.com[2]])
    com = ComTask(robot, reference=MinJerk([0.0, SHIFT_TIME], [robot.com.copy(), target]), kp=20.0)
    right_foot = SE3Task(robot, robot.surfaces["right_sole"].frame, kp=50.0, name="right_foot")
    controller.push_level("com", com)
    controller.push_level("right_foot", right_foot)
    controller.push_level("damping", DampingTask(robot, kd=5.0))
    integrator = RigidContactIntegrator(robot, DT)
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    torques, left_forces, right_normal = [], [], []
    switched = False
    for i in range(int(round(END / DT))):
        t = i * DT
        if t >= RELEASE_AT and not switched:
            if release:
                controller.release_contact("right_sole", RAMP)
            else:
                controller.remove_contact("right_sole")
            switched = True
        command = controller.step(q, v, t)
        assert command.ok, command.status
        torques.append(command.tau)
        left_forces.append(command.forces["left_sole"].ravel())
        right = command.forces.get("right_sole")
        right_normal.append(0.0 if right is None else float(right[:, 2].sum()))
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
    start = int(round(RELEASE_AT / DT)) - 1
    torque_step = np.abs(np.diff(np.array(torques)[start:], axis=0)).max()
    force_step = np.abs(np.diff(np.array(left_forces)[start:], axis=0)).max()
    return torque_step, force_step, np.array(right_normal), controller


@pytest.fixture(scope="module")
def runs():
    return {"abrupt": run(release=False), "smooth": run(release=True)}


def test_release_ramps_the_force_down_and_removes_the_contact(runs):
    _, _, right_normal, controller = runs["smooth"]
    assert "right_sole" not in controller.contacts
    i0 = int(round(RELEASE_AT / DT))
    ramp = right_normal[i0 : i0 + int(round(RAMP / DT))]
    assert ramp[0] > 1.0  # the foot still carried some weight when the release began
    assert np.all(np.diff(ramp) <= 1e-6 * (1 + ramp[0]))  # never increases
    assert right_normal[i0 + int(round(RAMP / DT)) :].max() <= 1e-9  # released, then removed


def test_smooth_release_divides_the_largest_steps(runs):
    abrupt_torque, abrupt_force, _, _ = runs["abrupt"]
    smooth_torque, smooth_force, _, _ = runs["smooth"]
    print(f"\nlargest per-cycle step after the switch (dt = {DT * 1e3:.0f} ms): "
          f"torque {abrupt_torque:.2f} -> {smooth_torque:.2f} N·m, "
          f"left-foot force {abrupt_force:.2f} -> {smooth_force:.2f} N")
    assert smooth_torque < 0.5 * abrupt_torque
    assert smooth_force < 0.5 * abrupt_force
