"""``active_set`` backend: the project's own strict hierarchical solver.

Supports: equalities and inequalities (one- or two-sided, ±inf) at every level, rank
deficiency, conflicting levels, damped levels, warm start from the previous solution's
``active_set``.

Algorithm (details in :mod:`dynstack.hqp._hcod_kernels`): a lexicographic primal active
set solved level after level over nested null-space bases (each level's pinned rows are
factored by a column-pivoted Householder QR (done as a row-pivoted LQ on contiguous rows)
with the explicit threshold ``rank_threshold``).
It is the cascade form of the IJRR 2014 eHQP primal active set, not the single HCOD with
lexicographic multipliers of soth. Within a level's search the factor of the hard rows
(those of higher levels held at a bound) is updated when a row joins or leaves the working
set (a Householder reflector per added row, Givens rotations per removed row, the same
``rank_threshold`` test for dependent rows), from the level's first change on when it has
at least ``update_min_hard_rows`` of them; the level's own (soft) block, the first step of
each level and smaller levels are refactored, from the leading rows the last
refactorisation on the same basis factored on (a warm trial's pass, a level below one
that fixed no row). Level k
minimises :math:`\\|w_k\\|^2` subject to every higher level keeping its optimal violation,
imposed exactly as: rows of higher levels that are equalities or violated at their optimum
are pinned to their optimal value; the other rows stay in their intervals. The last
freedom is spent on :math:`\\min \\|x\\|^2`: an extra level of rows I x = 0 (never stored) solved with the
same search, i.e. x is the minimum-norm point of the lexicographically optimal set
(inequalities of higher levels included, whether active or not), to the tolerances below.
Every solve ends with a check that no level got worse than its own optimum
(:data:`kernels.DEGRADATION_TOLERANCE`); one that did is solved again on the refactoring
path, and reported ``NUMERICAL_FAILURE`` if that one does too.
"""

from __future__ import annotations

import threading
from itertools import pairwise
from typing import NamedTuple

import numpy as np

from . import _hcod_kernels as kernels
from .level import HQPSolution, HQPStatus, StackedProblem

RANK_THRESHOLD = 1e-9
"""Explicit condition threshold: a QR pivot of a projected block below this × the largest
row norm of the block (at least 1) counts as zero."""
FEASIBILITY_TOLERANCE = 1e-10
"""Row i counts as outside its interval beyond this × max(1, ||a_i||)."""
DUAL_TOLERANCE = 1e-10
"""A multiplier has the wrong sign beyond this × (1 + ||gradient||)."""
WARM_BUDGET = 2
"""A warm start that has not converged within this × (m + n) active-set changes is
abandoned for a cold start. A warm guess can lead the search into a degenerate region
that a cold start avoids: one arm_step cycle with saturated torque and joint limits
(148 rows, 80 hard rows on 44 columns) ran to the iteration cap (2020 changes) warm and
needs 44 cold. Warm starts of a control loop take 0 to a few changes (the largest seen
in the benchmarks, 294 at n = 94, is within this budget)."""

_STATUS = {
    kernels.STATUS_OPTIMAL: HQPStatus.OPTIMAL,
    kernels.STATUS_ITERATION_LIMIT: HQPStatus.ITERATION_LIMIT,
    kernels.STATUS_NUMERICAL_FAILURE: HQPStatus.NUMERICAL_FAILURE,
    kernels.STATUS_DEGRADED: HQPStatus.NUMERICAL_FAILURE,
}


class ActiveSet(NamedTuple):
    """Working sets at the end of every level (opaque; pass back as ``warm_start``)."""

    key: tuple
    """(level ends, min_norm): a warm start is used only for the same layout."""
    activity: np.ndarray


NO_WARM_START = np.zeros((1, 1), dtype=np.int8)
"""The kernel's warm-start argument when there is none."""


_WORKSPACES = threading.local()
"""Per thread (solves in several threads do not share arrays): {(m, n): the kernel's
working arrays} (:func:`kernels.make_workspace`), allocated at the first solve of that
shape and reused by every later one (a control loop has a few shapes)."""
_MAX_WORKSPACES = 16


def _workspace(m: int, n: int) -> tuple:
    """The calling thread's workspace for an (m, n) problem."""
    cache = getattr(_WORKSPACES, "by_shape", None)
    if cache is None:
        cache = _WORKSPACES.by_shape = {}
    workspace = cache.get((m, n))
    if workspace is None:
        if len(cache) >= _MAX_WORKSPACES:
            cache.clear()
        workspace = cache[(m, n)] = kernels.make_workspace(m, n)
    return workspace


_LAYOUTS: dict = {}
"""(ends bytes, min_norm) -> (the ActiveSet key, the slices of the levels' rows, a damping
of zeros for them): built at the first solve of a level layout (a control loop has a
few), reused by the later ones."""
_MAX_LAYOUTS = 256


def _layout(ends: np.ndarray, min_norm: bool) -> tuple:
    """The ActiveSet key (level ends, min_norm), the per-level row slices of ``ends`` and
    zeros, one per level (the kernel's damping when no level is damped)."""
    lookup = (ends.tobytes(), min_norm)
    entry = _LAYOUTS.get(lookup)
    if entry is None:
        if len(_LAYOUTS) >= _MAX_LAYOUTS:
            _LAYOUTS.clear()
        bounds = tuple(ends.tolist())
        entry = _LAYOUTS[lookup] = (
            (bounds, min_norm), tuple(slice(a, b) for a, b in pairwise(bounds)),
            np.zeros(len(bounds) - 1),
        )
    return entry


