"""The MuJoCo state map (dynstack.sim.mujoco_state) and the rigid integrator on joints whose
nq ≠ nv: a small tree built here twice, as a Pinocchio model and as a MuJoCo model
(mujoco.MjSpec), with a free flyer, a revolute, a continuous (unbounded revolute), a
spherical and a prismatic joint. The references are the two engines' own kinematics,
velocities, dynamics and position integration, and closed forms."""

from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

mujoco = pytest.importorskip("mujoco")

from dynstack.sim import RigidContactIntegrator
from dynstack.sim.mujoco_model import joint_space_dynamics
from dynstack.sim.mujoco_state import StateMap

# (name, Pinocchio joint, MuJoCo type, axis, parent, placement translation, rpy)
JOINTS = [
    ("root_joint", pin.JointModelFreeFlyer(), "free", None, None, (0, 0, 0), (0, 0, 0)),
    ("hip", pin.JointModelRX(), "hinge", (1, 0, 0), "root_joint", (0.1, 0.2, -0.3), (0.2, 0, 0)),
    ("wheel", pin.JointModelRUBZ(), "hinge", (0, 0, 1), "hip", (0.0, 0.05, -0.4), (0, 0.3, 0)),
    ("ball", pin.JointModelSpherical(), "ball", None, "root_joint", (-0.1, -0.2, 0.25),
     (0, 0, 0.4)),
    ("slider", pin.JointModelPY(), "slide", (0, 1, 0), "ball", (0.3, 0.0, 0.1), (0.1, 0.2, 0.3)),
]


def _inertia(rng):
    mass = rng.uniform(0.5, 3.0)
    lever = rng.normal(scale=0.05, size=3)
    half = rng.uniform(0.02, 0.1, size=3)
    rotation = Rotation.random(random_state=rng).as_matrix()
    diagonal = mass / 3.0 * np.array([half[1] ** 2 + half[2] ** 2, half[0] ** 2 + half[2] ** 2,
                                      half[0] ** 2 + half[1] ** 2])
    return mass, lever, rotation @ np.diag(diagonal) @ rotation.T


@pytest.fixture(scope="module")
def models():
    rng = np.random.default_rng(3)
    model = pin.Model()
    spec = mujoco.MjSpec()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    ids, bodies = {"universe": 0}, {}
    for name, joint, mj_type, axis, parent, translation, rpy in JOINTS:
        placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), np.array(translation, dtype=float))
        mass, lever, rotational = _inertia(rng)
        parent_id = ids[parent] if parent else 0
        ids[name] = model.addJoint(parent_id, joint, placement, name)
        model.appendBodyToJoint(ids[name], pin.Inertia(mass, lever, rotational), pin.SE3.Identity())
        quaternion = pin.Quaternion(placement.rotation)
        body = (bodies[parent] if parent else spec.worldbody).add_body(
            name=name, pos=list(translation), quat=[quaternion.w, quaternion.x, quaternion.y,
                                                    quaternion.z],
            mass=mass, ipos=lever.tolist(), explicitinertial=True,
            fullinertia=[rotational[0, 0], rotational[1, 1], rotational[2, 2],
                         rotational[0, 1], rotational[0, 2], rotational[1, 2]])
        bodies[name] = body
        if mj_type == "free":
            body.add_freejoint(name=name)
        else:
            kind = getattr(mujoco.mjtJoint, f"mjJNT_{mj_type.upper()}")
            body.add_joint(name=name, type=kind, axis=list(axis or (0, 0, 1)))
    mj_model = spec.compile()
    return model, mj_model, StateMap(model, mj_model)


def _state(model, rng):
    q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    return q, rng.normal(size=model.nv)


def test_sizes_differ_and_the_map_round_trips(models):
    model, mj_model, state_map = models
    assert (model.nq, model.nv) == (7 + 1 + 2 + 4 + 1, 6 + 1 + 1 + 3 + 1)
    assert (mj_model.nq, mj_model.nv) == (7 + 1 + 1 + 4 + 1, model.nv)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, v = _state(model, rng)
        qpos, qvel = state_map.from_pinocchio(q, v)
        q2, v2 = state_map.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-14)
        np.testing.assert_allclose(v2, v, atol=1e-14)


def test_kinematics_and_velocities_agree(models):
    """Every body's placement and spatial velocity (local axes), MuJoCo's own forward
    kinematics on the mapped state against Pinocchio's."""
    model, mj_model, state_map = models
    data, mj_data = model.createData(), mujoco.MjData(mj_model)
    rng = np.random.default_rng(1)
    velocity = np.zeros(6)
    for _ in range(5):
        q, v = _state(model, rng)
        mj_data.qpos[:], mj_data.qvel[:] = state_map.from_pinocchio(q, v)
        mujoco.mj_forward(mj_model, mj_data)
        pin.forwardKinematics(model, data, q, v)
        for j in range(1, model.njoints):
            body = mj_model.body(model.names[j]).id
            np.testing.assert_allclose(mj_data.xpos[body], data.oMi[j].translation, atol=1e-12)
            np.testing.assert_allclose(mj_data.xmat[body].reshape(3, 3), data.oMi[j].rotation,
                                       atol=1e-12)
            mujoco.mj_objectVelocity(mj_model, mj_data, mujoco.mjtObj.mjOBJ_XBODY, body,
                                     velocity, 1)
            np.testing.assert_allclose(velocity[3:], data.v[j].linear, atol=1e-12)
            np.testing.assert_allclose(velocity[:3], data.v[j].angular, atol=1e-12)


