"""A user's robot that is not in the catalogue, in MuJoCo and in the 3D replay.

The Talos URDF is copied to a folder of its own with its mesh URIs rewritten: the arms,
gripper, head and torso as ``package://my_humanoid/...`` of a package in another folder
(given by ``package_dirs``), the legs as paths relative to the URDF. The Robot is built
with its constructor (``Robot(name, model, q_ref, frames, surfaces)``) and its
``urdf_path``/``package_dirs``. It builds in MuJoCo, MuJoCo's dynamics agree with
Pinocchio's, it stands under RED torques in MuJoCo, and its replay page embeds the
meshes of its own folders.
"""

import base64
import re

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

mujoco = pytest.importorskip("mujoco")

from dynstack.replay import build_replay, write_replay
from dynstack.robot import Robot, load_robot
from dynstack.scenarios import make
from dynstack.sim.mujoco import build_mujoco_model, mujoco_summary, run_in_mujoco
from dynstack.sim.visuals import visual_model

PREFIX = "package://example-robot-data/robots/talos_data/meshes/"
DURATION = 0.3  # s of MuJoCo


@pytest.fixture(scope="module")
def user_robot(tmp_path_factory):
    talos = load_robot("talos")
    meshes = talos.urdf_path.parent.parent / "meshes"
    root = tmp_path_factory.mktemp("user")
    package = root / "elsewhere" / "my_humanoid"
    package.mkdir(parents=True)
    (package / "meshes").symlink_to(meshes)
    robot_dir = root / "robot"
    robot_dir.mkdir()
    (robot_dir / "meshes").symlink_to(meshes)
    text = talos.urdf_path.read_text()
    assert text.count(f"{PREFIX}v2/") > 0
    text = text.replace(f"{PREFIX}v2/", "meshes/v2/").replace(PREFIX, "package://my_humanoid/meshes/")
    assert "example-robot-data" not in text
    urdf = robot_dir / "my_humanoid.urdf"
    urdf.write_text(text)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    robot = Robot("my_humanoid", model, talos.q_ref, talos.frames, talos.surfaces)
    robot.urdf_path, robot.package_dirs = urdf, [str(root / "elsewhere")]
    return robot


def test_meshes_resolve_in_the_users_folders(user_robot):
    geometry = visual_model(user_robot)
    paths = [obj.meshPath for obj in geometry.geometryObjects if obj.meshPath.lower().endswith("stl")]
    root = str(user_robot.urdf_path.parent.parent)
    assert len(paths) >= 40 and all(path.startswith(root) for path in paths)
    assert any("/robot/meshes/v2/" in p for p in paths)
    assert any("/elsewhere/my_humanoid/meshes/" in p for p in paths)


def test_builds_in_mujoco_with_pinocchio_dynamics(user_robot):
    mj = build_mujoco_model(user_robot, visuals=True)
    assert (mj.model.nv, mj.model.nu) == (user_robot.nv, user_robot.na)
    assert np.isclose(mj.model.body_mass.sum(), user_robot.mass, rtol=1e-12)
    rng = np.random.default_rng(0)
    model = user_robot.model
    for _ in range(3):
        q = pin.randomConfiguration(model, np.clip(model.lowerPositionLimit, -3, 3),
                                    np.clip(model.upperPositionLimit, -3, 3))
        v = rng.normal(size=model.nv)
        A, b = mj.dynamics(q, v)
        user_robot.update(q, v)
        assert np.abs(A - user_robot.A).max() <= 1e-6 * np.abs(user_robot.A).max()
        assert np.linalg.norm(b - user_robot.b) <= 1e-6 * np.linalg.norm(user_robot.b)


@pytest.fixture(scope="module")
def standing(user_robot):
    """The waist scenario's first DURATION seconds (standing, then the start of the hands'
    reach), RED, driven in MuJoCo by the controller's torques."""
    scenario = make("waist", robot=user_robot, solver="daqp", duration=DURATION)
    return run_in_mujoco(scenario)


def test_stands_in_mujoco_under_red_torques(standing, user_robot):
    log = standing
    assert log.meta["robot"] == "my_humanoid" and log.meta["formulation"] == "red"
    assert np.all(np.isfinite(log["q"])) and np.all(log["status"] == "OPTIMAL")
    summary = mujoco_summary(log)
    assert summary["base_drop"] <= 0.005
    assert summary["max_slip"] <= 0.001
    assert summary["zmp_cycles"] == len(log) and summary["zmp_error_median"] <= 0.01
    assert np.max(np.abs(log["tau"]) / user_robot.effort_limit) <= 1.0 + 1e-6


def _payload(data):
    """A mesh file's content as meshcat packs it (bytes in a msgpack extension, or text)."""
    return data.data if isinstance(data, umsgpack.Ext) else data


def _commands(page: str) -> list[dict]:
    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    return [umsgpack.unpackb(base64.b64decode(s)) for s in re.findall(r'"([A-Za-z0-9+/=]+)"', block)]


def test_replay_embeds_the_users_meshes(standing, user_robot, tmp_path):
    path = write_replay(standing, tmp_path / "replay.html", robot=user_robot)
    embedded = set()
    for command in _commands(path.read_text()):
        if command.get("type") == "set_object":
            for geometry in command["object"].get("geometries", []):
                if geometry.get("type") == "_meshfile_geometry":
                    embedded.add(_payload(geometry["data"]))
    files = {obj.meshPath for obj in visual_model(user_robot).geometryObjects
             if obj.meshPath.lower().endswith(".stl")}
    assert len(files) >= 20
    for file in files:
        with open(file, "rb") as handle:
            assert handle.read() in embedded, file


def test_replay_needs_a_robot_or_its_source(standing):
    assert standing.meta.get("robot_source") is None  # made by the constructor: no source
    with pytest.raises(ValueError, match="robot_source"):
        build_replay(standing)
    with pytest.raises(ValueError, match="robot 'my_humanoid'.*'talos'"):
        build_replay(standing, robot=load_robot("talos"))
