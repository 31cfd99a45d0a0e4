"""A run's own log replayed as the references of a second run (``Sampled``, ``SampledSE3``).

The waist scenario runs 1 s (the hands' reach, at dt = 2 ms) and its log is saved as
``dynstack run`` saves it; a second waist scenario takes, as the references of its hand,
waist and COM tasks, the placements and COM of the first run read back from that file
(forward kinematics of the logged q). Its tasks start on their references and track
them, so it must make the same motion: every tracked frame and the COM within 1 mm of
the first run at every cycle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack.log import Log
from dynstack.scenarios import make
from dynstack.tasks.trajectories import Sampled, SampledSE3

DURATION = 1.0  # s
DT = 2e-3  # s
TOLERANCE = 1e-3  # m


def _replayed(path):
    """A waist scenario whose hand, waist and COM references are the run saved at ``path``."""
    log = Log.load(path)
    scenario = make("waist", formulation="red", dt=DT, duration=DURATION)
    robot, stack = scenario.robot, scenario.controller.stack
    for task in (*scenario.reach_tasks.values(), stack["waist"].tasks[0]):
        task.reference = SampledSE3.from_states(robot, task.frame, log["t"], log["q"])
    stack["com"].tasks[0].reference = Sampled.load(path, key="com")
    return scenario


def _frame_positions(robot, qs, frames) -> np.ndarray:
    """(N, len(frames), 3) world positions of ``frames`` at the configurations ``qs``."""
    model, data = robot.model, robot.model.createData()
    ids = [model.getFrameId(frame) for frame in frames]
    out = np.empty((len(qs), len(ids), 3))
    for i, q in enumerate(qs):
        pin.framesForwardKinematics(model, data, q)
        out[i] = [data.oMf[j].translation for j in ids]
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "waist_red.npz"
    first = make("waist", formulation="red", dt=DT, duration=DURATION).run()
    first.save(path)
    scenario = _replayed(path)
    return first, scenario.run(), scenario


def test_the_replay_reproduces_the_run_within_a_millimetre(runs):
    first, second, scenario = runs
    robot = scenario.robot
    frames = [robot.frames[role] for role in ("left_hand", "right_hand", "waist", "head")]
    positions = [_frame_positions(robot, log["q"], frames) for log in (first, second)]
    moved = np.linalg.norm(positions[0] - positions[0][0], axis=2).max()
    assert moved > 0.1  # the hands travel: the comparison is not between two still robots
    gap = np.linalg.norm(positions[1] - positions[0], axis=2).max()
    assert gap <= TOLERANCE, gap
    assert np.linalg.norm(second["com"] - first["com"], axis=1).max() <= TOLERANCE


def test_the_replayed_references_are_the_logged_placements(runs):
    """The references the second run tracked are those of the first run's motion."""
    first, _, scenario = runs
    robot = scenario.robot
    hand = scenario.reach_tasks["left_hand"]
    logged = _frame_positions(robot, first["q"], [hand.frame])[:, 0]
    for i in (0, len(first) // 3, len(first) - 1):
        placement = hand.reference.sample(float(first["t"][i]))[0]
        np.testing.assert_allclose(placement.translation, logged[i], atol=1e-12)
