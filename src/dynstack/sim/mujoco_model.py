"""The MuJoCo model of a dynstack Robot, built from the Robot itself.

:func:`build_mujoco_model` makes, from ``robot.urdf_path`` and ``robot.model``:

* MuJoCo's own parse of the URDF (``mujoco.MjSpec.from_string``; inertias from the
  URDF, angles in radians, static bodies fused), with every ``<visual>`` and
  ``<collision>`` element removed: no mesh file is read by MuJoCo, so neither its
  ``package://`` resolution nor its mesh formats matter;
* reconciled with the Pinocchio model, which is what the controller believes: a URDF
  joint the model lacks (locked, ``pin.buildReducedModel``) is removed and its child
  body placed from Pinocchio's link frames at ``q_ref``; the equality constraints
  MuJoCo makes of mimic joints are removed (Pinocchio's URDF parser leaves those joints
  free); a massive link whose inertia is not positive definite gets the principal
  moments below :data:`INERTIA_FLOOR` raised to it (MuJoCo refuses it as it is); the
  joint ranges are the model's position limits (none for unbounded joints); a
  Pinocchio joint MuJoCo lacks raises ValueError; a free joint on the root body for a
  free-flyer robot, named as Pinocchio's root joint; joint damping, friction loss,
  stiffness and armature 0 (Pinocchio has none);
* one ``motor`` actuator per actuated dof, in Pinocchio's velocity order, force range
  ± the Robot's effort limit;
* a site at every frame the Robot names (roles, contact surfaces, added frames
  included), placed from Pinocchio's frame placement;
* a box collision geom per contact surface (``robot.surfaces``) whose face lies on the
  surface rectangle (lowered by ``sink``), on the robot's side of it; the environment
  (:class:`dynstack.sim.environment.Environment`: the floor, static boxes); collisions
  only between the surface boxes and the environment, and between the collision
  geometries of the body pairs given as ``self_collision``;
* with ``visuals``, the URDF's visual geometry as MuJoCo geoms that neither collide nor
  weigh: Pinocchio's geometry model (:func:`dynstack.sim.visuals.visual_model`: the
  Robot's package dirs, coal's mesh loader) resolves every mesh URI; MuJoCo reads the
  .stl and .obj files it resolved, and gets the vertices and triangles coal read of
  any other format (.dae, ...), which MuJoCo cannot read.
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

from dynstack.sim.environment import FLOOR, Environment
from dynstack.sim.mujoco_geometry import (add_geometry_object, add_self_collision,
                                          pair_contacts, pose)
from dynstack.sim.mujoco_state import StateMap, joint_kind
from dynstack.sim.visuals import visual_model

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 0
WORLD_CONTYPE, WORLD_CONAFFINITY = 0, 1
#: MuJoCo geom group of the visual geoms (drawn by the viewer, never colliding).
VISUAL_GROUP = 2
#: Smallest principal moment of inertia MuJoCo is given, kg·m²: a URDF link with a mass
#: whose inertia tensor is not positive definite (icub's point masses) gets its moments
#: below it raised to it, since MuJoCo refuses such a body; Pinocchio takes it as it is.
INERTIA_FLOOR = 1e-14
#: A surface frame whose parent joint lies farther than this on the −normal side of the
#: surface has the robot on that side (a hand pressing along its normal), m.
SIDE_TOLERANCE = 1e-3

_COMPILER = ('<mujoco><compiler discardvisual="false" strippath="false" angle="radian" '
             'inertiafromgeom="false" fusestatic="true" balanceinertia="false" '
             'boundmass="0" boundinertia="0"/></mujoco>')


def import_mujoco():
    """The ``mujoco`` module (ImportError with the install hint when missing)."""
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - mujoco is a dependency
        raise ImportError("dynstack.sim.mujoco needs the `mujoco` package "
                          "(pip install mujoco)") from error
    return mujoco


@dataclass
class ContactSettings:
    """MuJoCo options and contact parameters used by :func:`build_mujoco_model`.

    The controller's contacts are rigid, MuJoCo's are soft (a spring-damper on the
    penetration, ``solref`` = (time constant, damping ratio), ``solimp`` the impedance
    curve): a stiff time constant (5 ms, ≥ 2 dt) keeps the penetration to a few mm;
    elliptic friction cones with ``impratio`` 10 make friction nearly hard (no creep);
    the boxes are lowered by ``sink`` so that the sole frames can sit at z = 0 at rest.
    """

    timestep: float = 1e-3
    integrator: str = "implicitfast"
    cone: str = "elliptic"
    impratio: float = 10.0
    solver: str = "newton"
    iterations: int = 100
    tolerance: float = 1e-10
    condim: int = 3
    friction: tuple[float, float, float] = (1.0, 0.005, 0.0001)
    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
    box_thickness: float = 0.02
    sink: float = 0.0
    joint_limits: bool = True

    def as_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


@dataclass
class MujocoRobot:
    """The MuJoCo model of a dynstack robot, its data and the maps between the two.

    ``actuator_index[k]`` is the MuJoCo actuator of τ[k] (Pinocchio's actuated dof k);
    ``surface_geoms`` maps each contact surface to its box geom, ``environment_geoms``
    the floor and the environment's boxes to theirs, ``self_collision_pairs`` each body
    pair whose self-collision MuJoCo checks to its pairs of geom names."""

    robot: object
    model: object
    data: object
    settings: ContactSettings
    state_map: StateMap
    actuator_index: np.ndarray
    surface_geoms: dict[str, int] = field(default_factory=dict)
    environment_geoms: dict[str, int] = field(default_factory=dict)
    self_collision_pairs: dict = field(default_factory=dict)

    def to_pinocchio(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of Pinocchio from MuJoCo's (qpos, qvel) (:class:`StateMap`)."""
        return self.state_map.to_pinocchio(qpos, qvel)

    def from_pinocchio(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (qpos, qvel) from Pinocchio's (q, v) (:class:`StateMap`)."""
        return self.state_map.from_pinocchio(q, v)

    def set_state(self, q, v) -> None:
        """Write (q, v) into MuJoCo (only at t = 0), clear its warnings and recompute the
        derived quantities."""
        mujoco = import_mujoco()
        self.data.qpos[:], self.data.qvel[:] = self.from_pinocchio(q, v)
        self.data.ctrl[:] = 0.0
        for warning in self.data.warning:
            warning.number = 0
        mujoco.mj_forward(self.model, self.data)

    def step(self) -> None:
        """One MuJoCo step (``mj_step``). Raises FloatingPointError when MuJoCo found its
        position, velocity or acceleration not finite or huge: it then resets its state
        to the model's reference and goes on, which a check must not take for a run."""
        mujoco = import_mujoco()
        time = self.data.time  # MuJoCo's reset sets it back to 0
        mujoco.mj_step(self.model, self.data)
        for kind in ("BADQPOS", "BADQVEL", "BADQACC"):
            warning = self.data.warning[getattr(mujoco.mjtWarning, f"mjWARN_{kind}")]
            if warning.number > 0:
                raise FloatingPointError(f"MuJoCo's state of {self.robot.name} became unstable "
                                         f"({kind} at dof {warning.lastinfo}, t = "
                                         f"{time:.3f} s); MuJoCo reset it")

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.to_pinocchio(self.data.qpos, self.data.qvel)

    def dynamics(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (A, b) in Pinocchio's convention at (q, v) (:func:`joint_space_dynamics`)."""
        return joint_space_dynamics(self.model, self.data, self.state_map, q, v)

    def apply_torque(self, tau) -> None:
        """Set the motors to the (na,) torques ``tau`` (Pinocchio's actuated dof order)."""
        tau = np.asarray(tau, dtype=float)
        if tau.shape != self.actuator_index.shape:
            raise ValueError(f"tau has shape {tau.shape}, expected {self.actuator_index.shape} "
                             f"for {self.robot.name}")
        self.data.ctrl[self.actuator_index] = tau

    def contact_forces(self):
        """[(surface name or None, environment name, world position (3,), world force on
        the robot (3,), penetration)] of every active MuJoCo contact."""
        mujoco = import_mujoco()
        model, data = self.model, self.data
        geom_to_surface = {g: name for name, g in self.surface_geoms.items()}
        geom_to_env = {g: name for name, g in self.environment_geoms.items()}
        out = []
        local = np.zeros(6)
        for i in range(data.ncon):
            contact = data.contact[i]
            if contact.efc_address < 0:
                continue
            mujoco.mj_contactForce(model, data, i, local)
            frame = np.asarray(contact.frame).reshape(3, 3)  # rows: normal, tangent 1, tangent 2
            force = frame.T @ local[:3]  # on geom2, world axes (the normal points 1 -> 2)
            g1, g2 = int(contact.geom1), int(contact.geom2)
            if g2 in geom_to_surface:
                surface, env = geom_to_surface[g2], geom_to_env.get(g1)
            elif g1 in geom_to_surface:
                surface, env, force = geom_to_surface[g1], geom_to_env.get(g2), -force
            else:
                surface, env = None, None
            out.append((surface, env, np.array(contact.pos), force, -float(contact.dist)))
        return out


    def self_contacts(self) -> dict:
        """{(a, b): the largest penetration (m) of MuJoCo's contacts between the bodies of
        each checked pair at its last step, or None where they do not touch}."""
        return pair_contacts(self.model, self.data, self.self_collision_pairs)


def joint_space_dynamics(model, data, state_map: StateMap, q, v) -> tuple[np.ndarray, np.ndarray]:
    """MuJoCo's (A, b) in Pinocchio's convention at Pinocchio's (q, v): A = Tᵀ M T and
    b = Tᵀ (M Ṫ v + bias), since qvel = T v, qacc = T q̈ + Ṫ v and the generalised
    forces map as τ_pin = Tᵀ τ_mj (``state_map``: T and Ṫ v). Leaves ``data`` at (q, v)."""
    mujoco = import_mujoco()
    data.qpos[:], data.qvel[:] = state_map.from_pinocchio(q, v)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    T = state_map.velocity_map(q)
    drift = state_map.velocity_map_drift(q, v)
    return T.T @ M @ T, T.T @ (M @ drift + data.qfrc_bias)


def urdf_for_mujoco(urdf_path) -> str:
    """The URDF text without visual/collision elements, with a ``<mujoco>`` compiler
    element (ValueError when the file has no ``<robot>`` element)."""
    text = re.sub(r"<!--.*?-->", "", urdf_path.read_text(), flags=re.S)
    text = re.sub(r"<visual\b.*?</visual>|<visual\b[^>]*/>", "", text, flags=re.S)
    text = re.sub(r"<collision\b.*?</collision>|<collision\b[^>]*/>", "", text, flags=re.S)
    text = re.sub(r"<mujoco\b.*?</mujoco>", "", text, flags=re.S)
    text, count = re.subn(r"(<robot\b[^>]*>)", r"\1" + _COMPILER, text, count=1)
    if count != 1:
        raise ValueError(f"{urdf_path}: no <robot> element")
    return text


def build_mujoco_model(robot, settings: ContactSettings | None = None,
                       environment: Environment | None = None,
                       visuals: bool = False, self_collision=(),
                       self_collision_geometry: pin.GeometryModel | None = None) -> MujocoRobot:
    """The MuJoCo model of ``robot`` (module docstring) at the state (q_ref, 0).

    Args:
        robot: a dynstack Robot with ``urdf_path`` (its model built from that URDF).
        settings: options and contact parameters (default :class:`ContactSettings`).
        environment: the world (default: the floor alone).
        visuals: add the URDF's visual geometry (for MuJoCo's viewer; no dynamics).
        self_collision: (frame a, frame b) body pairs whose collision geometry MuJoCo
            collides (:func:`dynstack.sim.mujoco_geometry.add_self_collision`; read the
            contacts with :meth:`MujocoRobot.self_contacts`); no other self-collision.
        self_collision_geometry: their geometry (default: the URDF's collision geometry).
    """
    mujoco = import_mujoco()
    settings = settings or ContactSettings()
    environment = Environment() if environment is None else environment
    if not isinstance(environment, Environment):
        raise ValueError(f"environment must be an Environment, got {environment!r}")
    urdf_path = getattr(robot, "urdf_path", None)
    if urdf_path is None or not urdf_path.is_file():
        raise ValueError(f"build_mujoco_model needs the URDF of {robot.name}: "
                         f"robot.urdf_path is {urdf_path!r}")
    spec = mujoco.MjSpec.from_string(urdf_for_mujoco(urdf_path))
    _set_options(mujoco, spec, settings, robot)
    for equality in list(spec.equalities):  # the URDF's mimic joints: Pinocchio's are free
        spec.delete(equality)
    _floor_inertias(spec)
    _lock_missing_joints(spec, robot)
    _check_joints(spec, robot)
    if robot.has_free_flyer:
        spec.worldbody.first_body().add_freejoint(name=robot.model.names[1])
    _set_joints(mujoco, spec, robot, settings)
    actuators = _add_actuators(mujoco, spec, robot)
    contact = dict(condim=settings.condim, friction=list(settings.friction),
                   solref=list(settings.solref), solimp=list(settings.solimp))
    _add_environment(mujoco, spec, environment, contact)
    frames = list(robot.frames.values()) + [s.frame for s in robot.surfaces.values()]
    for name in dict.fromkeys(frames):
        frame = robot.model.frames[robot.model.getFrameId(name)]
        _add_site(spec, robot, name, frame.parentJoint, frame.placement)
    for surface in robot.surfaces.values():
        _add_surface_box(mujoco, spec, robot, surface, settings, contact)
    if visuals:
        _add_visuals(mujoco, spec, robot)
    geom_pairs = {}
    if self_collision:
        geom_pairs = add_self_collision(mujoco, spec, robot, [tuple(p) for p in self_collision],
                                        lambda joint: _joint_body(spec, robot, joint), contact,
                                        self_collision_geometry)
    model = spec.compile()
    data = mujoco.MjData(model)
    state_map = StateMap(robot.model, model)
    actuator_index = np.array([model.actuator(name).id for name in actuators], dtype=np.int64)
    surface_geoms = {s: model.geom(f"box_{s}").id for s in robot.surfaces}
    environment_geoms = {box.name: model.geom(box.name).id for box in environment.boxes}
    if environment.floor:
        environment_geoms[FLOOR] = model.geom(FLOOR).id
    mj = MujocoRobot(robot, model, data, settings, state_map, actuator_index, surface_geoms,
                     environment_geoms, geom_pairs)
    mj.set_state(robot.q_ref, np.zeros(robot.nv))
    return mj


def _set_options(mujoco, spec, settings: ContactSettings, robot) -> None:
    spec.option.timestep = settings.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{settings.integrator.upper()}")
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{settings.cone.upper()}")
    spec.option.impratio = settings.impratio
    spec.option.solver = getattr(mujoco.mjtSolver, f"mjSOL_{settings.solver.upper()}")
    spec.option.iterations = settings.iterations
    spec.option.tolerance = settings.tolerance
    spec.option.gravity = np.array(robot.gravity, dtype=float)


def _floor_inertias(spec) -> None:
    """Raise the principal moments of each body inertia that is not positive definite
    to :data:`INERTIA_FLOOR` where they are below it (the same principal axes); leave
    the others as the URDF gives them."""
    for body in spec.bodies:
        full = np.asarray(body.fullinertia, dtype=float)
        if np.isfinite(full).all():
            tensor = np.array([[full[0], full[3], full[4]], [full[3], full[1], full[5]],
                               [full[4], full[5], full[2]]])
        else:
            rotation = pin.Quaternion(*body.iquat).normalized().toRotationMatrix()
            tensor = rotation @ np.diag(np.asarray(body.inertia, dtype=float)) @ rotation.T
        moments, axes = np.linalg.eigh(tensor)
        if body.mass <= 0 or moments.min() >= INERTIA_FLOOR:
            continue
        if np.linalg.det(axes) < 0:
            axes[:, 0] = -axes[:, 0]
        quaternion = pin.Quaternion(axes)
        body.fullinertia = np.full(6, np.nan)
        body.inertia = np.maximum(moments, INERTIA_FLOOR)
        body.iquat = [quaternion.w, quaternion.x, quaternion.y, quaternion.z]


def _lock_missing_joints(spec, robot) -> None:
    """Remove the URDF joints the Pinocchio model lacks; place each one's child body
    from Pinocchio's link frames (parent link⁻¹ · child link) at ``q_ref``."""
    model = robot.model
    known = set(model.names)
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_ref)
    for joint in list(spec.joints):
        if joint.name in known:
            continue
        body = joint.parent
        parent = body.parent
        for link in (body.name, parent.name):
            if not model.existFrame(link):
                raise ValueError(f"URDF joint {joint.name!r} is not in the model of "
                                 f"{robot.name} and link {link!r} has no frame to place it")
        relative = (data.oMf[model.getFrameId(parent.name)].inverse()
                    * data.oMf[model.getFrameId(body.name)])
        quaternion = pin.Quaternion(relative.rotation)
        body.pos = relative.translation.tolist()
        body.quat = [quaternion.w, quaternion.x, quaternion.y, quaternion.z]
        spec.delete(joint)


def _check_joints(spec, robot) -> None:
    """ValueError naming the Pinocchio joints that MuJoCo cannot map or does not have
    (the free-flyer root is added after this check)."""
    model = robot.model
    first = 2 if robot.has_free_flyer else 1
    for j in range(1, model.njoints):
        joint_kind(model, j)
    missing = [model.names[j] for j in range(first, model.njoints)
               if spec.joint(model.names[j]) is None]
    if missing:
        raise ValueError(f"joints {missing} of the model of {robot.name} are not joints of "
                         f"its URDF {robot.urdf_path}")


def _set_joints(mujoco, spec, robot, settings: ContactSettings) -> None:
    """No damping, stiffness, friction loss or armature; ranges from Pinocchio's limits."""
    model = robot.model
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)
        joint.stiffness = np.zeros_like(joint.stiffness)
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.frictionloss = 0.0
        joint.armature = 0.0
        joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
    for j in range(1, model.njoints):
        if model.joints[j].nq != 1 or not settings.joint_limits:
            continue
        joint = spec.joint(model.names[j])
        index = model.joints[j].idx_q
        lower, upper = model.lowerPositionLimit[index], model.upperPositionLimit[index]
        if np.isfinite(lower) and np.isfinite(upper) and lower < upper:
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [float(lower), float(upper)]


def _add_actuators(mujoco, spec, robot) -> list[str]:
    """One motor per actuated dof (the last ``na`` of v); their names in τ's order."""
    model = robot.model
    first_actuated = robot.nv - robot.na
    names = []
    for j in range(1, model.njoints):
        start, nv = model.joints[j].idx_v, model.joints[j].nv
        if start < first_actuated:
            continue
        for k in range(nv):
            name = f"motor_{model.names[j]}" if nv == 1 else f"motor_{model.names[j]}_{k}"
            gear = np.zeros(6)
            gear[k] = 1.0
            actuator = spec.add_actuator(name=name, target=model.names[j],
                                         trntype=mujoco.mjtTrn.mjTRN_JOINT, gear=gear.tolist())
            actuator.set_to_motor()
            effort = float(robot.effort_limit[start + k - first_actuated])
            if np.isfinite(effort) and effort > 0:
                actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
                actuator.ctrlrange = [-effort, effort]
            else:
                actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
            names.append(name)
    return names


def _add_environment(mujoco, spec, environment: Environment, contact: dict) -> None:
    world = dict(contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY, **contact)
    if environment.floor:
        spec.worldbody.add_geom(name=FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                                **world)
    for box in environment.boxes:
        spec.worldbody.add_geom(name=box.name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=list(box.centre), size=list(box.half_sizes), **world)


def _joint_body(spec, robot, joint_id: int):
    """The MuJoCo body that Pinocchio joint ``joint_id`` moves (the world for 0): the
    URDF child link of the joint, whose frame is the joint frame."""
    if joint_id == 0:
        return spec.worldbody
    return spec.joint(robot.model.names[joint_id]).parent


def _add_site(spec, robot, name: str, joint_id: int, placement: pin.SE3) -> None:
    _joint_body(spec, robot, joint_id).add_site(name=name, size=[0.005, 0.005, 0.005],
                                                group=VISUAL_GROUP, **pose(placement))


def surface_box(robot, surface, thickness: float, sink: float) -> tuple[pin.SE3, np.ndarray]:
    """(placement in the frame's parent joint, half sizes) of the box of ``surface``: its
    face on the surface rectangle lowered by ``sink``, its body on the robot's side (the
    normal's, unless the parent joint lies beyond ``SIDE_TOLERANCE`` on the other)."""
    model = robot.model
    frame = model.frames[model.getFrameId(surface.frame)]
    normal = surface.normal_in_frame / np.linalg.norm(surface.normal_in_frame)
    points = surface.points
    centre = points.mean(axis=0)
    e1 = _in_plane_axis(points, normal)
    e2 = np.cross(normal, e1)
    half = 0.5 * np.array([np.ptp(points @ e1), np.ptp(points @ e2), thickness])
    joint_in_frame = frame.placement.inverse().translation
    inward = -normal if normal @ (joint_in_frame - centre) < -SIDE_TOLERANCE else normal
    box_centre = centre + (0.5 * thickness - sink) * inward
    rotation = np.column_stack([e1, np.cross(inward, e1), inward])
    return frame.placement * pin.SE3(rotation, box_centre), half


def _add_surface_box(mujoco, spec, robot, surface, settings: ContactSettings,
                     contact: dict) -> None:
    placement, half = surface_box(robot, surface, settings.box_thickness, settings.sink)
    frame = robot.model.frames[robot.model.getFrameId(surface.frame)]
    _joint_body(spec, robot, frame.parentJoint).add_geom(
        name=f"box_{surface.name}", type=mujoco.mjtGeom.mjGEOM_BOX, size=half.tolist(),
        mass=0.0, density=0.0, contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY,
        **pose(placement), **contact)


def _in_plane_axis(points, normal) -> np.ndarray:
    """A unit axis of the surface rectangle's plane (along one of its sides)."""
    for i in range(len(points)):
        side = points[(i + 1) % len(points)] - points[i]
        side = side - (side @ normal) * normal
        if np.linalg.norm(side) > 1e-9:
            return side / np.linalg.norm(side)
    raise ValueError("a contact surface needs at least two distinct points")


def _add_visuals(mujoco, spec, robot) -> None:
    """The URDF's visual geometry (Pinocchio's geometry model) as massless, non-colliding
    geoms (:func:`dynstack.sim.mujoco_geometry.add_geometry_object`)."""
    geometry = visual_model(robot)
    for k, obj in enumerate(geometry.geometryObjects):
        add_geometry_object(mujoco, spec, _joint_body(spec, robot, obj.parentJoint), obj,
                            f"visual_{k}_{obj.name}", robot.name, contype=0, conaffinity=0,
                            group=VISUAL_GROUP, rgba=[float(c) for c in obj.meshColor])
