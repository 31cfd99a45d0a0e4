"""build_mujoco_model on the catalogue's humanoids (talos, g1 with its added sole frames,
romeo with its 24 locked hand joints and .dae meshes, icub with its point-mass links,
simple_humanoid with its replaced joint limits): MuJoCo's own parse of the URDF
against the Pinocchio model the controller uses: joints, masses, frames (sites), the
joint-space inertia and bias, forward dynamics under random torques, the contact boxes,
and the visual meshes handed over from Pinocchio's geometry model."""

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from dynstack.robot import load_robot
from dynstack.sim.environment import Environment, EnvironmentBox
from dynstack.sim.mujoco import build_mujoco_model

ROBOTS = ("talos", "g1", "romeo", "icub", "simple_humanoid")


@pytest.fixture(scope="module", params=ROBOTS)
def built(request):
    robot = load_robot(request.param)
    return robot, build_mujoco_model(robot)


def _random_state(robot, rng, height=None):
    model = robot.model
    lower = np.clip(model.lowerPositionLimit, -3.0, 3.0)
    upper = np.clip(model.upperPositionLimit, -3.0, 3.0)
    q = pin.randomConfiguration(model, lower, upper)
    q[:3] = rng.normal(size=3)
    if height is not None:
        q[2] = height
    return q, rng.normal(size=robot.nv)


def test_joints_actuators_and_masses(built):
    robot, mj = built
    model = mj.model
    assert (model.nv, model.nu) == (robot.nv, robot.na)
    assert model.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert sorted(model.joint(j).name for j in range(model.njnt)) == sorted(robot.model.names[1:])
    assert np.isclose(model.body_mass.sum(), robot.mass, rtol=1e-12)
    # τ[k] drives the dof k + 6 of Pinocchio's velocity order, bounded by its effort
    T = mj.state_map.velocity_map(robot.q_ref)
    dofs = model.actuator_trnid[mj.actuator_index, 0]
    for k, joint in enumerate(dofs):
        column = np.flatnonzero(T[model.jnt_dofadr[joint]])
        assert column.tolist() == [6 + k]
        assert robot.actuated_joint_names[k] == model.joint(joint).name
    np.testing.assert_allclose(model.actuator_ctrlrange[mj.actuator_index, 1], robot.effort_limit)
    for k, name in enumerate(robot.actuated_joint_names):
        np.testing.assert_allclose(model.jnt_range[model.joint(name).id],
                                   [robot.lower_position_limit[k], robot.upper_position_limit[k]])
    assert not model.dof_damping.any() and not model.dof_armature.any()
    assert not model.dof_frictionloss.any()


def test_frames_are_sites_at_pinocchio_placements(built):
    """Every frame the Robot names (roles, surfaces, added frames such as g1's soles and
    camera, romeo's grippers beyond its locked hand joints) at random states."""
    robot, mj = built
    model, data = robot.model, robot.model.createData()
    frames = sorted(set(robot.frames.values()) | {s.frame for s in robot.surfaces.values()})
    rng = np.random.default_rng(0)
    for _ in range(3):
        q, v = _random_state(robot, rng)
        mj.set_state(q, v)
        pin.framesForwardKinematics(model, data, q)
        for name in frames:
            site = mj.model.site(name).id
            placement = data.oMf[model.getFrameId(name)]
            np.testing.assert_allclose(mj.data.site_xpos[site], placement.translation, atol=1e-9)
            np.testing.assert_allclose(mj.data.site_xmat[site].reshape(3, 3), placement.rotation,
                                       atol=1e-9)


def test_inertia_bias_and_forward_dynamics_agree(built):
    robot, mj = built
    rng = np.random.default_rng(1)
    data = robot.model.createData()
    for _ in range(3):
        q, v = _random_state(robot, rng, height=5.0)  # in the air: no contact
        A, b = mj.dynamics(q, v)
        robot.update(q, v)
        assert np.abs(A - robot.A).max() <= 1e-6 * np.abs(robot.A).max()
        assert np.linalg.norm(b - robot.b) <= 1e-6 * np.linalg.norm(robot.b)
        effort = np.where(np.isfinite(robot.effort_limit), robot.effort_limit, 10.0)
        tau = rng.uniform(-0.5, 0.5, size=robot.na) * effort
        mj.apply_torque(tau)
        mujoco.mj_forward(mj.model, mj.data)
        assert mj.data.ncon == 0
        T = mj.state_map.velocity_map(q)
        qdd = np.linalg.solve(T, mj.data.qacc - mj.state_map.velocity_map_drift(q, v))
        qdd_pin = pin.aba(robot.model, data, q, v, np.concatenate([np.zeros(6), tau]))
        assert np.linalg.norm(qdd - qdd_pin) <= 1e-6 * np.linalg.norm(qdd_pin)


