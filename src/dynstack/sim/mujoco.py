"""An independent check in MuJoCo: the controller's torques drive a soft-contact Talos.

The controller (Pinocchio, rigid contacts) never sees MuJoCo's model: each cycle the
state (q, v) is read from MuJoCo, ``Controller.step`` returns τ, τ is applied through
``motor`` actuators (one per actuated joint, force range the URDF effort) and MuJoCo
steps once (``dt``, 1 ms). Nothing of MuJoCo's state is written after t = 0.

The model (:func:`build_mujoco_model`):

* the robot's URDF (``robot.urdf_path``) with its ``package://example-robot-data/robots/``
  prefix replaced by the installed robots folder, every ``<visual>``/``<collision>``
  element removed (no meshes: the URDF collision meshes would only interfere) and a
  ``<mujoco><compiler .../></mujoco>`` element added (inertias from the URDF, angles in
  radians, static bodies fused);
* a free joint on the root body (``mujoco.MjSpec``), joint damping, friction loss and
  armature set to 0 (Pinocchio has none), joint ranges kept (the URDF's limits);
* a box collision geom per contact surface (``robot.surfaces``: the full soles, the
  hands) whose face lies on the surface rectangle, lowered by ``sink`` along the normal
  so that the sole frames sit at z = 0 at rest despite the soft contact's penetration;
  the ground plane; optionally boxes of the environment (the table of arm_step);
* collisions only between the surface boxes (contype 1, conaffinity 0) and the
  environment (contype 0, conaffinity 1).

Conventions mapped by :class:`MujocoRobot`: MuJoCo's free joint has quaternion
(w, x, y, z) and velocity (linear velocity of the body origin in WORLD axes, angular
velocity in the LOCAL body frame); Pinocchio's has (x, y, z, w) and (linear, angular),
both LOCAL. The actuated joints are matched by name.

:func:`run_in_mujoco` runs a scenario exactly as ``Scenario.run`` does — ``on_cycle(t)``,
``controller.step(q, v, t)``, ``record`` — with the rigid integrator replaced by MuJoCo,
and adds the columns

==========================  ========  ==================================================
``zmp_measured``            (N, 3)    ZMP on z = 0 of MuJoCo's own foot-ground contact
                                      forces (``mj_contactForce``, world axes); NaN when
                                      no foot touches the ground or a non-ground contact
                                      (the table) is active
``base_height``             (N,)      z of the base (``base_link``), m
``foot_slip/<contact>``     (N,)      horizontal displacement of the contact frame since
                                      the contact was made, m (NaN while inactive)
``penetration``             (N,)      deepest MuJoCo contact penetration, m
==========================  ========  ==================================================
"""

from __future__ import annotations

import re
from dataclasses import asdict, dataclass, field

import numpy as np
import pinocchio as pin

from dynstack.log import Log
from dynstack.summary import effort_excess

PACKAGE_PREFIX = "package://example-robot-data/robots/"
ROBOT_CONTYPE, ROBOT_CONAFFINITY = 1, 0
WORLD_CONTYPE, WORLD_CONAFFINITY = 0, 1


