"""The catalogue humanoids stand in MuJoCo under RED torques: both full soles in contact,
a COM task and a posture task under the torque limits, 0.3 s of MuJoCo driven only by
the controller's torques (no scenario: the model's own check on g1 and romeo, whose
scenarios are written elsewhere)."""

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from dynstack.contacts import Contact  # noqa: E402
from dynstack.controller import Controller  # noqa: E402
from dynstack.robot import load_robot  # noqa: E402
from dynstack.sim.mujoco import build_mujoco_model, measured_zmp  # noqa: E402
from dynstack.tasks import ComTask, DampingTask, PostureTask, TorqueLimits  # noqa: E402

CYCLES = 300  # 0.3 s at 1 ms


@pytest.mark.parametrize("name", ["talos", "g1", "romeo", "icub", "simple_humanoid"])
def test_stands_in_mujoco_under_red_torques(name):
    robot = load_robot(name)
    mj = build_mujoco_model(robot)
    controller = Controller(robot, formulation="red", solver="daqp")
    soles = [s for s in robot.surfaces.values()
             if s.frame in (robot.frames["left_foot"], robot.frames["right_foot"])]
    assert len(soles) == 2
    for sole in soles:
        controller.add_contact(Contact(sole.name, sole.frame, sole.points, mu=0.7))
    controller.push_level("torque_limits", TorqueLimits(robot))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy(), kp=10.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=10.0))
    controller.push_level("damping", DampingTask(robot, kd=10.0))
    start = {s.frame: robot.placement(s.frame).translation.copy() for s in soles}
    com0, height0 = robot.com.copy(), robot.q_ref[2]
    for i in range(CYCLES):
        q, v = mj.state()
        command = controller.step(q, v, i * mj.settings.timestep)
        assert command.status == "OPTIMAL"
        mj.apply_torque(command.tau)
        mj.step()
    q, v = mj.state()
    robot.update(q, v)
    assert abs(q[2] - height0) < 2e-3
    assert np.linalg.norm(robot.com[:2] - com0[:2]) < 2e-3
    for frame, position in start.items():
        assert np.linalg.norm(robot.placement(frame).translation - position) < 1e-3
    contacts = mj.contact_forces()
    assert {surface for surface, *_ in contacts} == {s.name for s in soles}
    total = sum(force for *_, force, _ in contacts)
    assert abs(total[2] - robot.mass * 9.81) < 0.02 * robot.mass * 9.81
    # MuJoCo's own contact forces put the ZMP where the controller predicted it
    assert np.linalg.norm(measured_zmp(contacts)[:2] - command.zmp[:2]) < 1e-3
