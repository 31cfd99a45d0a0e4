"""What a scenario of the paper's Sec. IV is made of, and the loop that runs it.

A scenario owns a robot, a :class:`Controller` with its contacts and task stack, an
initial state, a duration and a table of phases. Each cycle it may change its
contacts and references (:meth:`Scenario.on_cycle`), asks the controller for a
command, records it and integrates the commanded accelerations with the contacts
enforced (:class:`RigidContactIntegrator`), as the paper did in simulation.

Every scenario's stack starts with the same first task level, ``torque_limits``
(:class:`TorqueLimits`: |τ| ≤ the URDF effort, a hard bound for RED and the explicit
HQP, below only the formulation's own hard levels). PINV takes equalities only: it drops
that level (and every inequality row) and the log says so (``meta["dropped_levels"]``,
one entry per level and the number of rows dropped), so that the summary reports the
effort it could not bound.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from dynstack.controller import Controller
from dynstack.log import Log
from dynstack.robot import load_robot
from dynstack.sim import RigidContactIntegrator
from dynstack.sim.environment import Environment
from dynstack.tasks import TorqueLimits

#: Name of the first task level of every scenario (|τ| ≤ the URDF effort).
TORQUE_LIMITS_LEVEL = "torque_limits"


@dataclass
class Phase:
    """A named time interval; ``goals`` maps task names to the largest error norm
    allowed at the end of the phase (the "every phase reaches its goal" check)."""

    name: str
    start: float
    end: float
    goals: dict[str, float] = field(default_factory=dict)


class Scenario(ABC):
    """Base class of the experiments. Subclasses implement :meth:`build`.

    Args:
        robot: robot name (see ``dynstack.robot_names()``) or a loaded Robot.
        formulation: ``"red"``, ``"hqp"`` or ``"pinv"``. For pinv the inequalities are
            dropped (``drop_inequalities=True``) as the paper did (Sec. IV).
        solver: HQP backend.
        dt: control and integration period, s (the paper ran at 5 ms; default 1 ms).
        duration: simulated time, s (default: the scenario's own).
        contact_model: the sole contacts' force model, ``"points"`` (a point force per
            corner) or ``"wrench"`` (one wrench in the rectangle's contact wrench cone,
            :class:`~dynstack.surface_contact.SurfaceContact`), for the scenarios that
            read it (``contact_models``).
        **formulation_options: passed to the formulation.
    """

    name: str = ""
    default_duration: float = 1.0
    contact_models: tuple[str, ...] = ("points",)
    """The sole contact models the scenario can build (``contact_model``)."""

    def __init__(self, robot="talos", formulation: str = "red", solver: str = "active_set",
                 dt: float = 1e-3, duration: float | None = None,
                 contact_model: str = "points", **formulation_options):
        if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
        if contact_model not in self.contact_models:
            raise ValueError(f"contact_model {contact_model!r}: the {self.name} scenario takes "
                             f"one of {self.contact_models}")
        self.contact_model = contact_model
        self.robot = load_robot(robot) if isinstance(robot, str) else robot
        self.dt = float(dt)
        if formulation == "pinv":
            formulation_options.setdefault("drop_inequalities", True)
        self.controller = Controller(self.robot, formulation=formulation, solver=solver,
                                     **formulation_options)
        self.q0 = self.robot.q_ref.copy()
        self.v0 = np.zeros(self.robot.nv)
        self.robot.update(self.q0, self.v0)
        self.phases: list[Phase] = []
        self.tracked_tasks: list = []
        self.column_hooks: list = []
        """Callables ``(t, q, v, command) -> dict`` of extra log columns, per cycle."""
        self.controller.push_level(TORQUE_LIMITS_LEVEL, TorqueLimits(self.robot))
        self.build()
        self.duration = float(duration) if duration is not None else self.default_duration
        self.integrator = RigidContactIntegrator(self.robot, self.dt)

    @abstractmethod
    def build(self) -> None:
        """Add the contacts and the task levels below ``torque_limits`` (already the first
        level); fill ``phases`` and ``tracked_tasks``."""

    def on_cycle(self, t: float) -> None:
        """Change contacts and references before the cycle at time ``t`` (default: nothing)."""

    def environment(self) -> Environment:
        """The static world the scenario's contacts assume (default: the floor, z = 0),
        which a simulator such as MuJoCo builds."""
        return Environment()

    def phase_at(self, t: float) -> str:
        for phase in self.phases:
            if phase.start <= t < phase.end:
                return phase.name
        return self.phases[-1].name if self.phases else ""

    def meta(self) -> dict:
        return {
            "scenario": self.name,
            "robot": self.robot.name,
            "robot_source": getattr(self.robot, "source", None),
            "contact_model": self.contact_model,
            "formulation": self.controller.formulation.name,
            "solver": self.controller.solver if self.controller.formulation.name != "pinv" else "pinv",
            "dt": self.dt,
            "duration": self.duration,
            "mass": self.robot.mass,
            # None for a joint without an effort limit (JSON has no infinity)
            "effort_limit": [None if not np.isfinite(e) else float(e)
                             for e in self.robot.effort_limit],
            "phases": [
                {"name": p.name, "start": p.start, "end": p.end, "goals": p.goals} for p in self.phases
            ],
        }

    def run(self, progress=None) -> Log:
        """Simulate ``duration`` seconds; ``progress(fraction)`` is called now and then."""
        log = Log(self.meta())
        controller = self.controller
        q, v = self.q0.copy(), self.v0.copy()
        n_cycles = int(round(self.duration / self.dt))
        report_every = max(1, n_cycles // 100)
        for i in range(n_cycles):
            t = i * self.dt
            self.on_cycle(t)
            command = controller.step(q, v, t)
            self.record(log, t, q, v, command)
            q, v = self.integrator.step(q, v, command.qdd, controller.contacts.values())
            if progress is not None and (i % report_every == 0 or i == n_cycles - 1):
                progress((i + 1) / n_cycles)
        return log.finish()

    def record(self, log: Log, t: float, q, v, command) -> None:
        """One row of the log (the robot still holds the state of this cycle)."""
        robot, controller = self.robot, self.controller
        row = {
            "t": t, "q": q, "v": v, "qdd": command.qdd, "tau": command.tau, "com": robot.com,
            "zmp": command.zmp if command.zmp is not None else np.full(3, np.nan),
            "formulation_time": command.timings.formulation, "solver_time": command.timings.solver,
            "iterations": command.iterations, "status": command.status, "phase": self.phase_at(t),
        }
        for phase, seconds in command.timings.phases.items():
            row[f"time/{phase}"] = seconds
        normals = log.meta.setdefault("normals", {})
        for name, contact in controller.contacts.items():
            if name not in normals:
                normals[name] = contact.normal.tolist()
            force = command.forces[name]
            if force.ndim == 1:  # a surface contact's wrench (F, M): its resultant at the CoP
                row[f"wrench/{name}"] = force
                force = force[None, :3]
            row[f"force/{name}"] = force
            row[f"cop/{name}"] = command.cops[name]
            row[f"support/{name}"] = contact.point_positions(robot)
        for task in self.tracked_tasks:
            error = task.error(robot, t)
            if error is not None:
                row[f"error/{task.name}"] = error
        for report in command.levels:
            row[f"violation/{report.name}"] = report.norm
        for hook in self.column_hooks:
            row.update(hook(t, q, v, command))
        if command.skipped:
            _record_dropped(log.meta, command.skipped)
        log.append(**row)


def _record_dropped(meta: dict, skipped) -> None:
    """Add a command's skipped rows (``"<level>: <n> inequality rows"``) to
    ``meta["dropped_levels"]`` ({level: largest number of rows dropped in one cycle})."""
    dropped = meta.setdefault("dropped_levels", {})
    for entry in skipped:
        name, _, rest = entry.rpartition(": ")
        count = int(rest.split()[0]) if rest.split() and rest.split()[0].isdigit() else 0
        dropped[name] = max(dropped.get(name, 0), count)
