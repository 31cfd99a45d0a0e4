"""A humanoid that is not in the catalogue (example-robot-data's Alexander lower body,
loaded by the path of its URDF as docs/robots.md does) moves its COM with RED, driven in
MuJoCo by the controller's torques: the COM reaches its target, the feet do not slip,
the torques stay within the efforts."""

from __future__ import annotations

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from dynstack.robot import load_robot, robots_folder  # noqa: E402
from dynstack.scenarios import Phase, Scenario  # noqa: E402
from dynstack.sim.mujoco import mujoco_summary, run_in_mujoco  # noqa: E402
from dynstack.tasks import ComTask, JointLimits, PostureTask  # noqa: E402
from dynstack.tasks.trajectories import MinJerk  # noqa: E402

SHIFT = np.array([0.0, 0.03, -0.02])  # m, the COM's move
SHIFT_TIME, DURATION = 0.8, 1.2  # s


class ComShift(Scenario):
    """Both soles on the floor; the COM moved by SHIFT in SHIFT_TIME, then held."""

    name = "com_shift"
    default_duration = DURATION

    def build(self) -> None:
        robot, controller = self.robot, self.controller
        from dynstack import Contact

        for sole in ("left_sole", "right_sole"):
            controller.add_contact(Contact.from_surface(robot, sole, friction=True))
        start = robot.com.copy()
        self.target = start + SHIFT
        com = ComTask(robot, reference=MinJerk([0.0, SHIFT_TIME], [start, self.target]),
                      kp=20.0, name="com")
        controller.push_level("joint_limits", JointLimits(robot, dt=self.dt))
        controller.push_level("com", com)
        controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=10.0))
        self.tracked_tasks = [com]
        self.phases = [Phase("shift", 0.0, DURATION, goals={"com": 5e-3})]


@pytest.fixture(scope="module")
def run():
    folder = robots_folder() / "alexander_description"
    robot = load_robot(folder / "urdf/alexander_v1.lowerBodyOnly.urdf",
                       srdf=folder / "srdf/alexander.srdf", q_ref="default",
                       frames={"left_foot": "LEFT_FOOT", "right_foot": "RIGHT_FOOT"})
    scenario = ComShift(robot)
    return scenario, run_in_mujoco(scenario)


def test_the_com_reaches_its_target_in_mujoco(run):
    scenario, log = run
    assert np.all(log["status"] == "OPTIMAL")
    assert np.all(np.isfinite(log["q"]))
    assert np.linalg.norm(log["com"][-1] - scenario.target) < 5e-3
    moved = np.linalg.norm(log["com"][-1] - log["com"][0])
    assert moved > 0.8 * np.linalg.norm(SHIFT)


def test_the_feet_hold_and_the_torques_stay_within_the_efforts(run):
    scenario, log = run
    summary = mujoco_summary(log)
    assert summary["max_slip"] <= 2e-3
    assert summary["effort_ratio_max"] <= 1.0 + 1e-6
