"""What a variation changes in the scenario it builds (no simulation)."""

import numpy as np
import pytest

from dynstack.sweep import Variation
from dynstack.sweep.run_one import HIP_LEVEL, build_run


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
