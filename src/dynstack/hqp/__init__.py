"""Strict hierarchical quadratic programming (lexicographic least squares with inequalities).

>>> from dynstack.hqp import Level, solve
>>> sol = solve([Level(A0, l0, u0, name="contact"), Level(A1, l1, u1, name="hands")])

Level k minimises the squared norm of its row violations subject to every higher level
keeping its optimal violation; the remaining freedom is spent on min ||x||. A level given a
``damping`` λ > 0 adds λ² ||x||² to its objective (``active_set`` and ``cascade``). See
:mod:`dynstack.hqp.level` for the exact definitions and each backend module for what it
supports. ``dynstack.hqp`` imports nothing else of dynstack.
"""

from __future__ import annotations

from typing import Sequence

from .active_set import solve_active_set
from .level import (
    HQPSolution, HQPStatus, Level, StackedProblem, row_violation, validate_levels, validate_stacked,
)

SOLVERS = ("active_set", "daqp", "cascade")


def solve(levels: Sequence[Level], solver: str = "active_set", warm_start=None, **options):
    """Solve the strict hierarchy ``levels`` (highest priority first).

    Args:
        levels: the levels, all with the same number of columns.
        solver: ``"active_set"`` (default, the project's solver), ``"daqp"`` or ``"cascade"``.
        warm_start: the ``active_set`` of a previous solution (``active_set`` backend only).
        **options: backend options (see the backend functions).

    Returns:
        HQPSolution.

    Raises:
        ValueError: bad levels (naming level and row) or unknown solver.
    """
    return solve_problem(validate_levels(levels), solver=solver, warm_start=warm_start, **options)


def solve_stacked(A, lower, upper, ends, names: Sequence[str] = (), solver: str = "active_set",
                  warm_start=None, damping=None, **options):
    """:func:`solve` for levels already stacked: rows ``ends[k]:ends[k+1]`` of A are level k,
    ``damping`` one λ_k per level (None: none damped; see :mod:`dynstack.hqp.level`).

    The control loop's entry point (no per-level objects, no copy of a C-contiguous A);
    same semantics, checks and errors as :func:`solve`.
    """
    problem = validate_stacked(A, lower, upper, ends, names, damping)
    return solve_problem(problem, solver=solver, warm_start=warm_start, **options)


_BACKENDS = {"active_set": solve_active_set}
"""Backend functions by name; daqp and cascade are imported on first use (their packages
are optional), then called without an import statement per solve."""


def _backend(solver: str):
    if solver not in _BACKENDS:
        if solver == "daqp":
            from .daqp_backend import solve_daqp

            _BACKENDS[solver] = solve_daqp
        elif solver == "cascade":
            from .cascade import solve_cascade

            _BACKENDS[solver] = solve_cascade
        else:
            raise ValueError(f"solver {solver!r} is unknown, expected one of {SOLVERS}")
    return _BACKENDS[solver]


def solve_problem(problem: StackedProblem, solver: str = "active_set", warm_start=None, **options):
    """Dispatch a validated :class:`StackedProblem` to the backend ``solver``."""
    return _backend(solver)(problem, warm_start, **options)


__all__ = ["Level", "solve", "solve_stacked", "solve_problem", "StackedProblem", "validate_stacked", "HQPSolution", "HQPStatus", "row_violation", "SOLVERS"]