DEFAULT_SETTINGS = (RANK_THRESHOLD, FEASIBILITY_TOLERANCE, DUAL_TOLERANCE,
                    float(kernels.UPDATE_MIN_HARD_ROWS), float(WARM_BUDGET))
"""What :func:`solve_active_set` passes the kernel by default, for a compiled caller that
runs the kernel itself (:func:`dynstack.formulations._cycle_kernels.red_cycle_solved`):
rank threshold, feasibility and dual tolerances, ``update_min_hard_rows``, the warm
start's budget; as floats (one numba tuple type)."""


def warm_start_key(ends: np.ndarray) -> tuple:
    """The :class:`ActiveSet` key of a min-norm solve of levels ``ends`` (a compiled caller
    wraps the kernel's working sets in ``ActiveSet(warm_start_key(ends), activity)``)."""
    return _layout(ends, True)[0]


def solve_active_set(
    problem: StackedProblem,
    warm_start: ActiveSet | None = None,
    rank_threshold: float = RANK_THRESHOLD,
    feasibility_tolerance: float = FEASIBILITY_TOLERANCE,
    dual_tolerance: float = DUAL_TOLERANCE,
    max_iterations: int | None = None,
    min_norm: bool = True,
    update_min_hard_rows: int = kernels.UPDATE_MIN_HARD_ROWS,
) -> HQPSolution:
    """Solve the hierarchy with the primal active set.

    Args:
        problem: the validated stacked levels.
        warm_start: ``active_set`` of a previous solution; ignored (cold start) when the
            level sizes differ.
        rank_threshold: see :data:`RANK_THRESHOLD`.
        feasibility_tolerance: see :data:`FEASIBILITY_TOLERANCE`.
        dual_tolerance: see :data:`DUAL_TOLERANCE`.
        max_iterations: cap on active-set changes (default 10 (m + n) + 100); reaching it
            returns ``ITERATION_LIMIT`` and the best point so far (feasible for the levels
            already solved). A warm start gets :data:`WARM_BUDGET` (m + n) of them, then
            the solve restarts cold with what is left (``info["warm_abandoned"]``).
            A solve that ends with a level worse than its optimum (the kernel's final
            check, :data:`kernels.DEGRADATION_TOLERANCE`) is done again cold on the
            refactoring path (no factor updates; ``info["degraded_retry"]``); if that one
            fails the check too, the status is ``NUMERICAL_FAILURE``: never OPTIMAL with
            a lost level.
        min_norm: spend the last freedom on min ||x|| (else x is the point where the last
            level's search stopped).
        update_min_hard_rows: a level's factor is updated rather than refactored after its
            first active-set change when it has at least this many hard rows in its working
            set (see :data:`kernels.UPDATE_MIN_HARD_ROWS`; 1: always, more than m: never;
            the tests run both ways).

    Returns:
        HQPSolution with ``iterations`` = number of active-set changes.
    """
    A, lower, upper, ends = problem.A, problem.lower, problem.upper, problem.ends
    # the kernel reads its arrays unmanaged, which needs C order (no copy when they are)
    lower, upper = np.ascontiguousarray(lower), np.ascontiguousarray(upper)
    key, level_rows, undamped = _layout(ends, min_norm)
    use_warm = warm_start is not None and warm_start.key == key
    warm = warm_start.activity if use_warm else NO_WARM_START
    m, n = A.shape
    if max_iterations is None:
        max_iterations = kernels.default_iteration_cap(m, n)
    x, w, level_norms = np.empty(n), np.empty(m), np.empty(len(level_rows))
    activity = np.empty((len(level_rows) + 1 if min_norm else len(level_rows), m), dtype=np.int8)
    workspace = _workspace(m, n)
    damping = undamped if problem.damping is None else problem.damping

    def run(warm_activity, use, budget, update_rows):
        """One kernel solve into x, w, activity, level_norms: (iterations, status, trial
        failures)."""
        return kernels.solve_hierarchy(
            A, lower, upper, ends, warm_activity, use, rank_threshold, feasibility_tolerance,
            dual_tolerance, budget, min_norm, update_rows, damping, x, w, activity, *workspace,
            level_norms,
        )

    budget = (kernels.warm_iteration_budget(max_iterations, m, n, WARM_BUDGET) if use_warm
              else max_iterations)
    iterations, status, trial_failures = run(warm, use_warm, budget, update_min_hard_rows)
    abandoned = use_warm and status == kernels.STATUS_ITERATION_LIMIT and budget < max_iterations
    if abandoned:
        cold_iterations, status, _ = run(NO_WARM_START, False, max_iterations - iterations,
                                         update_min_hard_rows)
        iterations += cold_iterations
    retried = status == kernels.STATUS_DEGRADED and update_min_hard_rows <= m
    if retried:  # the refactoring path: no factor updates (more than m hard rows needed)
        retry_iterations, status, _ = run(NO_WARM_START, False, max_iterations, m + 1)
        iterations += retry_iterations
    return HQPSolution(
        x=x,
        violations=[w[rows] for rows in level_rows],
        status=_STATUS[status],
        iterations=iterations,
        active_set=ActiveSet(key, activity),
        solver="active_set",
        info={"warm_trial_failures": trial_failures, "warm_abandoned": abandoned,
              "degraded_retry": retried},
    )
