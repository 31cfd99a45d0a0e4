"""The sizes and joint groups the scenarios measure (dynstack.scenarios.body), against
Pinocchio's own computations: Jacobian sparsity, forward kinematics, joint names."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack.robot import Robot, load_robot
from dynstack.scenarios.body import SIDES, Body, reach_posture

HUMANOIDS = ("talos", "g1", "romeo", "icub", "simple_humanoid")


@pytest.fixture(scope="module", params=HUMANOIDS)
def body(request):
    return Body(load_robot(request.param))


def _moving_joints(robot, frame: str) -> set[str]:
    """The actuated joints whose column of ``frame``'s Jacobian is not zero (Pinocchio)."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, robot.q_ref)
    pin.updateFramePlacements(model, data)
    jacobian = pin.getFrameJacobian(model, data, model.getFrameId(frame), pin.LOCAL)
    moving = np.flatnonzero(np.abs(jacobian).sum(axis=0) > 0)
    return {robot.actuated_joint_names[i - 6] for i in moving if i >= 6}


def test_limbs_are_the_joints_that_move_their_end(body):
    robot = body.robot
    for side in SIDES:
        arm = _moving_joints(robot, robot.frames[f"{side}_hand"])
        assert arm == set(body.trunk) | set(body.arms[side].joints)
        leg = _moving_joints(robot, robot.surfaces[f"{side}_sole"].frame)
        assert leg == set(body.legs[side].joints)
    head = _moving_joints(robot, robot.frames["head"])
    assert head == set(body.trunk) | set(body.neck)


def test_lengths_do_not_depend_on_the_posture(body):
    """A limb's straight length is a property of the model: the same Body measured at
    another configuration gives the same lengths, and it bounds the distance from the
    limb's first joint to its end (triangle inequality)."""
    robot = body.robot
    rng = np.random.default_rng(0)
    model = robot.model
    q = robot.q_ref.copy()
    lower = np.maximum(model.lowerPositionLimit[7:], -np.pi)
    upper = np.minimum(model.upperPositionLimit[7:], np.pi)
    q[7:] = rng.uniform(lower, upper)
    other = Body(Robot(robot.name, robot.model, q, robot.frames, robot.surfaces))
    assert other.leg_length == pytest.approx(body.leg_length, abs=1e-12)
    assert other.arm_length == pytest.approx(body.arm_length, abs=1e-12)
    for limbs in (other.legs, other.arms):
        for limb in limbs.values():
            assert np.linalg.norm(limb.end - limb.root) <= limb.length + 1e-12
    moved = np.linalg.norm(other.legs["left"].end - body.legs["left"].end)
    assert moved > 1e-3  # the two measures are at different postures


@pytest.mark.parametrize("name", ["g1", "romeo", "icub", "simple_humanoid"])
def test_the_middle_joints_are_the_knees_and_elbows(name):
    """Found from the geometry alone, the middle joints are the ones the URDFs name so."""
    body = Body(load_robot(name))
    for side in SIDES:
        leg, arm = body.legs[side], body.arms[side]
        assert "knee" in leg.joints[leg.middle_joint()].lower()
        assert "elbow" in arm.joints[arm.middle_joint()].lower()