@dataclass
class ContactSettings:
    """MuJoCo options and contact parameters used by :func:`build_mujoco_model`.

    The controller's contacts are rigid, MuJoCo's are soft (a spring-damper on the
    penetration, ``solref`` = (time constant, damping ratio), ``solimp`` the impedance
    curve): a stiff time constant (5 ms, ≥ 2 dt) keeps the penetration to a few mm;
    elliptic friction cones with ``impratio`` 10 make friction nearly hard (no creep);
    the boxes are lowered by ``sink`` (the measured rest penetration) so that the sole
    frames sit at z = 0 at rest, as the controller's rigid model assumes.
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
class EnvironmentBox:
    """A static box of the environment (e.g. a table): centre, half sizes (world), m."""

    name: str
    centre: tuple[float, float, float]
    half_sizes: tuple[float, float, float]


def _import():
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - mujoco is a dependency
        raise ImportError("dynstack.sim.mujoco needs the `mujoco` package "
                          "(pip install mujoco)") from error
    return mujoco


def _urdf_for_mujoco(robot) -> str:
    """The URDF text with absolute mesh paths, no visual/collision element, and a
    ``<mujoco>`` compiler element."""
    from dynstack.robot import robots_folder

    text = robot.urdf_path.read_text()
    text = text.replace(PACKAGE_PREFIX, str(robots_folder()) + "/")
    text = re.sub(r"<visual\b.*?</visual>", "", text, flags=re.S)
    text = re.sub(r"<collision\b.*?</collision>", "", text, flags=re.S)
    compiler = ('<mujoco><compiler discardvisual="true" strippath="false" angle="radian" '
                'inertiafromgeom="false" fusestatic="true" balanceinertia="false" '
                'boundmass="0" boundinertia="0"/></mujoco>')
    text, count = re.subn(r"(<robot\b[^>]*>)", r"\1" + compiler, text, count=1)
    if count != 1:
        raise ValueError(f"{robot.urdf_path}: no <robot> element")
    return text


@dataclass
class MujocoRobot:
    """The MuJoCo model of a dynstack robot and the state maps between the two."""

    robot: object
    model: object
    data: object
    settings: ContactSettings
    qpos_index: np.ndarray  # (na,) MuJoCo qpos address of each actuated joint (Pinocchio order)
    qvel_index: np.ndarray  # (na,) MuJoCo dof address of each actuated joint
    actuator_index: np.ndarray  # (na,) actuator id of each actuated joint
    surface_geoms: dict[str, int] = field(default_factory=dict)  # surface name -> geom id
    environment_geoms: dict[str, int] = field(default_factory=dict)  # "floor", table... -> geom id

    # -- state maps ---------------------------------------------------------------------
    def to_pinocchio(self, qpos, qvel) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) of Pinocchio from MuJoCo's (qpos, qvel)."""
        q = np.empty(self.robot.nq)
        v = np.empty(self.robot.nv)
        w, x, y, z = qpos[3:7]
        q[:3] = qpos[:3]
        q[3:7] = (x, y, z, w)
        rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
        v[:3] = rotation.T @ qvel[:3]
        v[3:6] = qvel[3:6]
        q[7:] = qpos[self.qpos_index]
        v[6:] = qvel[self.qvel_index]
        return q, v

    def from_pinocchio(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (qpos, qvel) from Pinocchio's (q, v)."""
        qpos = np.zeros(self.model.nq)
        qvel = np.zeros(self.model.nv)
        x, y, z, w = q[3:7]
        qpos[:3] = q[:3]
        qpos[3:7] = (w, x, y, z)
        rotation = pin.Quaternion(w, x, y, z).toRotationMatrix()
        qvel[:3] = rotation @ v[:3]
        qvel[3:6] = v[3:6]
        qpos[self.qpos_index] = q[7:]
        qvel[self.qvel_index] = v[6:]
        return qpos, qvel

    def velocity_map(self, q) -> np.ndarray:
        """T(q) with qvel = T v (MuJoCo dofs in MuJoCo order, v in Pinocchio order)."""
        T = np.zeros((self.model.nv, self.robot.nv))
        x, y, z, w = q[3:7]
        T[:3, :3] = pin.Quaternion(w, x, y, z).toRotationMatrix()
        T[3:6, 3:6] = np.eye(3)
        T[self.qvel_index, 6 + np.arange(self.robot.na)] = 1.0
        return T

    def set_state(self, q, v) -> None:
        """Write (q, v) into MuJoCo (only at t = 0) and recompute the derived quantities."""
        mujoco = _import()
        self.data.qpos[:], self.data.qvel[:] = self.from_pinocchio(q, v)
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.to_pinocchio(self.data.qpos, self.data.qvel)

    # -- dynamics in Pinocchio's convention -----------------------------------------------
    def dynamics(self, q, v) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo's (A, b) mapped to Pinocchio's convention at (q, v):
        A = Tᵀ M T and b = Tᵀ (M Ṫ v + bias), since qvel = T v, qacc = T q̈ + Ṫ v and the
        generalised forces map as τ_pin = Tᵀ τ_mj."""
        mujoco = _import()
        model, data = self.model, self.data
        data.qpos[:], data.qvel[:] = self.from_pinocchio(q, v)
        mujoco.mj_forward(model, data)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        T = self.velocity_map(q)
        rotation = T[:3, :3]
        T_dot_v = np.zeros(model.nv)
        T_dot_v[:3] = rotation @ np.cross(v[3:6], v[:3])  # d/dt (R v_lin) - R d/dt v_lin
        A = T.T @ M @ T
        b = T.T @ (M @ T_dot_v + data.qfrc_bias)
        return A, b

    # -- actuation and measurements -------------------------------------------------------
    def apply_torque(self, tau) -> None:
        self.data.ctrl[self.actuator_index] = tau

    def contact_forces(self):
        """[(surface name or None, environment name, world position (3,), world force on
        the robot (3,), penetration)] of every active MuJoCo contact."""
        mujoco = _import()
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


def build_mujoco_model(robot, settings: ContactSettings | None = None,
                       environment: list[EnvironmentBox] | tuple = ()) -> MujocoRobot:
    """The MuJoCo model of ``robot`` (a free-flyer dynstack Robot built from a URDF)."""
    mujoco = _import()
    settings = settings or ContactSettings()
    if not robot.has_free_flyer:
        raise ValueError("build_mujoco_model needs a free-flyer robot")
    spec = mujoco.MjSpec.from_string(_urdf_for_mujoco(robot))
    spec.option.timestep = settings.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{settings.integrator.upper()}")
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{settings.cone.upper()}")
    spec.option.impratio = settings.impratio
    spec.option.solver = getattr(mujoco.mjtSolver, f"mjSOL_{settings.solver.upper()}")
    spec.option.iterations = settings.iterations
    spec.option.tolerance = settings.tolerance
    spec.option.gravity = [0.0, 0.0, -float(np.linalg.norm(robot.gravity))]

    root = spec.worldbody.first_body()
    root.add_freejoint(name="root")
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)
        joint.stiffness = np.zeros_like(joint.stiffness)
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        joint.frictionloss = 0.0
        joint.armature = 0.0
        if not settings.joint_limits:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE

    model_pin = robot.model
    efforts = dict(zip(robot.actuated_joint_names, robot.effort_limit))
    for name in robot.actuated_joint_names:
        actuator = spec.add_actuator(name=f"motor_{name}", target=name,
                                     trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.set_to_motor()
        effort = float(efforts[name])
        if np.isfinite(effort) and effort > 0:
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            actuator.ctrlrange = [-effort, effort]
        else:
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE

    contact_kwargs = dict(condim=settings.condim, friction=list(settings.friction),
                          solref=list(settings.solref), solimp=list(settings.solimp))
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1],
                            contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY, **contact_kwargs)
    for box in environment:
        spec.worldbody.add_geom(name=box.name, type=mujoco.mjtGeom.mjGEOM_BOX,
                                pos=list(box.centre), size=list(box.half_sizes),
                                contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY,
                                **contact_kwargs)

    bodies = {body.name: body for body in spec.bodies}
    for surface in robot.surfaces.values():
        frame = model_pin.frames[model_pin.getFrameId(surface.frame)]
        joint_name = model_pin.names[frame.parentJoint]
        # the MuJoCo body of a Pinocchio joint is the URDF child link of that joint, whose
        # frame is the joint frame: find it by the joint name
        body = next(b for b in bodies.values()
                    if any(j.name == joint_name for j in _body_joints(b)))
        normal = surface.normal_in_frame / np.linalg.norm(surface.normal_in_frame)
        points = surface.points
        centre = points.mean(axis=0)
        # box axes in the surface frame: two in-plane directions along the rectangle, the normal
        e1 = _in_plane_axis(points, normal)
        e2 = np.cross(normal, e1)
        half = 0.5 * np.array([np.ptp(points @ e1), np.ptp(points @ e2), settings.box_thickness])
        # the box lies on the robot's side of the surface plane, its face on that plane
        # lowered by `sink`. The catalogue's sole normals point into the robot (the ground
        # pushes along them), its hand normals out of it (the hand presses along them)
        inward = normal if surface.name.endswith("sole") else -normal
        box_centre = centre + (0.5 * settings.box_thickness - settings.sink) * inward
        rotation = np.column_stack([e1, np.cross(inward, e1), inward])
        placement = frame.placement * pin.SE3(rotation, box_centre)
        quat = pin.Quaternion(placement.rotation)
        body.add_geom(name=f"box_{surface.name}", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=placement.translation.tolist(), quat=[quat.w, quat.x, quat.y, quat.z],
                      size=half.tolist(), mass=0.0, density=0.0,
                      contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY, **contact_kwargs)
    model = spec.compile()
    data = mujoco.MjData(model)

    names = robot.actuated_joint_names
    qpos_index = np.array([model.jnt_qposadr[model.joint(n).id] for n in names])
    qvel_index = np.array([model.jnt_dofadr[model.joint(n).id] for n in names])
    actuator_index = np.array([model.actuator(f"motor_{n}").id for n in robot.actuated_joint_names])
    surface_geoms = {s: model.geom(f"box_{s}").id for s in robot.surfaces}
    environment_geoms = {"floor": model.geom("floor").id}
    environment_geoms.update({box.name: model.geom(box.name).id for box in environment})
    mj = MujocoRobot(robot, model, data, settings, qpos_index, qvel_index, actuator_index,
                     surface_geoms, environment_geoms)
    mj.set_state(robot.q_ref, np.zeros(robot.nv))
    return mj


def _body_joints(body):
    joint = body.first_joint()
    while joint is not None:
        yield joint
        joint = body.next_joint(joint)


def _in_plane_axis(points, normal) -> np.ndarray:
    """A unit axis of the surface rectangle's plane (along one of its sides)."""
    for i in range(len(points)):
        side = points[(i + 1) % len(points)] - points[i]
        side = side - (side @ normal) * normal
        if np.linalg.norm(side) > 1e-9:
            return side / np.linalg.norm(side)
    raise ValueError("a contact surface needs at least two distinct points")


class _RowLog(Log):
    """A Log whose next row also gets the columns in ``extra`` (set before ``record``)."""

    def __init__(self, meta):
        super().__init__(meta)
        self.extra: dict = {}

    def append(self, **values) -> None:
        super().append(**values, **self.extra)
        self.extra = {}


def measured_zmp(contacts, ground_height: float = 0.0) -> np.ndarray:
    """ZMP on z = ``ground_height`` of the foot-ground contacts (:meth:`MujocoRobot.contact_forces`)
    (NaN when there is none, or when the robot touches anything but the floor)."""
    ground = [(p, f) for surface, env, p, f, _ in contacts
              if surface is not None and env == "floor"]
    if not ground or any(env != "floor" for surface, env, *_ in contacts if surface is not None):
        return np.full(3, np.nan)
    positions = np.array([p for p, _ in ground])
    forces = np.array([f for _, f in ground])
    fz = forces[:, 2].sum()
    if fz <= 1e-9:
        return np.full(3, np.nan)
    height = positions[:, 2] - ground_height
    x = (forces[:, 2] @ positions[:, 0] - forces[:, 0] @ height) / fz
    y = (forces[:, 2] @ positions[:, 1] - forces[:, 1] @ height) / fz
    return np.array([x, y, ground_height])


def environment_of(scenario) -> list[EnvironmentBox]:
    """The static boxes a scenario's world holds besides the floor (arm_step's table)."""
    if scenario.name != "arm_step":
        return []
    # a 0.4 m x 0.4 m table whose top is at the hand's table point, the hand contact 0.1 m
    # from its near corner, clear of the feet (Talos: y >= 0.25, the left sole at y = 0.154)
    x, y, top = scenario.hand_on_table
    return [EnvironmentBox("table", (x + 0.1, y + 0.1, 0.5 * top), (0.2, 0.2, 0.5 * top))]


def run_in_mujoco(scenario, progress=None, settings: ContactSettings | None = None,
                  mujoco_robot: MujocoRobot | None = None) -> Log:
    """Run ``scenario`` as ``Scenario.run`` does, with MuJoCo in place of the rigid
    integrator: each cycle (q, v) is read from MuJoCo, ``on_cycle(t)``,
    ``controller.step(q, v, t)`` → τ, ``record``, τ applied to the motors, one MuJoCo step.
    MuJoCo's state is set once, at t = 0, to (scenario.q0, scenario.v0).
    """
    mujoco = _import()
    robot, controller = scenario.robot, scenario.controller
    settings = settings or ContactSettings(timestep=scenario.dt)
    if abs(settings.timestep - scenario.dt) > 1e-12:
        raise ValueError(f"MuJoCo timestep {settings.timestep} must equal the scenario's "
                         f"dt {scenario.dt}")
    mj = mujoco_robot or build_mujoco_model(robot, settings, environment_of(scenario))
    mj.set_state(scenario.q0, scenario.v0)
    meta = scenario.meta()
    meta["sim"] = "mujoco"
    meta["mujoco"] = {"version": mujoco.__version__, **mj.settings.as_dict()}
    log = _RowLog(meta)
    n_cycles = int(round(scenario.duration / scenario.dt))
    report_every = max(1, n_cycles // 100)
    slip_origin: dict[str, np.ndarray] = {}
    for i in range(n_cycles):
        t = i * scenario.dt
        q, v = mj.state()
        scenario.on_cycle(t)
        command = controller.step(q, v, t)
        mj.apply_torque(command.tau)
        mujoco.mj_step(mj.model, mj.data)
        # the contact forces of this step are those the torques τ of this cycle produced
        contacts = mj.contact_forces()
        extra = {"zmp_measured": measured_zmp(contacts), "base_height": q[2],
                 "penetration": max((c[4] for c in contacts), default=0.0)}
        for name in list(slip_origin):
            if name not in controller.contacts:
                del slip_origin[name]
        for name, contact in controller.contacts.items():
            position = robot.placement(contact.frame).translation[:2]
            origin = slip_origin.setdefault(name, position.copy())
            extra[f"foot_slip/{name}"] = float(np.linalg.norm(position - origin))
        log.extra = extra
        scenario.record(log, t, q, v, command)
        if not np.all(np.isfinite(mj.data.qpos)):
            raise FloatingPointError(f"MuJoCo state not finite at t = {t:.3f} s")
        if progress is not None and (i % report_every == 0 or i == n_cycles - 1):
            progress((i + 1) / n_cycles)
    return log.finish()


def mujoco_summary(log, rigid=None) -> dict:
    """The figures of a MuJoCo run (and, with the rigid run's log, the base-height deviation).

    ``zmp_error_*``: ‖measured − predicted ZMP‖ (x, y) over the cycles where both exist
    (a contact with the ground, no table contact); ``max_slip``: the largest foot slip of
    any contact; ``base_drop``: base height at t = 0 minus the lowest one;
    ``effort_ratio_max``, ``effort_exceeded_cycles``: the commanded torques against the
    URDF efforts, which MuJoCo's motors clamp (:func:`dynstack.summary.effort_excess`).
    """
    slips = [np.nanmax(log[f"foot_slip/{n}"]) for n in log.names("foot_slip")
             if np.isfinite(log[f"foot_slip/{n}"]).any()]
    zmp_error = np.linalg.norm(log["zmp_measured"][:, :2] - log["zmp"][:, :2], axis=1)
    zmp_error = zmp_error[np.isfinite(zmp_error)]
    height = log["base_height"]
    out = {
        "scenario": log.meta.get("scenario", ""), "formulation": log.meta.get("formulation", ""),
        "solver": log.meta.get("solver", ""), "cycles": len(log),
        "max_slip": float(max(slips)) if slips else float("nan"),
        "zmp_error_median": float(np.median(zmp_error)) if zmp_error.size else float("nan"),
        "zmp_error_p90": float(np.percentile(zmp_error, 90)) if zmp_error.size else float("nan"),
        "zmp_error_max": float(zmp_error.max()) if zmp_error.size else float("nan"),
        "zmp_cycles": int(zmp_error.size),
        "max_penetration": float(np.nanmax(log["penetration"])),
        "base_drop": float(height[0] - np.nanmin(height)),
    }
    out["effort_ratio_max"], out["effort_exceeded_cycles"] = effort_excess(log)
    if rigid is not None:
        n = min(len(rigid), len(log))
        out["base_height_deviation"] = float(np.max(np.abs(height[:n] - rigid["q"][:n, 2])))
    return out


def format_mujoco_summary(logs, rigid_logs=None) -> str:
    """One line per MuJoCo run: slip, ZMP agreement, penetration (mm)."""
    lines = ["mujoco check: scenario/formulation  max foot slip  ZMP |measured - predicted| "
             "median / p90 / max  max penetration  base drop"]
    for i, log in enumerate(logs):
        rigid = rigid_logs[i] if rigid_logs else None
        s = mujoco_summary(log, rigid)
        line = (f"  {s['scenario']}/{s['formulation']}  {1e3 * s['max_slip']:.2f} mm  "
                f"{1e3 * s['zmp_error_median']:.2f} / {1e3 * s['zmp_error_p90']:.2f} / "
                f"{1e3 * s['zmp_error_max']:.2f} mm ({s['zmp_cycles']} cycles)  "
                f"{1e3 * s['max_penetration']:.2f} mm  {1e3 * s['base_drop']:.1f} mm")
        if "base_height_deviation" in s:
            line += f"  |base z - rigid| max {1e3 * s['base_height_deviation']:.2f} mm"
        if s["effort_exceeded_cycles"]:
            line += (f"  |τ| above the efforts on {s['effort_exceeded_cycles']} cycles "
                     f"(up to {s['effort_ratio_max']:.3g} ×, clamped)")
        lines.append(line)
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m dynstack.sim.mujoco [SCENARIO ...] [--solver daqp] [--out docs/img]``:
    each scenario in MuJoCo and in the rigid simulation (RED), the figure
    ``OUT/mujoco_<scenario>.png`` and the figures of :func:`mujoco_summary` in
    ``OUT/mujoco_figures.json`` (what docs/mujoco.md shows)."""
    import argparse
    import json
    from pathlib import Path

    from dynstack import plots
    from dynstack.scenarios import make

    parser = argparse.ArgumentParser(prog="python -m dynstack.sim.mujoco")
    parser.add_argument("scenarios", nargs="*", default=["waist", "lotus", "arm_step"])
    parser.add_argument("--solver", default="daqp")
    parser.add_argument("--formulation", default="red")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--out", default="docs/img")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figures_path = out / "mujoco_figures.json"
    figures = json.loads(figures_path.read_text()) if figures_path.exists() else {}
    for name in args.scenarios:
        options = dict(formulation=args.formulation, solver=args.solver, duration=args.duration)
        try:
            log = run_in_mujoco(make(name, **options))
            error = None
        except FloatingPointError as failure:  # MuJoCo diverged: report it
            log, error = None, str(failure)
        rigid = make(name, **options).run()
        if log is None:
            figures[name] = {"error": error}
            print(f"{name}: {error}")
            continue
        plots.plot_mujoco_check(log, out / f"mujoco_{name}.png", rigid=rigid)
        summary = mujoco_summary(log, rigid)
        statuses, counts = np.unique(log["status"], return_counts=True)
        summary["statuses"] = dict(zip(statuses.tolist(), counts.tolist()))
        figures[name] = summary
        print(format_mujoco_summary([log], [rigid]))
    figures_path.write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
