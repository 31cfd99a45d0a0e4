"""The walk scenario in the rigid simulation, two steps and the closing one, checked with
Pinocchio's own kinematics on the logged states and against the plan."""

import numpy as np
import pinocchio as pin
import pytest

from dynstack.scenarios import make
from dynstack.walking.targets import walk_targets

DT = 2e-3  # s


@pytest.fixture(scope="module")
def run():
    scenario = make("walk", steps=2, dt=DT)
    return scenario, scenario.run()


def _sole_placements(scenario, q):
    """side -> the sole frame's placement at q by pinocchio.framesForwardKinematics."""
    model = scenario.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return {side: data.oMf[model.getFrameId(s.frame)].copy()
            for side, s in scenario.soles.items()}


def test_targets_met(run):
    _, log = run
    targets = walk_targets(log)
    assert targets["met"], targets
    assert targets["zmp_cycles"] == len(log)


def test_each_sole_lands_on_its_footprint(run):
    scenario, log = run
    t = log["t"]
    for step in scenario.plan.steps:
        # half-way through the double support that follows the touchdown
        i = int(np.searchsorted(t, step.touchdown + scenario.plan.double_support / 2))
        placement = _sole_placements(scenario, log["q"][i])[step.side]
        np.testing.assert_allclose(placement.translation[:2], [step.x, step.y], atol=3e-3)
        assert abs(placement.translation[2] - scenario.ground) < 3e-3
        yaw = np.arctan2(placement.rotation[1, 0], placement.rotation[0, 0])
        assert abs(yaw - step.yaw) < 5e-3


def test_the_swing_foot_is_off_the_ground_and_lands_slowly(run):
    scenario, log = run
    model = scenario.robot.model
    data = model.createData()
    t = log["t"]
    for step in scenario.plan.steps:
        middle = int(np.searchsorted(t, (step.lift + step.touchdown) / 2))
        assert np.isnan(log[f"force/{scenario.contacts[step.side].name}"][middle]).all()
        height = _sole_placements(scenario, log["q"][middle])[step.side].translation[2]
        assert height > 0.5 * scenario.step_height
        before = int(np.searchsorted(t, step.touchdown)) - 1
        pin.forwardKinematics(model, data, log["q"][before], log["v"][before])
        frame = model.getFrameId(scenario.soles[step.side].frame)
        velocity = pin.getFrameVelocity(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
        assert np.linalg.norm(velocity.linear) < 0.05


def test_com_follows_the_preview_reference(run):
    _, log = run
    error = np.linalg.norm(log["com"] - log["com_ref"], axis=1)
    assert error.max() < 0.02
    assert error[-1] < 5e-3