def test_talos_sizes_are_its_documented_ones():
    """Talos' leg: hip pitch axis 0.812 m above the sole with the leg straight (all leg
    joints at 0, Pinocchio's forward kinematics); knee frame leg_left_4_link."""
    robot = load_robot("talos")
    body = Body(robot)
    model, data = robot.model, robot.model.createData()
    q = robot.q_ref.copy()
    for joint in body.legs["left"].joints:
        q[model.joints[model.getJointId(joint)].idx_q] = 0.0
    pin.framesForwardKinematics(model, data, q)
    hip = data.oMi[model.getJointId(body.legs["left"].joints[0])].translation
    sole = data.oMf[model.getFrameId("left_sole_link")].translation
    assert body.leg_length == pytest.approx(np.linalg.norm(hip - sole), abs=1e-9)
    np.testing.assert_allclose(body.knee("left"), robot.placement("leg_left_4_link").translation,
                               atol=1e-12)
    np.testing.assert_allclose(body.shoulder("left"),
                               robot.placement("arm_left_1_link").translation, atol=1e-12)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_reach_posture_reaches_a_reachable_point(name):
    """The point a random arm configuration puts the hand at (Pinocchio's forward
    kinematics) is reached, moving the given joints only, within their limits."""
    robot = load_robot(name)
    body = Body(robot)
    model, data = robot.model, robot.model.createData()
    joints = body.arms["left"].joints
    idx_q = [model.joints[model.getJointId(j)].idx_q for j in joints]
    rng = np.random.default_rng(1)
    goal_q = robot.q_ref.copy()
    lower, upper = model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]
    goal_q[idx_q] = robot.q_ref[idx_q] + 0.3 * (rng.uniform(lower, upper) - robot.q_ref[idx_q])
    frame = robot.frames["left_hand"]
    pin.framesForwardKinematics(model, data, goal_q)
    target = data.oMf[model.getFrameId(frame)].translation.copy()
    q = reach_posture(robot, robot.q_ref, [(frame, target, 1.0)], joints)
    pin.framesForwardKinematics(model, data, q)
    assert np.linalg.norm(data.oMf[model.getFrameId(frame)].translation - target) < 1e-6
    others = np.setdiff1d(np.arange(model.nq), idx_q)
    np.testing.assert_array_equal(q[others], robot.q_ref[others])
    assert (q[idx_q] >= lower).all() and (q[idx_q] <= upper).all()


def test_reach_posture_turns_the_axis():
    """With an axis and a direction the hand surface's normal ends along it."""
    robot = load_robot("talos")
    surface = robot.surfaces["left_hand"]
    body = Body(robot)
    target = body.shoulder("left") + [0.3, 0.25, -0.42]
    q = reach_posture(robot, robot.q_ref, [(surface.frame, target, 1.0)],
                      body.arms["left"].joints, axis=surface.normal_in_frame,
                      direction=(0.0, 0.0, -1.0))
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[model.getFrameId(surface.frame)]
    np.testing.assert_allclose(placement.rotation @ surface.normal_in_frame, [0, 0, -1],
                               atol=1e-6)
    np.testing.assert_allclose(placement.translation, target, atol=1e-6)


def test_a_missing_role_is_named():
    robot = load_robot("g1")
    frames = {role: frame for role, frame in robot.frames.items() if role != "chest"}
    partial = Robot(robot.name, robot.model, robot.q_ref, frames, robot.surfaces)
    with pytest.raises(ValueError, match="lacks chest"):
        Body(partial)


def test_a_hand_not_below_the_chest_is_refused():
    robot = load_robot("talos")
    frames = {**robot.frames, "left_hand": robot.frames["left_foot"]}
    swapped = Robot(robot.name, robot.model, robot.q_ref, frames, robot.surfaces)
    with pytest.raises(ValueError, match="is not below"):
        Body(swapped)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_the_lotus_waist_drop_keeps_the_right_leg_length(name):
    """Lowered by waist_drop and moved by the COM shift, the right hip joint is as far from
    the right ankle joint as at q_ref (g1, whose shift would stretch it), or the waist is
    not lowered (Talos: the shift stretches its leg by less than the tolerance)."""
    from dynstack.scenarios.lotus import STRETCH_TOLERANCE, waist_drop

    body = Body(load_robot(name))
    leg = body.legs["right"]
    hip, ankle = leg.root, leg.origins[-1]
    shift = np.array([0.0, body.legs["left"].end[1] - 0.5 * (leg.end[1] + body.legs["left"].end[1]),
                      0.0])
    drop = waist_drop(body, shift)
    stretched = np.linalg.norm(hip + shift - ankle) - np.linalg.norm(hip - ankle)
    if stretched <= STRETCH_TOLERANCE * body.leg_length:
        assert drop == 0.0
    else:
        moved = hip + shift - [0.0, 0.0, drop]
        assert np.linalg.norm(moved - ankle) == pytest.approx(np.linalg.norm(hip - ankle),
                                                              abs=1e-9)
    assert (drop == 0.0) == (name == "talos")


