"""What one control cycle returns."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


PHASES = ("robot_update", "task_rows", "contacts", "levels", "decode")
"""The parts of a cycle's formulation time, in the order the cycle runs them."""


@dataclass
class Timings:
    """The paper's split of a cycle (Sec. IV): the solver call, and everything else.

    ``formulation`` includes Robot.update (Pinocchio), the task rows, the maps and the
    decoding; ``solver`` is the HQP (or recursive pseudo-inverse) call alone. Seconds.
    """

    formulation: float
    solver: float
    phases: dict[str, float] = field(default_factory=dict)
    """Parts of ``formulation`` (s): robot_update, task_rows, contacts, levels, decode
    (what they do: :mod:`dynstack.controller`); empty when the step was cut short."""

    @property
    def total(self) -> float:
        return self.formulation + self.solver


@dataclass
class LevelReport:
    """Violation of one level's rows by the returned command (0 where a row holds)."""

    name: str
    violation: np.ndarray

    @property
    def norm(self) -> float:
        """‖violation‖ (numpy's ``norm`` computes the same √(v·v), at several times the cost
        on these short vectors, read every cycle by the scenarios' log)."""
        violation = self.violation
        return math.sqrt(violation.dot(violation))


@dataclass
class Command:
    """Accelerations, torques and contact forces of one cycle, with their diagnostics.

    ``forces`` maps each active contact to its point forces (k, 3), world frame, applied
    by the environment on the robot (a :class:`~dynstack.surface_contact.SurfaceContact`:
    its wrench (F, M) (6,) at the surface's centre); ``wrenches`` the resulting 6D wrench (force,
    moment) at the contact frame origin in world axes; ``cops`` the centre of pressure
    of each contact (NaN for a contact that carries at most
    :func:`dynstack.contacts.unloaded_force`) and ``zmp`` the global ZMP (None without
    contact). ``levels``
    reports the task levels in priority order, ``hard_levels`` those the formulation
    added (dynamics, contact, force inequality). ``ok`` is False when the solver failed;
    ``fallback`` then says which safe command was returned (see :class:`Controller`).
    """

    t: float
    qdd: np.ndarray
    tau: np.ndarray
    forces: dict[str, np.ndarray]
    wrenches: dict[str, np.ndarray]
    cops: dict[str, np.ndarray]
    zmp: np.ndarray | None
    levels: list[LevelReport]
    hard_levels: list[LevelReport]
    timings: Timings
    status: str
    iterations: int
    ok: bool
    formulation: str
    skipped: list[str] = field(default_factory=list)
    x: np.ndarray | None = None
    fallback: str | None = None

    @property
    def f(self) -> np.ndarray:
        """All the contacts' blocks of f stacked in contact order."""
        if not self.forces:
            return np.zeros(0)
        return np.concatenate([v.ravel() for v in self.forces.values()])

    def level(self, name: str) -> LevelReport:
        for report in self.levels + self.hard_levels:
            if report.name == name:
                return report
        raise KeyError(f"no level named {name!r}; levels: {[r.name for r in self.levels]}")