def test_dynamics_agree(models):
    """MuJoCo's inertia and bias mapped by T against Pinocchio's crba and nonLinearEffects,
    and MuJoCo's forward dynamics against Pinocchio's ABA under the same torques."""
    model, mj_model, state_map = models
    data, mj_data = model.createData(), mujoco.MjData(mj_model)
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, v = _state(model, rng)
        A, b = joint_space_dynamics(mj_model, mj_data, state_map, q, v)
        A_pin = pin.crba(model, data, q, pin.Convention.WORLD)
        np.testing.assert_allclose(A, A_pin, atol=1e-10 * np.abs(A_pin).max())
        b_pin = pin.nonLinearEffects(model, data, q, v)
        np.testing.assert_allclose(b, b_pin, atol=1e-10 * np.linalg.norm(b_pin))
        tau = rng.normal(size=model.nv)
        T = state_map.velocity_map(q)
        mj_data.qfrc_applied[:] = np.linalg.solve(T.T, tau)  # τ_pin = Tᵀ τ_mj
        mujoco.mj_forward(mj_model, mj_data)
        qdd = np.linalg.solve(T, mj_data.qacc - state_map.velocity_map_drift(q, v))
        np.testing.assert_allclose(qdd, pin.aba(model, data, q, v, tau), atol=1e-9)
        mj_data.qfrc_applied[:] = 0.0


def test_position_integration_agrees_with_mujoco(models):
    """The rigid integrator's q⁺ (no contact) against MuJoCo's own ``mj_integratePos`` of
    the mapped state, joint by joint (the free flyer's orientation included; its
    position MuJoCo integrates in world axes, Pinocchio along the SE(3) exponential,
    which differ at second order in the step)."""
    model, mj_model, state_map = models
    integrator = RigidContactIntegrator(SimpleNamespace(model=model, name="small"), 1e-3)
    rng = np.random.default_rng(4)
    for _ in range(5):
        q, v = _state(model, rng)
        q_next, v_next = integrator.step(q, v, np.zeros(model.nv), [])
        np.testing.assert_array_equal(v_next, v)
        qpos, qvel = state_map.from_pinocchio(q, v)
        mujoco.mj_integratePos(mj_model, qpos, qvel, integrator.dt)
        q_mj, _ = state_map.to_pinocchio(qpos, qvel)
        np.testing.assert_allclose(q_mj[3:], q_next[3:], atol=1e-13)
        second_order = integrator.dt**2 * np.linalg.norm(v[3:6]) * np.linalg.norm(v[:3])
        assert 0 < np.linalg.norm(q_mj[:3] - q_next[:3]) <= second_order


def test_integrator_closed_forms(models):
    """q⁺ = q ⊕ dt (v + ½ dt q̈) in closed form for each kind of joint: the hinge and the
    slider add, the continuous joint turns its (cos, sin), the ball joint's quaternion
    is multiplied by the rotation vector's (scipy), the free flyer moves along the SE(3)
    exponential (``pin.exp6``)."""
    model, _, _ = models
    dt = 2e-3
    integrator = RigidContactIntegrator(SimpleNamespace(model=model, name="small"), dt)
    rng = np.random.default_rng(5)
    q, v = _state(model, rng)
    qdd = rng.normal(size=model.nv)
    q_next, v_next = integrator.step(q, v, qdd, [])
    np.testing.assert_allclose(v_next, v + dt * qdd, atol=1e-15)
    step = dt * (v + 0.5 * dt * qdd)
    base = pin.XYZQUATToSE3(q[:7]) * pin.exp6(pin.Motion(step[:6]))
    np.testing.assert_allclose(pin.XYZQUATToSE3(q_next[:7]).homogeneous, base.homogeneous,
                               atol=1e-14)
    joint = {model.names[j]: model.joints[j] for j in range(1, model.njoints)}
    hip, wheel, ball, slider = (joint[n] for n in ("hip", "wheel", "ball", "slider"))
    assert np.isclose(q_next[hip.idx_q], q[hip.idx_q] + step[hip.idx_v], atol=1e-15)
    assert np.isclose(q_next[slider.idx_q], q[slider.idx_q] + step[slider.idx_v], atol=1e-15)
    angle = np.arctan2(q[wheel.idx_q + 1], q[wheel.idx_q]) + step[wheel.idx_v]
    np.testing.assert_allclose(q_next[wheel.idx_q : wheel.idx_q + 2], [np.cos(angle),
                                                                       np.sin(angle)], atol=1e-14)
    rotation = (Rotation.from_quat(q[ball.idx_q : ball.idx_q + 4])
                * Rotation.from_rotvec(step[ball.idx_v : ball.idx_v + 3]))
    np.testing.assert_allclose(Rotation.from_quat(q_next[ball.idx_q : ball.idx_q + 4]).as_matrix(),
                               rotation.as_matrix(), atol=1e-14)


def test_unsupported_joint_is_named(models):
    model = pin.Model()
    model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "planar_base")
    _, mj_model, _ = models
    with pytest.raises(ValueError, match="planar_base"):
        StateMap(model, mj_model)
