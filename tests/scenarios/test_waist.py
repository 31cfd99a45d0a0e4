"""Experiment A (waist motion) on a short horizon: the properties of issue 5's "done when".

The reach phase (hands to their point, 2.5 s) at dt = 2 ms, with RED and the explicit
HQP: no NaN, ZMP inside the tight ankle rectangles (≤ 1 mm outside), normal forces ≥ 0,
the reach goals met; PINV runs with its inequalities dropped and the feet enforced.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynstack.scenarios import make
from dynstack.summary import EFFORT_TOLERANCE, format_table, summarize

REACH_HORIZON = 2.5  # s: the reach phase and its hold


@pytest.fixture(scope="module")
def reach_logs():
    return {
        formulation: make("waist", formulation=formulation, dt=0.002, duration=REACH_HORIZON).run()
        for formulation in ("red", "hqp")
    }


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_waist_reach_keeps_balance_and_meets_its_goals(reach_logs, formulation):
    log = reach_logs[formulation]
    assert summarize(log)["zmp_defined_cycles"] == len(log)
    assert_balanced_reach(log)


def assert_balanced_reach(log):
    """No NaN, the ZMP in the support rectangles, unilateral forces, the reach goals met
    and the feet carrying the robot's weight (no free fall, no jump)."""
    summary = summarize(log)
    assert not summary["nan"], summary["nan_columns"]
    assert summary["zmp_outside_mm"] <= 1.0
    assert summary["min_normal_force"] >= -1e-6
    reach_goals = [g for g in summary["goals"] if g["phase"] == "reach"]
    assert reach_goals and all(g["passed"] for g in reach_goals), reach_goals
    total_fz = sum(log[f"force/{c}"][..., 2].sum(axis=1) for c in log.names("force"))
    weight = log.meta["mass"] * 9.81
    assert np.all(np.abs(total_fz - weight) < 0.3 * weight)


#: the scenario's sizes measured on each (body.py); g1's COM stands 4.8 cm in front of its
#: ankles, which the ankle rectangle must then stretch to (test_ankle_support_...)
OTHER_HUMANOIDS = ("romeo", "g1")


@pytest.mark.parametrize("robot", OTHER_HUMANOIDS)
def test_waist_reach_on_other_humanoids(robot):
    """The same reach, its distances measured on another robot (dt = 4 ms): balance kept
    in the tight ankle rectangles, the reach goals met, the weight on the feet."""
    log = make("waist", robot=robot, formulation="red", dt=0.004, duration=REACH_HORIZON).run()
    assert set(summarize(log)["statuses"]) == {"OPTIMAL"}
    assert_balanced_reach(log)


def test_red_and_hqp_make_the_same_motion(reach_logs):
    """Same hierarchy, same optimum: the two formulations integrate to the same motion."""
    red, hqp = reach_logs["red"], reach_logs["hqp"]
    assert np.abs(red["com"] - hqp["com"]).max() < 1e-4
    assert np.abs(red["q"] - hqp["q"]).max() < 1e-3


def test_pinv_runs_with_the_inequalities_dropped():
    log = make("waist", formulation="pinv", dt=0.002, duration=0.5).run()
    summary = summarize(log)
    assert not summary["nan"]
    assert np.isfinite(log["tau"]).all()
    # it cannot bound τ: the torque and joint limits are dropped, and the table says so
    assert set(summary["dropped_levels"]) == {"torque_limits", "joint_limits"}
    assert summary["dropped_levels"]["torque_limits"] == log["tau"].shape[1]
    assert ("waist/pinv takes equalities only and dropped joint_limits"
            in format_table([summary]))


EFFORT_HORIZON = 1.0  # s at dt = 1 ms: the exact hierarchy asks the right shoulder
# (arm_right_2) for 1.32 × its effort at t = 0.732-0.739 s when nothing bounds τ


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_the_torques_stay_within_the_efforts(formulation):
    """The first level bounds |τ| by the URDF efforts: on the cycles where the reach
    needs more, the torques sit on the bound, and the same run without that level
    exceeds it (so the run does reach the limit)."""
    scenario = make("waist", formulation=formulation, dt=1e-3, duration=EFFORT_HORIZON)
    assert scenario.controller.stack.names[0] == "torque_limits"
    summary = summarize(scenario.run())
    assert summary["effort_exceeded_cycles"] == 0
    assert summary["effort_ratio_max"] <= 1.0 + EFFORT_TOLERANCE
    assert summary["effort_ratio_max"] >= 1.0 - 1e-9  # on the bound at the hard cycles
    assert set(summary["statuses"]) == {"OPTIMAL"}
    unbounded = make("waist", formulation=formulation, dt=1e-3, duration=EFFORT_HORIZON)
    unbounded.controller.remove_level("torque_limits")
    assert summarize(unbounded.run())["effort_ratio_max"] > 1.2


@pytest.mark.parametrize("robot_name", ["talos", "g1", "romeo"])
def test_ankle_support_holds_the_ankle_and_the_com_inside_the_sole(robot_name):
    """The rectangle's corners, recomputed from the sole and the COM in closed form: the
    paper's SUPPORT_LENGTH x SUPPORT_WIDTH around the ankle (the sole frame's origin),
    its front and back edges moved out to a quarter length past the COM's projection,
    never past the sole; Talos (COM 6 mm from its ankle) keeps the centred rectangle."""
    from dynstack.robot import load_robot
    from dynstack.scenarios import waist

    robot = load_robot(robot_name)
    surface = robot.surfaces["left_sole"]
    sole = np.asarray(surface.points)
    length, width = np.ptp(sole[:, 0]), np.ptp(sole[:, 1])
    half = waist.SUPPORT_LENGTH * length / 2
    placement = robot.placement(surface.frame)
    com_x = (placement.rotation.T @ (robot.com - placement.translation))[0]
    contact = waist.ankle_support(robot, "left_sole")
    corners = np.asarray(contact.points)
    front, back = corners[:, 0].max(), corners[:, 0].min()
    assert front == pytest.approx(min(max(half, com_x + half / 2), sole[:, 0].max()))
    assert back == pytest.approx(max(min(-half, com_x - half / 2), sole[:, 0].min()))
    assert np.ptp(corners[:, 1]) == pytest.approx(waist.SUPPORT_WIDTH * width)
    assert back <= 0.0 <= front
    if robot_name == "talos":
        assert (front, back) == pytest.approx((half, -half), abs=1e-12)
    assert back + half / 2 - 1e-12 <= com_x <= front - half / 2 + 1e-12
