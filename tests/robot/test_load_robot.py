"""load_robot on a URDF path and a TOML file: defaults measured on the model, the source
that rebuilds a robot, and the ValueErrors of bad descriptions."""

from __future__ import annotations

import copy
import json

import numpy as np
import pinocchio as pin
import pytest
from urdf_samples import FEET, FOOT_BOX, FOOT_BOX_CENTRE, SOLE, STANDING_PELVIS_HEIGHT, biped_urdf

from dynstack.robot import CATALOGUE, load_robot, robots_folder


@pytest.fixture
def biped(tmp_path):
    path = tmp_path / "box_biped.urdf"
    path.write_text(biped_urdf())
    return path


def _world_points(robot, surface):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q_ref)
    placement = data.oMf[robot.model.getFrameId(surface.frame)]
    return surface.points @ placement.rotation.T + placement.translation, placement


def test_a_urdf_path_gets_a_free_flyer_soles_from_its_collision_boxes_and_stands(biped):
    robot = load_robot(biped, frames=FEET)
    assert robot.has_free_flyer and (robot.nq, robot.nv) == (13, 12)
    assert robot.name == "box_biped" and robot.urdf_path == biped
    half = SOLE["half_width"]
    expected = [[SOLE["forward"], half, SOLE["height"]], [SOLE["forward"], -half, SOLE["height"]],
                [-SOLE["backward"], -half, SOLE["height"]], [-SOLE["backward"], half, SOLE["height"]]]
    # the box's own extent (coal), independently of the loader's vertex reading
    import coal
    box = coal.Box(*FOOT_BOX)
    box.computeLocalAABB()
    np.testing.assert_allclose(np.asarray(box.aabb_local.min_) + FOOT_BOX_CENTRE,
                               [-SOLE["backward"], -half, SOLE["height"]], atol=1e-12)
    for side in ("left", "right"):
        sole = robot.surfaces[f"{side}_sole"]
        assert sole.frame == FEET[f"{side}_foot"]
        np.testing.assert_allclose(sole.points, expected, atol=1e-12)
        np.testing.assert_allclose(sole.normal_in_frame, [0.0, 0.0, 1.0])
        points, placement = _world_points(robot, sole)
        np.testing.assert_allclose(points[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(placement.rotation, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(robot.q_ref[:3], [0.0, 0.0, STANDING_PELVIS_HEIGHT], atol=1e-12)


def test_the_visual_geometry_is_the_fallback_and_collision_comes_first(tmp_path):
    visual = tmp_path / "visual.urdf"
    visual.write_text(biped_urdf("visual"))
    both = tmp_path / "both.urdf"
    both.write_text(biped_urdf("both"))
    for path in (visual, both):  # "both" has a smaller visual box: the collision one wins
        sole = load_robot(path, frames=FEET).surfaces["left_sole"]
        np.testing.assert_allclose(np.ptp(sole.points, axis=0),
                                   [FOOT_BOX[0], FOOT_BOX[1], 0.0], atol=1e-12)


def test_a_world_root_is_fixed_and_free_flyer_overrides_it(tmp_path):
    path = tmp_path / "fixed.urdf"
    path.write_text(biped_urdf(root_world=True))
    fixed = load_robot(path)
    assert not fixed.has_free_flyer and fixed.nq == fixed.nv == fixed.na == 6
    assert fixed.surfaces == {}
    np.testing.assert_array_equal(fixed.q_ref, np.zeros(6))
    floating = load_robot(path, free_flyer=True, frames=FEET)
    assert floating.has_free_flyer


def test_the_source_is_json_and_rebuilds_the_same_robot(biped):
    rng = np.random.default_rng(4)
    q_ref = pin.neutral(pin.buildModelFromUrdf(str(biped), pin.JointModelFreeFlyer()))
    q_ref[7:] = [0.2, -0.4, 0.2, 0.2, -0.4, 0.2]
    robots = [
        load_robot(biped, frames=FEET, q_ref=q_ref, name="mine",
                   added_frames={"l_toe": ("l_foot", rng.normal(size=3))},
                   surfaces={"left_toe": ("l_toe", np.zeros((1, 3)), np.array([0, 0, 1.0]))}),
        load_robot("talos", posture={"arm_left_4_joint": -0.6}),
        load_robot("ur5"),
    ]
    for robot in robots:
        source = json.loads(json.dumps(robot.source))
        assert source == robot.source
        again = load_robot(source.pop("robot"), **source)
        assert (again.name, again.nq, again.nv, again.frames) == (robot.name, robot.nq,
                                                                  robot.nv, robot.frames)
        np.testing.assert_array_equal(again.q_ref, robot.q_ref)
        assert list(again.surfaces) == list(robot.surfaces)
        for name, surface in robot.surfaces.items():
            np.testing.assert_array_equal(again.surfaces[name].points, surface.points)
        assert [f.name for f in again.model.frames] == [f.name for f in robot.model.frames]
    assert robots[1].source == {"robot": "talos", "posture": {"arm_left_4_joint": -0.6}}
    assert robots[0].source["robot"] == str(biped)
    assert robots[0].q_ref[7 + 1] == -0.4  # the joints of an array q_ref are kept


def test_a_toml_file_holds_the_same_keywords(tmp_path, biped):
    (tmp_path / "robot.toml").write_text(
        'urdf = "box_biped.urdf"\nname = "toml_biped"\n'
        "[frames]\nleft_foot = \"l_foot\"\nright_foot = \"r_foot\"\nwaist = \"pelvis\"\n"
        "[posture]\nl_knee = -0.3\nr_knee = -0.3\n"
        "[surfaces.pelvis_back]\nframe = \"pelvis\"\npoints = [[-0.1, 0, 0]]\n"
        "normal = [-1, 0, 0]\n")
    from_toml = load_robot(tmp_path / "robot.toml")
    from_python = load_robot(biped, name="toml_biped", posture={"l_knee": -0.3, "r_knee": -0.3},
                             frames={**FEET, "waist": "pelvis"},
                             surfaces={"pelvis_back": ("pelvis", [[-0.1, 0, 0]], (-1, 0, 0))})
    np.testing.assert_array_equal(from_toml.q_ref, from_python.q_ref)
    assert from_toml.frames == from_python.frames and from_toml.name == "toml_biped"
    assert list(from_toml.surfaces) == ["left_sole", "right_sole", "pelvis_back"]
    assert from_toml.source == {"robot": str(tmp_path / "robot.toml")}
    # a TOML over a catalogue robot, with a keyword of the call on top
    (tmp_path / "talos.toml").write_text('robot = "talos"\n[posture]\narm_left_4_joint = -0.6\n')
    talos = load_robot(tmp_path / "talos.toml", name="talos_bent")
    reference = load_robot("talos", posture={"arm_left_4_joint": -0.6})
    np.testing.assert_array_equal(talos.q_ref, reference.q_ref)
    assert talos.name == "talos_bent"


def test_an_srdf_configuration_by_name_on_a_robot_outside_the_catalogue():
    folder = robots_folder() / "alexander_description"
    robot = load_robot(folder / "urdf" / "alexander_v1.lowerBodyOnly.urdf",
                       srdf=folder / "srdf" / "alexander.srdf", q_ref="default",
                       frames={"left_foot": "LEFT_FOOT", "right_foot": "RIGHT_FOOT"})
    model = pin.buildModelFromUrdf(str(folder / "urdf" / "alexander_v1.lowerBodyOnly.urdf"),
                                   pin.JointModelFreeFlyer())
    pin.loadReferenceConfigurations(model, str(folder / "srdf" / "alexander.srdf"), False)
    np.testing.assert_array_equal(robot.q_ref[7:], model.referenceConfigurations["default"][7:])
    # the URDF has visual meshes only: the sole is the foot mesh's bottom, on the ground
    sole = robot.surfaces["left_sole"]
    points, _ = _world_points(robot, sole)
    np.testing.assert_allclose(points[:, 2], 0.0, atol=1e-9)
    assert 0.15 < np.ptp(sole.points[:, 0]) < 0.25 and 0.06 < np.ptp(sole.points[:, 1]) < 0.12
    assert robot.package_dirs == [str(robots_folder().parent.parent)]


def _raises(match, *args, **keywords):
    with pytest.raises(ValueError, match=match) as error:
        load_robot(*args, **keywords)
    return str(error.value)


def test_bad_descriptions_raise_naming_the_culprit(tmp_path, biped):
    _raises(r"robot file not found: .*missing\.urdf", tmp_path / "missing.urdf")
    _raises("unknown robot 'atlas'", "atlas")
    _raises("unknown load_robot keyword.*feet", biped, feet=FEET)
    message = _raises(r"frames\['left_foot'\]: unknown frame 'l_fot'", biped,
                      frames={"left_foot": "l_fot", "right_foot": "r_foot"})
    assert "l_foot" in message  # a close match
    _raises("frames must name right_foot for a free-flyer robot", biped,
            frames={"left_foot": "l_foot"})
    _raises("posture: unknown joint 'l_kne'.*l_knee", biped, frames=FEET, posture={"l_kne": 0})
    _raises("q_ref 'half_sitting' names an SRDF configuration", biped, frames=FEET,
            q_ref="half_sitting")
    _raises(r"q_ref has shape \(3,\)", biped, frames=FEET, q_ref=[0, 0, 0])
    _raises("SRDF file not found", biped, frames=FEET, srdf="nowhere.srdf", q_ref="x")
    bare = tmp_path / "bare.urdf"
    bare.write_text(biped_urdf("none"))
    _raises(r"left_foot \(frame 'l_foot'\): no usable sole, its body has no", bare, frames=FEET)
    narrow = tmp_path / "narrow.urdf"
    narrow.write_text(biped_urdf(foot_box=(0.2, 0.01, 0.04)))
    _raises(r"left_foot \(frame 'l_foot'\): no usable sole.*expected at least 0.02 m", narrow,
            frames=FEET)
    loop = tmp_path / "loop.urdf"
    loop.write_text(biped_urdf(extra='  <joint name="tie" type="fixed"><parent link="l_foot"/>'
                                     '<child link="r_foot"/></joint>\n'))
    _raises("closed kinematic loop.*'r_foot' is the child of joints r_ankle, tie", loop)
    odd = tmp_path / "odd.urdf"
    odd.write_text(biped_urdf(extra='  <link name="ball"/><joint name="neck" type="ball">'
                                    '<parent link="pelvis"/><child link="ball"/></joint>\n'))
    _raises("joint 'neck' has the unsupported type 'ball'", odd)
    toml = tmp_path / "bad.toml"
    toml.write_text('urdf = "box_biped.urdf"\nfeet = 1\n')
    _raises("unknown key.*feet", toml)


def test_a_failed_load_changes_nothing():
    before = copy.deepcopy(CATALOGUE["talos"])
    reference = load_robot("talos")
    with pytest.raises(ValueError, match="unknown frame"):
        load_robot("talos", frames={"left_foot": "nowhere", "right_foot": "right_sole_link"})
    with pytest.raises(ValueError, match="unknown joint"):
        load_robot("talos", locked_joints=["nowhere"])
    assert repr(CATALOGUE["talos"]) == repr(before)
    np.testing.assert_array_equal(load_robot("talos").q_ref, reference.q_ref)



def test_a_package_uri_resolves_through_package_dirs(tmp_path):
    share = robots_folder().parent.parent
    uri = "package://example-robot-data/robots/alexander_description"
    (tmp_path / "alexander.toml").write_text(
        f'urdf = "{uri}/urdf/alexander_v1.lowerBodyOnly.urdf"\n'
        f'srdf = "{uri}/srdf/alexander.srdf"\nq_ref = "default"\n'
        f'package_dirs = ["{share}"]\n'
        '[frames]\nleft_foot = "LEFT_FOOT"\nright_foot = "RIGHT_FOOT"\n')
    robot = load_robot(tmp_path / "alexander.toml")
    assert robot.urdf_path == share / uri.removeprefix("package://") / "urdf" / \
        "alexander_v1.lowerBodyOnly.urdf"
    assert robot.package_dirs == [str(share)]
    with pytest.raises(ValueError, match="URDF package://example-robot-data/.* not found in "
                                         "package_dirs"):
        load_robot(tmp_path / "alexander.toml", package_dirs=[str(tmp_path)])
