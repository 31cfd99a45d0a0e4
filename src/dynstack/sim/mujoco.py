"""An independent check in MuJoCo: the controller's torques drive a soft-contact robot.

The controller (Pinocchio, rigid contacts) never sees MuJoCo's model: each cycle the
state (q, v) is read from MuJoCo, ``Controller.step`` returns τ, τ is applied through
``motor`` actuators (one per actuated dof, force range the URDF effort) and MuJoCo
steps once (``dt``, 1 ms). Nothing of MuJoCo's state is written after t = 0.

The model is built from the Robot itself (:func:`build_mujoco_model`, in
:mod:`dynstack.sim.mujoco_model`: its URDF, reconciled with its Pinocchio model), the
states are mapped joint by joint (:class:`dynstack.sim.mujoco_state.StateMap`), and
the world is what the scenario declares (``Scenario.environment()``, an
:class:`~dynstack.sim.environment.Environment`).

:func:`run_in_mujoco` runs a scenario exactly as ``Scenario.run`` does — ``on_cycle(t)``,
``controller.step(q, v, t)``, ``record`` — with the rigid integrator replaced by MuJoCo,
and adds the columns

==========================  ========  ==================================================
``zmp_measured``            (N, 3)    ZMP on z = 0 of MuJoCo's own foot-floor contact
                                      forces (``mj_contactForce``, world axes); NaN when
                                      no surface touches the floor or a surface touches
                                      anything else (a table)
``base_height``             (N,)      z of the root joint (q[2]), m
``foot_slip/<contact>``     (N,)      horizontal displacement of the contact frame since
                                      the contact was made, m (NaN while inactive)
``penetration``             (N,)      deepest MuJoCo contact penetration, m
``touch/<surface>``         (N,)      1 when the robot surface's box touches the world
                                      (the floor, a box), else 0
``planned/<surface>``       (N,)      1 when the surface is carried by one of the
                                      controller's active contacts, else 0
==========================  ========  ==================================================

With a :class:`~dynstack.sim.push.Push`, its force acts on the base body (at that body's
centre of mass, ``xfrc_applied``) during the MuJoCo steps of its cycles
(:meth:`Push.cycles`), and ``log.meta["push"]`` records it.
"""

from __future__ import annotations

import numpy as np

from dynstack.log import Log
from dynstack.sim.environment import FLOOR, Environment, EnvironmentBox
from dynstack.sim.mujoco_model import (
    ContactSettings,
    MujocoRobot,
    build_mujoco_model,
    import_mujoco,
)
from dynstack.sim.mujoco_state import StateMap
from dynstack.sim.push import Push
from dynstack.summary import effort_excess

__all__ = ["ContactSettings", "Environment", "EnvironmentBox", "MujocoRobot", "StateMap",
           "build_mujoco_model", "format_mujoco_summary", "measured_zmp", "mujoco_summary",
           "run_in_mujoco"]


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
              if surface is not None and env == FLOOR]
    if not ground or any(env != FLOOR for surface, env, *_ in contacts if surface is not None):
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


def _base_body(mj: MujocoRobot) -> int:
    """MuJoCo's body of the free-flyer root (ValueError for a fixed-base robot)."""
    if not mj.robot.has_free_flyer:
        raise ValueError(f"a push acts on the base: {mj.robot.name} has a fixed base")
    return int(mj.model.jnt_bodyid[mj.model.joint(mj.robot.model.names[1]).id])


def _planned_surfaces(robot, contacts) -> set[str]:
    """The robot's surfaces carried by the frames of the active contacts."""
    frames = {contact.frame for contact in contacts.values()}
    return {name for name, surface in robot.surfaces.items() if surface.frame in frames}


def run_in_mujoco(scenario, progress=None, settings: ContactSettings | None = None,
                  mujoco_robot: MujocoRobot | None = None, push: Push | None = None,
                  stop=None) -> Log:
    """Run ``scenario`` as ``Scenario.run`` does, with MuJoCo in place of the rigid
    integrator: each cycle (q, v) is read from MuJoCo, ``on_cycle(t)``,
    ``controller.step(q, v, t)`` → τ, ``record``, τ applied to the motors, one MuJoCo step.
    MuJoCo's state is set once, at t = 0, to (scenario.q0, scenario.v0). The model is
    built from ``scenario.robot`` and ``scenario.environment()`` unless ``mujoco_robot``
    is given. ``push``: a force on the base body during its cycles (module docstring).
    ``stop(t, q) -> bool``: True ends the run after that cycle (e.g. the robot fell).
    """
    mujoco = import_mujoco()
    robot, controller = scenario.robot, scenario.controller
    settings = settings or ContactSettings(timestep=scenario.dt)
    if abs(settings.timestep - scenario.dt) > 1e-12:
        raise ValueError(f"MuJoCo timestep {settings.timestep} must equal the scenario's "
                         f"dt {scenario.dt}")
    mj = mujoco_robot or build_mujoco_model(robot, settings, scenario.environment())
    mj.set_state(scenario.q0, scenario.v0)
    meta = scenario.meta()
    meta["sim"] = "mujoco"
    meta["mujoco"] = {"version": mujoco.__version__, **mj.settings.as_dict()}
    push_cycles, base_body = range(0), None
    if push is not None:
        base_body, push_cycles = _base_body(mj), push.cycles(scenario.dt)
        meta["push"] = {"force": push.force, "direction": push.direction,
                        "start": push.start, "duration": push.duration}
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
        if base_body is not None:
            mj.data.xfrc_applied[base_body, :3] = push.vector if i in push_cycles else 0.0
        mj.step()
        # the contact forces of this step are those the torques τ of this cycle produced
        contacts = mj.contact_forces()
        planned = _planned_surfaces(robot, controller.contacts)
        touching = {surface for surface, env, *_ in contacts if env is not None}
        extra = {"zmp_measured": measured_zmp(contacts), "base_height": q[2],
                 "penetration": max((c[4] for c in contacts), default=0.0)}
        for name in robot.surfaces:
            extra[f"touch/{name}"] = float(name in touching)
            extra[f"planned/{name}"] = float(name in planned)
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
        if stop is not None and stop(t, q):
            break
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
