"""g1 walks: its reference knees are nearly straight, so the walk first lowers its hips
(:func:`walking_crouch`); checked with Pinocchio's kinematics and in MuJoCo, where it
fell in its second step without the crouch."""

import numpy as np
import pinocchio as pin
import pytest

from dynstack.robot import load_robot
from dynstack.scenarios.body import Body
from dynstack.scenarios.walk import WALK_KNEE_BEND, WalkScenario, walking_crouch
from dynstack.walking.targets import walk_targets


def _knee_bends(robot, q) -> list[float]:
    """Each leg's bend at the knee (π − the hip–knee–ankle angle) from the world positions
    of the joints next to the knee, by pinocchio.forwardKinematics at q."""
    body, data = Body(robot), robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    bends = []
    for leg in body.legs.values():
        k = leg.middle_joint()
        hip, knee, ankle = (data.oMi[robot.model.getJointId(leg.joints[j])].translation
                            for j in (k - 1, k, k + 1))
        a, b = hip - knee, ankle - knee
        bends.append(np.pi - np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b)))
    return bends


def test_the_crouch_bends_the_knees_that_need_it():
    talos = load_robot("talos")
    assert min(_knee_bends(talos, talos.q_ref)) > WALK_KNEE_BEND
    assert walking_crouch(Body(talos)) == 0.0
    scenario = WalkScenario(robot="g1", steps=1, dt=2e-3)
    assert max(_knee_bends(scenario.robot, scenario.q0)) < WALK_KNEE_BEND - 0.3
    assert walking_crouch(Body(scenario.robot)) > 0.01
    scenario.duration = scenario.plan.steps[0].lift - scenario.ramp  # the start phase
    log = scenario.run()
    # the COM comes down by the hips' drop of a planar leg bent to WALK_KNEE_BEND; the
    # pelvis also moves back, so the knees bend less (0.41 rad measured), not near straight
    assert min(_knee_bends(scenario.robot, log["q"][-1])) > WALK_KNEE_BEND / 2


@pytest.mark.parametrize("crouch, walks", [(None, True), (0.0, False)])
def test_g1_walks_in_mujoco_once_crouched(crouch, walks):
    from dynstack.sim.mujoco import run_in_mujoco

    scenario = WalkScenario(robot="g1", steps=2, crouch=crouch)
    if not walks:
        with pytest.raises(FloatingPointError, match="unstable"):
            run_in_mujoco(scenario)
        return
    targets = walk_targets(run_in_mujoco(scenario))
    assert targets["met"], targets
