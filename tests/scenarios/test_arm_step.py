"""Experiment C (arm-contact step, paper Sec. IV-C): short horizons on Talos, the
distances measured on other robots, and one whole run on g1.

The scenario is run at dt = 4 ms (the paper ran at 5 ms) to keep the suite short, but
the whole g1 run, at the default 1 ms.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack.robot import load_robot
from dynstack.scenarios import arm_step, make
from dynstack.scenarios.arm_step import PHASE_TIMES, without_hand
from dynstack.scenarios.body import Body
from dynstack.summary import phase_goals, summarize, zmp_distances

DT = 0.004


def active_contact_counts(log) -> list[int]:
    """The successive numbers of active contacts (consecutive duplicates merged)."""
    active = np.zeros(len(log), dtype=int)
    for name in log.names("force"):
        active += np.isfinite(log[f"force/{name}"]).all(axis=(1, 2))
    return [int(n) for i, n in enumerate(active) if i == 0 or n != active[i - 1]]


def goals_by_phase(log) -> dict:
    """(phase, task) -> passed (None when the phase is not complete in the log)."""
    return {(g["phase"], g["task"]): g["passed"] for g in phase_goals(log)}


@pytest.fixture(scope="module")
def step_log():
    """RED through the end of the right step (hand contact, lift, flight, landing placement)."""
    return make("arm_step", formulation="red", dt=DT, duration=PHASE_TIMES["step_down"]).run()


def check_run(log, expected_counts, complete_phases):
    summary = summarize(log)
    assert not summary["nan"], summary["nan_columns"]
    assert summary["min_normal_force"] >= -1e-6
    assert "NUMERICAL_FAILURE" not in summary["statuses"], summary["statuses"]
    assert summary["zmp_outside_mm"] <= 1.0
    assert active_contact_counts(log) == expected_counts
    goals = goals_by_phase(log)
    for phase in complete_phases:
        phase_results = {task: passed for (p, task), passed in goals.items() if p == phase}
        assert phase_results and all(phase_results.values()), (phase, phase_results)


def test_red_hand_contact_and_long_step(step_log):
    """2 soles -> + hand (3) -> right sole lifted (2); reach, shift and step goals met."""
    check_run(step_log, [2, 3, 2], ["reach", "shift", "step"])


@pytest.mark.parametrize("robot", ["g1"])  # romeo misses the shift (docs/scenarios.md)
def test_red_hand_contact_on_other_humanoids(robot):
    """The reach and the shift onto the hand, the table and the distances measured on
    another robot (body.py): 2 soles -> + hand (3), both goals met."""
    log = make("arm_step", robot=robot, formulation="red", dt=DT,
               duration=PHASE_TIMES["lift"]).run()
    check_run(log, [2, 3], ["reach", "shift"])


def test_hqp_hand_contact():
    """The explicit HQP through the reach and the first 0.2 s of the hand contact."""
    log = make("arm_step", formulation="hqp", dt=DT, duration=PHASE_TIMES["contact"] + 0.2).run()
    check_run(log, [2, 3], ["reach"])


@pytest.fixture(scope="module")
def no_hand_log():
    return without_hand(formulation="red", dt=DT, duration=PHASE_TIMES["step_down"]).run()


def test_the_step_is_not_feasible_without_the_hand(step_log, no_hand_log):
    """Same references, no hand contact, COM over the left sole: the step drags the ZMP
    onto the edge of the sole and the COM off its reference (Sec. IV-C)."""
    log = no_hand_log
    assert active_contact_counts(log) == [2, 1]
    with_hand, no_hand = goals_by_phase(step_log), goals_by_phase(log)
    assert with_hand[("step", "right_foot")] and with_hand[("step", "com")]
    assert no_hand[("step", "com")] is False
    in_flight = log["phase"] == "step"
    assert np.nanmax(zmp_distances(log)[in_flight]) > -1e-3  # the ZMP reaches the sole's edge


def test_the_com_level_is_feasible_only_with_the_hand(step_log, no_hand_log):
    """The COM level's violation (its least-squares residual, an output of the solver
    independent of the goals): zero through the step with the hand, lost without it."""
    with_hand = step_log["violation/com"][step_log["phase"] == "step"]
    no_hand = no_hand_log["violation/com"][no_hand_log["phase"] == "step"]
    assert np.nanmax(with_hand) <= 1e-6
    assert np.nanmax(no_hand) > 1.0  # m/s², an acceleration the contacts cannot give


def test_the_motion_needs_less_than_the_urdf_efforts(step_log):
    """With the hand carrying part of the weight (shift, step), every torque stays below
    the motors' efforts (the URDF's, not the log's copy) with a margin: the stack's
    torque-limit level never binds (a bound torque would sit at exactly 1). The first
    design of the motion asked the arms for up to 182 × their efforts."""
    effort = load_robot("talos").effort_limit
    ratio = np.abs(step_log["tau"]) / effort
    assert ratio.max() <= 0.98
    hand_force = step_log["force/left_hand"][:, :, 2].sum(axis=1)
    loaded = np.isfinite(hand_force) & (step_log["phase"] != "reach")
    assert np.nanmax(hand_force[loaded]) > 0.03 * step_log.meta["mass"] * 9.81  # it does carry


def test_the_limits_lead_the_stack_and_the_feet_come_right_below():
    scenario = make("arm_step", formulation="red", dt=DT, duration=PHASE_TIMES["lift"] + DT)
    assert scenario.controller.stack.names[:2] == ["torque_limits", "joint_limits"]
    scenario._lift("right")  # the right sole's task, inserted at the highest task priority
    assert scenario.controller.stack.names[:3] == ["torque_limits", "joint_limits", "right_foot"]


def _com_reference(scenario, t: float) -> np.ndarray:
    com = next(task for task in scenario.tracked_tasks if task.name == "com")
    return np.asarray(com.reference.sample(t)[0], dtype=float)


def _right_sole(robot):
    """The right sole's q_ref placement (forward kinematics) and its points' x extent."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q_ref)
    surface = robot.surfaces["right_sole"]
    return data.oMf[model.getFrameId(surface.frame)], np.asarray(surface.points)


