"""A URDF robot with a continuous joint (a wheel: nq = 2, nv = 1 in Pinocchio, a hinge
angle in MuJoCo) through build_mujoco_model and the replay, end to end from the URDF.

Skipped while ``Robot`` refuses joints whose nq ≠ nv (the Robot's own work); the
state map itself is tested without a Robot in test_mujoco_state.py.
"""

import base64
import re

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from scipy.spatial.transform import Rotation

mujoco = pytest.importorskip("mujoco")

from dynstack.log import Log  # noqa: E402
from dynstack.replay import build_replay  # noqa: E402
from dynstack.robot import Robot  # noqa: E402
from dynstack.sim.mujoco import build_mujoco_model  # noqa: E402
from dynstack.sim.visuals import visual_model  # noqa: E402

URDF = """<?xml version="1.0"?>
<robot name="wheeled">
  <link name="trunk">
    <inertial><origin xyz="0 0 0.05"/><mass value="8.0"/>
      <inertia ixx="0.2" ixy="0.01" ixz="0" iyy="0.3" iyz="0.02" izz="0.25"/></inertial>
    <visual><geometry><box size="0.4 0.3 0.2"/></geometry></visual>
  </link>
  <link name="wheel">
    <inertial><origin xyz="0 0.01 0"/><mass value="1.5"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.01"/></inertial>
    <visual><origin rpy="1.5708 0 0"/><geometry><cylinder radius="0.1" length="0.04"/></geometry></visual>
  </link>
  <link name="arm">
    <inertial><origin xyz="0.1 0 0"/><mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.004" iyz="0" izz="0.004"/></inertial>
  </link>
  <joint name="wheel_joint" type="continuous">
    <parent link="trunk"/><child link="wheel"/>
    <origin xyz="0.1 0.2 -0.1" rpy="0 0.2 0"/><axis xyz="0 1 0"/>
    <limit effort="20" velocity="10"/>
  </joint>
  <joint name="arm_joint" type="revolute">
    <parent link="trunk"/><child link="arm"/>
    <origin xyz="0.2 0 0.1" rpy="0.1 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/>
  </joint>
</robot>
"""


@pytest.fixture(scope="module")
def wheeled(tmp_path_factory):
    path = tmp_path_factory.mktemp("wheeled") / "wheeled.urdf"
    path.write_text(URDF)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    assert model.nq == model.nv + 2  # the free flyer's quaternion and the wheel's (cos, sin)
    q_ref = pin.neutral(model)
    q_ref[2] = 1.0
    try:
        robot = Robot("wheeled", model, q_ref, {}, {})
    except ValueError as error:
        pytest.skip(f"Robot refuses nq != nv joints: {error}")
    robot.urdf_path, robot.package_dirs = path, []
    return robot


def test_wheel_in_mujoco_agrees_with_pinocchio(wheeled):
    robot = wheeled
    mj = build_mujoco_model(robot)
    wheel = mj.model.joint("wheel_joint")
    assert mj.model.jnt_type[wheel.id] == mujoco.mjtJoint.mjJNT_HINGE
    assert not mj.model.jnt_limited[wheel.id]
    assert (mj.model.nq, mj.model.nv, mj.model.nu) == (robot.nq - 1, robot.nv, 2)
    rng = np.random.default_rng(0)
    data = robot.model.createData()
    for _ in range(3):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
        v = rng.normal(size=robot.nv)
        A, b = mj.dynamics(q, v)
        np.testing.assert_allclose(A, pin.crba(robot.model, data, q, pin.Convention.WORLD),
                                   atol=1e-12)
        np.testing.assert_allclose(b, pin.nonLinearEffects(robot.model, data, q, v), atol=1e-12)
        angle = mj.data.qpos[mj.model.jnt_qposadr[wheel.id]]
        index = robot.model.joints[robot.model.getJointId("wheel_joint")].idx_q
        np.testing.assert_allclose([np.cos(angle), np.sin(angle)], q[index : index + 2],
                                   atol=1e-15)


def _animation_tracks(page: str) -> dict:
    """{node path: {track name: [values by frame]}} of the page's meshcat animation."""
    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    for text in re.findall(r'"([A-Za-z0-9+/=]+)"', block):
        command = umsgpack.unpackb(base64.b64decode(text))
        if command["type"] == "set_animation":
            return {a["path"]: {t["name"]: [key["value"] for key in t["keys"]]
                                for t in a["clip"]["tracks"]} for a in command["animations"]}
    raise AssertionError("no animation in the page")


def test_wheel_replays(wheeled):
    """The replay's animation keys of the wheel's visual are its orientations by
    Pinocchio's geometry placements at the logged (cos, sin)."""
    robot = wheeled
    index = robot.model.joints[robot.model.getJointId("wheel_joint")].idx_q
    log = Log({"robot": robot.name})
    qs = []
    for k in range(3):
        q = robot.q_ref.copy()
        q[index : index + 2] = np.cos(0.7 * k), np.sin(0.7 * k)
        qs.append(q)
        log.append(t=0.04 * k, q=q, com=np.zeros(3))
    tracks = _animation_tracks(build_replay(log.finish(), robot=robot).static_html())
    quaternions = next(v[".quaternion"] for path, v in tracks.items() if path.endswith("/wheel_0"))
    geometry = visual_model(robot)
    data, geometry_data = robot.model.createData(), geometry.createData()
    wheel = geometry.getGeometryId("wheel_0")
    for q, quaternion in zip(qs, quaternions):
        pin.forwardKinematics(robot.model, data, q)
        pin.updateGeometryPlacements(robot.model, data, geometry, geometry_data)
        np.testing.assert_allclose(Rotation.from_quat(quaternion).as_matrix(),
                                   geometry_data.oMg[wheel].rotation, atol=1e-6)
