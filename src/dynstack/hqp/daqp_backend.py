"""``daqp`` backend: DAQP 0.11's hierarchical mode.

Supports: equalities and inequalities at every level, ±inf bounds. No damped level, no warm start
(``primal_start`` had no effect in hierarchical mode, so ``warm_start`` is ignored).

Call: ``daqp.solve(None, None, A, upper, lower, sense, break_points=ends)`` with H and f
None (zero arrays instead make DAQP return exit −8), ``sense`` 5 on equality rows and
``break_points`` the cumulative row ends of the levels. Exit flags: 1 optimal, 2 "soft
optimal" (normal when a level cannot be met exactly), 3 a lower level failed
(``LEVEL_FAILURE``), others ``NUMERICAL_FAILURE``.

Semantics differ from ours at levels that cannot be met exactly: DAQP normalises every
row, so it minimises a row-weighted violation Σ (w_i / ||a_i||)² instead of Σ w_i². The
answers agree when the level is feasible or its rows have equal norms, not otherwise.
It also has no final minimum-norm step. Seen here: a hierarchy of one level made only of
conflicting equality rows returns exit −6 and x = 1e30 (``NUMERICAL_FAILURE``).
"""

from __future__ import annotations

import daqp
import numpy as np

from .level import HQPSolution, HQPStatus, StackedProblem

EQUALITY_SENSE = 5
_INFINITE_BOUND = 1e30  # DAQP's "no bound"


def solve_daqp(problem: StackedProblem, warm_start=None, **settings) -> HQPSolution:
    """Solve the hierarchy with DAQP (module docstring).

    Args:
        problem: the validated stacked levels.
        warm_start: ignored.
        **settings: DAQP settings (``primal_tol``, ``iter_limit``, ...).

    Raises:
        ValueError: a damped level (DAQP's hierarchical mode has no damping).
    """
    if problem.damping is not None:
        raise ValueError("the daqp solver has no damped levels: use solver='active_set' or "
                         "'cascade', or damping 0")
    sense = np.where(problem.lower == problem.upper, EQUALITY_SENSE, 0).astype(np.int32)
    x, _, exitflag, info = daqp.solve(
        None,
        None,
        problem.A,
        np.clip(problem.upper, -_INFINITE_BOUND, _INFINITE_BOUND),
        np.clip(problem.lower, -_INFINITE_BOUND, _INFINITE_BOUND),
        sense,
        break_points=problem.ends[1:].astype(np.int32),
        **settings,
    )
    if exitflag in (1, 2):
        status = HQPStatus.OPTIMAL
    elif exitflag == 3:
        status = HQPStatus.LEVEL_FAILURE
    else:
        status = HQPStatus.NUMERICAL_FAILURE
    x = np.asarray(x, dtype=float)
    return HQPSolution(
        x=x,
        violations=problem.violations(x),
        status=status,
        iterations=int(info["iterations"]),
        active_set=None,
        solver="daqp",
        info={"exitflag": int(exitflag), "solve_time": float(info["solve_time"])},
    )