@pytest.mark.parametrize("name", ["talos", "g1", "romeo"])
def test_forward_reach_is_the_straight_leg_at_the_ankle_limit(name):
    """``forward_reach`` against forward kinematics: the ankle joint put on the limit that
    turns the sole toe-up (found by Pinocchio's placement of the sole at both limits), the
    sole's pitch change added to the shank's lean at q_ref (knee and ankle origins), the
    leg's joint origins' path length leaning that much."""
    robot = load_robot(name)
    body, model = Body(robot), robot.model
    data = model.createData()
    leg = body.legs["left"]
    ankle = leg.middle_joint() + 1
    joint = model.joints[model.getJointId(leg.joints[ankle])]
    sole = model.getFrameId(robot.surfaces["left_sole"].frame)
    pitches = []
    for limit in (model.lowerPositionLimit, model.upperPositionLimit):
        q = robot.q_ref.copy()
        q[joint.idx_q] = limit[joint.idx_q]
        pin.framesForwardKinematics(model, data, q)
        pitches.append(data.oMf[sole].rotation[2, 0])  # z of the sole's x axis: toe up > 0
    q = robot.q_ref.copy()
    q[joint.idx_q] = (model.lowerPositionLimit, model.upperPositionLimit)[
        int(np.argmax(pitches))][joint.idx_q]
    pin.framesForwardKinematics(model, data, robot.q_ref)
    reference = data.oMf[sole].rotation.copy()
    ids = [model.getJointId(j) for j in leg.joints[:ankle + 1]]
    origins = np.array([data.oMi[j].translation for j in ids])
    pin.framesForwardKinematics(model, data, q)
    toe_up = np.arccos(np.clip((np.trace(reference.T @ data.oMf[sole].rotation) - 1) / 2, -1, 1))
    shank = origins[-2] - origins[-1]
    lean = np.arctan2(shank[0], shank[2]) + toe_up
    straight = np.linalg.norm(np.diff(origins, axis=0), axis=1).sum()
    assert body.forward_reach("left") == pytest.approx(straight * np.sin(min(lean, np.pi / 2)),
                                                       rel=1e-9)
    assert body.forward_reach("left") < straight


def _trunk_gravity_overload(robot) -> dict[str, float]:
    """Actuated joints whose subtree carries no foot (their static torque is the gravity
    torque g_j(q_ref) alone, whatever the contact forces) and whose |g_j| exceeds the
    effort: joint name -> |g_j| / effort."""
    model = robot.model
    g = pin.computeGeneralizedGravity(model, model.createData(), robot.q_ref)
    feet = {model.frames[model.getFrameId(robot.frames[side])].parentJoint
            for side in ("left_foot", "right_foot")}
    overload = {}
    for k, name in enumerate(robot.actuated_joint_names):
        joint = model.getJointId(name)
        if feet & set(model.subtrees[joint]):
            continue
        ratio = abs(g[model.joints[joint].idx_v]) / robot.effort_limit[k]
        if ratio > 1.0:
            overload[name] = ratio
    return overload


@pytest.mark.parametrize("name", HUMANOIDS)
def test_only_simple_humanoid_cannot_hold_its_trunk(name):
    """docs/scenarios.md, what does not run: simple_humanoid's WAIST_P needs 42.1 N·m to
    hold its upper body at q_ref, above its 30 N·m effort; every other humanoid holds its
    trunk and arms within their efforts."""
    overload = _trunk_gravity_overload(load_robot(name))
    if name == "simple_humanoid":
        assert set(overload) == {"WAIST_P"} and overload["WAIST_P"] == pytest.approx(42.1 / 30, abs=0.01)
    else:
        assert overload == {}