def test_talos_steps_and_stands_where_it_was_designed_to():
    """On Talos the step and the COM target over the landed right foot are the design's
    sizes (STEP_LENGTH leg lengths; the sole offset from the sole's centre, in sole
    lengths and widths; CROUCH_RIGHT_FOOT below the initial COM), recomputed here from
    the model: neither the reach cap nor the heel bounds bind."""
    scenario = make("arm_step", duration=PHASE_TIMES["lift"])
    robot, leg = scenario.robot, Body(scenario.robot).leg_length
    sole, points = _right_sole(robot)
    landing = sole.translation + [arm_step.STEP_LENGTH * leg, 0.0, 0.0]
    np.testing.assert_allclose(scenario.sole_on_ground["right"].translation, landing, atol=1e-12)
    size = points.max(axis=0) - points.min(axis=0)
    centre = (points.max(axis=0) + points.min(axis=0)) / 2
    expected = [*(landing[:2] + centre[:2] + arm_step.COM_ON_RIGHT_FOOT_OFFSET * size[:2]),
                robot.com[2] - arm_step.CROUCH_RIGHT_FOOT * leg]
    for t in (PHASE_TIMES["left_lift"], PHASE_TIMES["left_contact"]):
        np.testing.assert_allclose(_com_reference(scenario, t), expected, atol=1e-12)


def test_g1_step_is_capped_by_its_ankle_and_its_com_kept_in_the_heel():
    """g1's ankle lets its shank lean 0.87 rad (Talos' 1.31): the step is STEP_REACH of the
    rear leg's reach, shorter than STEP_LENGTH leg lengths, and the COM target over the
    right foot sits COM_IN_HEEL of the heel behind the ankle (its sole offset put it on
    the ankle)."""
    scenario = make("arm_step", robot="g1", duration=PHASE_TIMES["lift"])
    robot, body = scenario.robot, Body(scenario.robot)
    sole, points = _right_sole(robot)
    step = scenario.sole_on_ground["right"].translation - sole.translation
    reach = arm_step.STEP_REACH * body.forward_reach("left")
    assert step[0] == pytest.approx(reach, abs=1e-12)
    assert step[0] < arm_step.STEP_LENGTH * body.leg_length
    heel = -points[:, 0].min()
    com = _com_reference(scenario, PHASE_TIMES["left_lift"])
    assert com[0] == pytest.approx(sole.translation[0] + step[0] - arm_step.COM_IN_HEEL * heel,
                                   abs=1e-12)


def test_g1_whole_run_meets_every_goal():
    """The whole scenario on g1 at the default 1 ms, rigid simulation: every phase goal,
    no NaN, every cycle OPTIMAL, the contact set 2 → 3 → 2 → 3 → 2 → 1 → 2."""
    log = make("arm_step", robot="g1").run()
    summary = summarize(log)
    assert summary["goals_failed"] == 0 and summary["goals_not_reached"] == 0, summary["goals"]
    assert set(summary["statuses"]) == {"OPTIMAL"}, summary["statuses"]
    check_run(log, [2, 3, 2, 3, 2, 1, 2], [phase["name"] for phase in log.meta["phases"]])
