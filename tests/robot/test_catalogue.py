"""The robot catalogue: every entry loads, stands flat, and describes itself consistently."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynstack.robot import ContactSurface, load_robot, package_dirs, robot_names, robots_folder

HUMANOIDS = ["talos", "romeo", "g1", "icub", "simple_humanoid"]
ROLES = {"left_foot", "right_foot", "left_hand", "right_hand", "waist", "chest", "head",
         "camera"}


def test_catalogue_lists_the_humanoids_and_the_arm():
    assert robot_names() == HUMANOIDS + ["ur5"]


def test_unknown_robot_raises_listing_the_known_ones():
    with pytest.raises(ValueError, match="unknown robot 'atlas'") as error:
        load_robot("atlas")
    for name in robot_names():
        assert name in str(error.value)


def test_robots_folder_and_package_dirs_resolve_the_urdf_package_uris(robots):
    assert (robots_folder() / "talos_data" / "robots" / "talos_reduced.urdf").is_file()
    robot = robots("talos")
    assert robot.package_dirs == package_dirs()
    text = robot.urdf_path.read_text()
    uri = text[text.index("package://"):].split('"')[0]
    relative = uri.removeprefix("package://")
    assert any((Path(folder) / relative).is_file()
               for folder in robot.package_dirs), uri


@pytest.mark.parametrize("name", HUMANOIDS)
def test_humanoid_structure(robots, name):
    robot = robots(name)
    assert robot.has_free_flyer
    assert (robot.nq, robot.na) == (robot.nv + 1, robot.nv - 6)
    assert set(robot.frames) == ROLES
    assert {"left_sole", "right_sole", "left_hand", "right_hand"} <= set(robot.surfaces)
    for role in robot.frames.values():
        assert robot.model.existFrame(role)
    assert robot.mass > 10.0
    np.testing.assert_allclose(robot.gravity, [0.0, 0.0, -9.81])


@pytest.mark.parametrize("name", HUMANOIDS + ["ur5"])
def test_limits_have_one_entry_per_actuated_joint_and_contain_q_ref(robots, name):
    robot = robots(name)
    for limit in (robot.lower_position_limit, robot.upper_position_limit,
                  robot.velocity_limit, robot.effort_limit):
        assert limit.shape == (robot.na,)
    assert len(robot.actuated_joint_names) == robot.na
    assert "root_joint" not in robot.actuated_joint_names
    assert np.all(robot.lower_position_limit < robot.upper_position_limit)
    assert np.all(robot.velocity_limit > 0) and np.all(robot.effort_limit > 0)
    joints = robot.q_ref[robot.nq - robot.na:]
    assert np.all(joints >= robot.lower_position_limit)
    assert np.all(joints <= robot.upper_position_limit)


def test_actuated_joint_names_follow_velocity_order(robots):
    robot = robots("talos")
    model = robot.model
    indices = [model.joints[model.getJointId(name)].idx_v for name in robot.actuated_joint_names]
    assert indices == list(range(6, robot.nv))


@pytest.mark.parametrize("name", HUMANOIDS)
def test_q_ref_stands_with_both_soles_flat_on_the_ground(robots, name):
    robot = robots(name)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_ref)
    for role in ("left_foot", "right_foot"):
        sole = data.oMf[robot.model.getFrameId(robot.frames[role])]
        assert np.linalg.norm(sole.rotation[:, 2] - [0.0, 0.0, 1.0]) < 1e-3, role
        assert abs(sole.translation[2]) < 1e-4, role
    assert abs(np.linalg.norm(robot.q_ref[3:7]) - 1.0) < 1e-12
    # the COM is above the feet, between the soles
    left, right = (data.oMf[robot.model.getFrameId(robot.frames[r])].translation
                   for r in ("left_foot", "right_foot"))
    com = pin.centerOfMass(robot.model, data, robot.q_ref)
    assert com[2] > 0.3
    assert right[1] < com[1] < left[1]


@pytest.mark.parametrize("name", HUMANOIDS)
def test_sole_corners_lie_on_the_ground_and_hand_surfaces_face_along_the_forearm(robots, name):
    robot = robots(name)
    robot.update(robot.q_ref, np.zeros(robot.nv))
    for side in ("left", "right"):
        sole = robot.surfaces[f"{side}_sole"]
        placement = robot.placement(sole.frame)
        corners = (placement.rotation @ sole.points.T).T + placement.translation
        np.testing.assert_allclose(corners[:, 2], 0.0, atol=2e-4)
        extent = np.ptp(sole.points, axis=0)
        assert 0.1 < extent[0] < 0.3 and 0.04 < extent[1] < 0.2
        hand = robot.surfaces[f"{side}_hand"]
        assert hand.frame == robot.frames[f"{side}_hand"]
        np.testing.assert_allclose(np.ptp(hand.points, axis=0) @ np.ones(3), 0.09)
        np.testing.assert_allclose(hand.points @ hand.normal_in_frame, 0.0, atol=1e-15)
        normal_in_world = robot.placement(hand.frame).rotation @ hand.normal_in_frame
        assert normal_in_world[2] < -0.2  # arms hang: the palm pushes down onto a table


@pytest.mark.parametrize("name", HUMANOIDS)
def test_camera_is_an_optical_frame_looking_forward(robots, name):
    robot = robots(name)
    robot.update(robot.q_ref, np.zeros(robot.nv))
    rotation = robot.placement(robot.frames["camera"]).rotation
    assert rotation[:, 2] @ [1.0, 0.0, 0.0] > 0.99  # z forward
    assert rotation[:, 1] @ [0.0, 0.0, -1.0] > 0.99  # y down


def test_ur5_is_a_fixed_base_arm_without_contact_surfaces(robots):
    robot = robots("ur5")
    assert not robot.has_free_flyer
    assert robot.nq == robot.nv == robot.na == 6
    assert robot.surfaces == {}
    assert robot.frames["tool"] == "tool0"
    np.testing.assert_allclose(robot.q_ref, [0, -np.pi / 2, np.pi / 2, -np.pi / 2, -np.pi / 2, 0])
    q = np.array([0.3, -1.0, 1.2, -0.4, 0.8, 0.1])
    v = np.array([0.5, -0.2, 0.3, 1.0, -0.7, 0.4])
    robot.update(q, v)
    reference = robot.model.createData()
    np.testing.assert_allclose(robot.J_com, pin.jacobianCenterOfMass(robot.model, reference, q),
                               atol=1e-12)
    np.testing.assert_allclose(robot.b, pin.rnea(robot.model, reference, q, v, np.zeros(6)),
                               atol=1e-10)
    assert robot.jacobian("tool0").shape == (6, 6)


def test_unknown_frame_raises_with_close_matches(robots):
    robot = robots("talos")
    with pytest.raises(ValueError, match="unknown frame 'left_sole' for talos") as error:
        robot.jacobian("left_sole")
    assert "left_sole_link" in str(error.value)
    with pytest.raises(ValueError, match="unknown frame"):
        robot.register_frame("gripper_left_bse_link")


def test_contact_surface_validates_its_geometry():
    with pytest.raises(ValueError, match=r"expected \(k, 3\)"):
        ContactSurface("s", "f", np.zeros((4, 2)))
    with pytest.raises(ValueError, match="unit"):
        ContactSurface("s", "f", np.zeros((4, 3)), (0.0, 0.0, 2.0))
    surface = ContactSurface("s", "f", np.zeros((4, 3)))
    with pytest.raises(ValueError):
        surface.points[0, 0] = 1.0


def test_state_after_loading_is_q_ref_at_rest(robots):
    robot = load_robot("g1")
    np.testing.assert_array_equal(robot.q, robot.q_ref)
    np.testing.assert_array_equal(robot.v, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.com_velocity, 0.0)


@pytest.mark.parametrize("name", HUMANOIDS + ["ur5"])
def test_inertia_is_positive_definite_at_q_ref(robots, name):
    robot = robots(name)
    robot.update(robot.q_ref, np.zeros(robot.nv))
    assert np.linalg.eigvalsh(robot.A).min() > 1e-5