def test_surface_boxes_lie_on_the_surfaces(built):
    """One face of each box is centred on its surface, normal to it; at q_ref the sole
    boxes' bottoms lie ``sink`` below the soles, on the ground."""
    robot, mj = built
    mj.set_state(robot.q_ref, np.zeros(robot.nv))
    robot.update(robot.q_ref, np.zeros(robot.nv))
    for name, surface in robot.surfaces.items():
        geom = mj.surface_geoms[name]
        axis = mj.data.geom_xmat[geom].reshape(3, 3)[:, 2]
        placement = robot.placement(surface.frame)
        assert abs(abs(axis @ (placement.rotation @ surface.normal_in_frame)) - 1.0) < 1e-12
        half_height = mj.model.geom_size[geom][2]
        faces = [mj.data.geom_xpos[geom] + sign * half_height * axis for sign in (1, -1)]
        centre = placement.act(surface.points.mean(axis=0))
        assert min(np.linalg.norm(face - centre) for face in faces) < 1e-9
    for side in ("left_foot", "right_foot"):
        sole = next(s for s in robot.surfaces.values() if s.frame == robot.frames[side])
        centre = robot.placement(sole.frame).act(sole.points.mean(axis=0))
        assert abs(centre[2]) < 1e-6  # the catalogue's soles on the ground at q_ref
        geom = mj.surface_geoms[sole.name]
        bottom = mj.data.geom_xpos[geom][2] - mj.model.geom_size[geom][2]
        assert np.isclose(bottom, centre[2] - mj.settings.sink, atol=1e-8)  # icub: 4e-7 rad tilt


def test_environment_is_what_is_declared():
    robot = load_robot("talos")
    table = EnvironmentBox("table", (0.5, 0.4, 0.3), (0.2, 0.2, 0.3))
    mj = build_mujoco_model(robot, environment=Environment(floor=False, boxes=(table,)))
    assert set(mj.environment_geoms) == {"table"}
    geom = mj.environment_geoms["table"]
    np.testing.assert_allclose(mj.model.geom_size[geom], table.half_sizes)
    np.testing.assert_allclose(mj.data.geom_xpos[geom], table.centre)
    with pytest.raises(ValueError, match="half_sizes"):
        EnvironmentBox("table", (0, 0, 0), (0.1, -0.1, 0.1))


def test_romeo_visual_meshes_from_pinocchio_geometry():
    """romeo's visual meshes are .dae files, which MuJoCo cannot read: their vertices
    and triangles come from Pinocchio's geometry model, placed as Pinocchio places
    them (the world bounding box of each mesh), and weigh nothing."""
    robot = load_robot("romeo")
    mj = build_mujoco_model(robot, visuals=True)
    geometry = pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL,
                                     package_dirs=robot.package_dirs)
    assert any(obj.meshPath.endswith(".dae") for obj in geometry.geometryObjects)
    assert np.isclose(mj.model.body_mass.sum(), robot.mass, rtol=1e-12)
    data = robot.model.createData()
    geometry_data = geometry.createData()
    pin.forwardKinematics(robot.model, data, robot.q_ref)
    pin.updateGeometryPlacements(robot.model, data, geometry, geometry_data)
    model = mj.model
    meshes = 0
    for k, obj in enumerate(geometry.geometryObjects):
        geom = model.geom(f"visual_{k}_{obj.name}").id
        assert model.geom_contype[geom] == 0 and model.geom_conaffinity[geom] == 0
        if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        meshes += 1
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start : start + count]
        world = mj.data.geom_xpos[geom] + local @ mj.data.geom_xmat[geom].reshape(3, 3).T
        expected = np.asarray(obj.geometry.vertices()) @ geometry_data.oMg[k].rotation.T + \
            geometry_data.oMg[k].translation
        np.testing.assert_allclose(world.min(axis=0), expected.min(axis=0), atol=1e-5)
        np.testing.assert_allclose(world.max(axis=0), expected.max(axis=0), atol=1e-5)
    assert meshes >= 20


def test_an_unstable_step_raises(tmp_path, monkeypatch):
    """MuJoCo resets a state it finds unstable and goes on; the step says so instead."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to ./MUJOCO_LOG.TXT
    robot = load_robot("talos")
    mj = build_mujoco_model(robot)
    for _ in range(3):
        mj.step()  # at rest on the floor: fine
    mj.data.qvel[10] = 1e12
    with pytest.raises(FloatingPointError, match=r"BADQVEL .*t = 0\.003 s"):
        mj.step()  # the time of the step that failed, not that of the reset state
    assert mj.data.time < 0.003  # MuJoCo went on from its reset state
    mj.set_state(robot.q_ref, np.zeros(robot.nv))  # clears the warning
    mj.step()
    with pytest.raises(ValueError, match="tau has shape"):
        mj.apply_torque(np.zeros(robot.na + 1))
