"""What a variation changes in the scenario it builds (no simulation)."""

import numpy as np
import pytest

from dynstack.sweep import Variation
from dynstack.sweep.run_one import HIP_ANGULAR_LEVEL, HIP_LEVEL, build_run


def _contact_extent(contact):
    return np.ptp(np.asarray(contact.points)[:, :2], axis=0)


def test_supports_are_the_ankle_rectangles_or_the_soles():
    ankle, *_ = build_run(Variation(support="ankle"))
    sole, *_ = build_run(Variation(support="sole"))
    for name in ("left_sole", "right_sole"):
        # the paper's 5 cm × 3 cm (Talos' COM lies inside it, no stretch)
        assert _contact_extent(ankle.controller.contacts[name]) == pytest.approx(
            [0.05, 0.03], abs=1e-5)
        assert np.asarray(sole.controller.contacts[name].points) == pytest.approx(
            np.asarray(sole.robot.surfaces[name].points))


def test_hip_stack_damps_the_linear_momentum_below_the_joint_limits():
    paper, *_ = build_run(Variation())
    hip, *_ = build_run(Variation(stack="hip"))
    names = hip.controller.stack.names
    assert names[names.index("joint_limits") + 1] == HIP_LEVEL
    assert [n for n in names if n != HIP_LEVEL] == paper.controller.stack.names
    (task,) = hip.controller.stack[HIP_LEVEL].tasks
    robot = hip.robot
    # its linear rows are the COM Jacobian times the mass (h_lin = m ċ)
    assert task.centroidal_matrix(robot)[:3] == pytest.approx(robot.mass * robot.J_com, abs=1e-9)


def test_hip_arms_stack_frees_the_arms_and_damps_the_angular_momentum():
    hip, *_ = build_run(Variation(stack="hip"))
    arms, *_ = build_run(Variation(stack="hip_arms"))
    names = arms.controller.stack.names
    # the hip level where the hip stack has it; the hands below the COM and the waist,
    # after the angular level, right above the damping level
    expected = [n for n in hip.controller.stack.names if n not in ("right_hand", "left_hand")]
    expected[expected.index("damping"):expected.index("damping")] = [
        HIP_ANGULAR_LEVEL, "right_hand", "left_hand"]
    assert names == expected
    for hand in ("right_hand", "left_hand"):
        assert ([t.name for t in arms.controller.stack[hand].tasks]
                == [t.name for t in hip.controller.stack[hand].tasks])
    (task,) = arms.controller.stack[HIP_ANGULAR_LEVEL].tasks
    robot = arms.robot
    # its rows are the angular part of the centroidal momentum matrix, about x and y: the
    # same as Pinocchio's (computed about the COM, world axes)
    import pinocchio as pin
    data = robot.model.createData()
    pin.ccrba(robot.model, data, robot.q_ref, np.zeros(robot.nv))
    assert task.centroidal_matrix(robot)[3:5] == pytest.approx(np.asarray(data.Ag)[3:5],
                                                               abs=1e-8)
    late, *_ = build_run(Variation(stack="hip_arms", push_start=1.0))
    before = late.controller.stack.names
    assert before.index("right_hand") < before.index("com")
    late.on_cycle(0.5)
    assert late.controller.stack.names == expected


def test_model_error_gains_and_friction():
    scenario, push, settings, mass = build_run(
        Variation(mass_scale=1.2, gain_scale=4.0, friction=0.4, push_force=10.0))
    reference, *_ = build_run(Variation())
    assert scenario.robot.mass == pytest.approx(1.2 * mass)
    assert reference.robot.mass == pytest.approx(mass)
    assert settings.friction[0] == 0.4
    com = scenario.controller.stack["com"].tasks[0]
    com_ref = reference.controller.stack["com"].tasks[0]
    assert com.kp == pytest.approx(4.0 * com_ref.kp)
    assert com.kd == pytest.approx(2.0 * com_ref.kd)
    assert push.impulse == pytest.approx(1.0)
    with pytest.raises(ValueError, match="mass_scale"):
        build_run(Variation(mass_scale=0.0))


def test_hip_level_comes_half_a_second_before_a_late_push():
    scenario, *_ = build_run(Variation(stack="hip", push_start=1.0))
    assert HIP_LEVEL not in scenario.controller.stack.names
    scenario.on_cycle(0.499)
    assert HIP_LEVEL not in scenario.controller.stack.names
    scenario.on_cycle(0.5)
    names = scenario.controller.stack.names
    assert names.index(HIP_LEVEL) == names.index("right_hand") - 1


def _urdf_efforts(robot) -> dict:
    """joint name -> the effort its URDF's <limit> gives (read from the XML itself)."""
    import xml.etree.ElementTree as ET
    root = ET.fromstring(robot.urdf_path.read_text())
    return {joint.get("name"): float(joint.find("limit").get("effort"))
            for joint in root.iter("joint") if joint.find("limit") is not None}


def test_effort_scale_halves_the_controllers_and_mujocos_efforts():
    from dynstack.sim.mujoco_model import build_mujoco_model
    scenario, _, settings, mass = build_run(Variation(effort_scale=0.5))
    robot = scenario.robot
    urdf = _urdf_efforts(robot)
    expected = np.array([0.5 * urdf[name] for name in robot.actuated_joint_names])
    limits = scenario.controller.stack["torque_limits"].tasks[0]
    rows = limits._rows
    assert np.asarray(rows.upper) == pytest.approx(expected)
    assert np.asarray(rows.lower) == pytest.approx(-expected)
    mj = build_mujoco_model(robot, settings, scenario.environment())
    ctrl = {mj.model.actuator(k).name: mj.model.actuator_ctrlrange[k]
            for k in range(mj.model.nu)}
    for name, effort in zip(robot.actuated_joint_names, expected):
        assert ctrl[f"motor_{name}"] == pytest.approx([-effort, effort])
    # the masses are the URDF's (only mass_scale changes them)
    assert robot.mass == pytest.approx(mass)
    with pytest.raises(ValueError, match="effort_scale"):
        build_run(Variation(effort_scale=-1.0))
