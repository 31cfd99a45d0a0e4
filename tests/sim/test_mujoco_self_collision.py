"""MuJoCo with self-collision enabled between the checked pair (right gripper, torso)
agrees with SelfCollisionAvoidance: a hand driven into the torso never touches it, and
touches it without the avoidance rows."""

from __future__ import annotations

import numpy as np
import pytest
from hand_into_torso import hand_into_torso

import dynstack
from dynstack.tasks import SelfCollisionAvoidance

mujoco = pytest.importorskip("mujoco")

from dynstack.sim.mujoco_model import ContactSettings, build_mujoco_model  # noqa: E402

DT = 2e-3  # s, the controller's period and MuJoCo's step
SECONDS = 1.2  # s: the hand reaches the torso after about 0.5 s without the avoidance


@pytest.fixture(scope="module")
def robot():
    return dynstack.load_robot("talos")


def pair_of(robot):
    return robot.frames["right_hand"], robot.frames["chest"]


def hand_into_torso_in_mujoco(robot, avoid: bool):
    """The stack of :func:`hand_into_torso` run in MuJoCo; returns (the largest
    penetration MuJoCo reported between the pair's geoms, None if they never touched;
    the smallest coal distance over the run; the margin)."""
    hand, chest = pair_of(robot)
    mj = build_mujoco_model(robot, ContactSettings(timestep=DT), self_collision=[(hand, chest)])
    mj.set_state(robot.q_ref, np.zeros(robot.nv))
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller, avoidance = hand_into_torso(robot, avoid, DT)
    deepest, closest = None, np.inf
    for i in range(int(SECONDS / DT)):
        q, v = mj.state()
        command = controller.step(q, v, i * DT)
        assert command.ok, command.status
        closest = min(closest, avoidance.distances(robot)[0].min_distance)
        mj.apply_torque(command.tau)
        mj.step()
        penetration = mj.self_contacts()[(hand, chest)]
        if penetration is not None:
            deepest = max(deepest or 0.0, penetration)
    return deepest, closest, avoidance.margin


def test_mujoco_geoms_are_the_avoidance_hulls(robot):
    """MuJoCo's distance between the pair's geoms (its convex hulls of the meshes) is
    coal's, at the reference posture and with the arm moved towards the torso."""
    hand, chest = pair_of(robot)
    mj = build_mujoco_model(robot, self_collision=[(hand, chest)])
    avoidance = SelfCollisionAvoidance(robot, [(hand, chest)], influence=10.0)
    q = robot.q_ref.copy()
    for shoulder in (0.0, -0.6):
        q[robot.model.joints[robot.model.getJointId("arm_right_1_joint")].idx_q] = shoulder
        robot.update(q, np.zeros(robot.nv))
        mj.set_state(q, np.zeros(robot.nv))
        fromto = np.zeros(6)
        distances = [mujoco.mj_geomDistance(mj.model, mj.data, mj.model.geom(a).id,
                                            mj.model.geom(b).id, 1.0, fromto)
                     for a, b in mj.self_collision_pairs[(hand, chest)]]
        assert min(distances) == pytest.approx(avoidance.distances(robot)[0].min_distance,
                                               abs=1e-3)


def test_mujoco_sees_no_contact_with_the_avoidance_and_one_without(robot):
    touching, closest_free, _ = hand_into_torso_in_mujoco(robot, avoid=False)
    held, closest, margin = hand_into_torso_in_mujoco(robot, avoid=True)
    print(f"\nMuJoCo, gripper-torso: without the avoidance deepest penetration "
          f"{touching} m (closest coal distance {closest_free:.4f} m); with it "
          f"{held} (closest {closest:.4f} m, margin {margin} m)")
    assert touching is not None and touching > 0.0  # the check can fail
    assert held is None
    assert closest >= margin - 0.01  # coal agrees, as in the rigid simulation (47 mm
    # measured; 5 mm when the meshes' convex representations, not their hulls, were kept)
