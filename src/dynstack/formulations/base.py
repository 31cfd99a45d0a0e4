"""What every formulation provides (DESIGN.md, "the one idea").

A formulation chooses its decision variable x, computes the affine maps from x to
(q̈, τ, f) for the current state and contact set, adds its hard levels (what must
hold whatever the tasks ask: dynamics, contact, unilaterality) and solves the
stacked levels. Tasks are projected by the generic :func:`project_rows`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np

from dynstack.hqp import Level, StackedProblem, solve_problem
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.maps import PhysicalMaps
from dynstack.formulations.stacking import stack_levels


@dataclass
class Problem:
    """One cycle's formulation: maps, the hard levels to put first, and bookkeeping."""

    maps: PhysicalMaps
    hard_levels: list[Level]
    contact_set: ContactSet
    info: dict = field(default_factory=dict)


@dataclass
class Solution:
    """The formulation-level outcome of a solve."""

    x: np.ndarray
    status: str
    iterations: int
    active_set: object = None
    ok: bool = True
    skipped: list[str] = field(default_factory=list)
    violations: list[np.ndarray] | None = None
    """Per-level signed row violations at x, when the solver reports them."""


class Formulation(ABC):
    """Base class. Subclasses implement :meth:`build` (and :meth:`solve` if not an HQP)."""

    name: str = ""
    accepts_inequalities: bool = True

    @abstractmethod
    def build(self, robot, contact_set: ContactSet, needs_tau: bool, needs_forces: bool) -> Problem:
        """Compute the maps and hard levels for the state last given to ``robot.update``."""

    def build_levels(self, robot, contact_set: ContactSet, task_rows, task_names,
                     needs_tau: bool, needs_forces: bool) -> tuple[Problem, StackedProblem]:
        """:meth:`build`, then every level on x stacked (:func:`stack_levels`).

        Formulations may override it with a fused computation that gives the same levels.
        """
        problem = self.build(robot, contact_set, needs_tau, needs_forces)
        levels = stack_levels(problem, task_rows, task_names, robot.nv)
        return problem, levels

    def fused_cycle(self, robot, plan, solver: str):
        """An object whose ``run`` does the levels, the solve and the decoding of ``plan``'s
        cycles in one compiled call, or None (the default): the cycle then calls
        :meth:`build_levels`, :meth:`solve` and :meth:`decode`."""
        return None

    @abstractmethod
    def decode(self, problem: Problem, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q̈, τ, f) from the solution x."""

    def solve(self, levels: StackedProblem, solver: str, warm_start=None) -> Solution:
        """Solve the stacked hierarchy ``levels`` with the HQP backend ``solver``.

        A numerical breakdown inside the solver (an ``ArithmeticError`` or
        ``LinAlgError``) is returned as a failed solution with status
        ``NUMERICAL_FAILURE``, for the Controller's fallback; bad input still raises.
        """
        try:
            sol = solve_problem(levels, solver=solver, warm_start=warm_start)
        except (ArithmeticError, np.linalg.LinAlgError) as error:
            # a numerical breakdown inside the solver: flagged, never raised in the loop
            x = np.full(levels.n, np.nan)
            return Solution(x=x, status=f"NUMERICAL_FAILURE ({type(error).__name__})",
                            iterations=0, ok=False)
        status = getattr(sol.status, "name", str(sol.status))
        return Solution(
            x=sol.x,
            status=status,
            iterations=int(sol.iterations),
            active_set=sol.active_set,
            ok=status in ("OPTIMAL",),
            violations=sol.violations,
        )
