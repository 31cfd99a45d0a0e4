"""Levels of a strict hierarchy, their validation, and the solution returned by every backend.

A level k holds rows :math:`l_k \\le A_k x \\le u_k` (``lower == upper`` marks an
equality row, ``±inf`` a missing bound). Its violation is the signed distance of each row
value to its interval,

.. math:: w_{k,i} = \\begin{cases} a_i x - u_i & a_i x > u_i \\\\
                                    a_i x - l_i & a_i x < l_i \\\\
                                    0 & \\text{otherwise,} \\end{cases}

and the strict hierarchy is the lexicographic problem

.. math:: \\operatorname{lexmin}_x \\; (\\|w_1\\|^2, \\|w_2\\|^2, \\dots, \\|w_K\\|^2, \\|x\\|^2),

rows as given (no normalisation, no weighting). The optimal violation of each level is
unique (the squared distance is strictly convex outside the interval), so that is what the
backends are compared on, not x.

A *damped* level (``damping`` λ_k > 0) minimises :math:`\\|w_k\\|^2 + \\lambda_k^2 \\|x\\|^2`
instead, over the same set: a deviation from the strict hierarchy (the level gives up
violation for a smaller x) that bounds x where the level is nearly singular, as damped
least squares do. Its optimum is unique; the lower levels keep its rows at the values it
reached.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any, NamedTuple, Sequence

import numpy as np
from numba import njit


class Level:
    """One priority level: rows ``lower <= A x <= upper``.

    Args:
        A: (m, n) row matrix, finite.
        lower: (m,) lower bounds, ``-inf`` allowed.
        upper: (m,) upper bounds, ``+inf`` allowed; ``lower == upper`` is an equality row.
        name: label used in error messages and reports.
        damping: λ ≥ 0 (module docstring; 0, the default: a strict level).
    """

    def __init__(self, A, lower, upper, name: str = "", damping: float = 0.0):
        self.name = name
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        self.lower = np.atleast_1d(np.asarray(lower, dtype=float)).ravel()
        self.upper = np.atleast_1d(np.asarray(upper, dtype=float)).ravel()
        self.damping = damping

    @classmethod
    def trusted(cls, A: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                name: str = "") -> "Level":
        """A level of arrays kept as given: float64 A (m, n), lower and upper (m,), as a
        formulation builds them every cycle (no conversion; the values are checked when
        the levels are stacked, :func:`validate_levels`). ~0.3 µs against ~1.8."""
        level = cls.__new__(cls)
        level.name, level.A, level.lower, level.upper = name, A, lower, upper
        level.damping = 0.0
        return level

    @property
    def n_rows(self) -> int:
        return self.A.shape[0]

    @property
    def n_cols(self) -> int:
        return self.A.shape[1]

    def violation(self, x: np.ndarray) -> np.ndarray:
        """Signed row violation w (module docstring) at x."""
        return row_violation(self.A @ x, self.lower, self.upper)

    def __repr__(self) -> str:
        return f"Level(name={self.name!r}, rows={self.n_rows}, cols={self.n_cols})"


def row_violation(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """w = values - upper above the interval, values - lower below it, 0 inside."""
    return np.where(values > upper, values - upper, np.where(values < lower, values - lower, 0.0))


class HQPStatus(enum.Enum):
    """Outcome of a hierarchical solve."""

    OPTIMAL = "optimal"
    ITERATION_LIMIT = "iteration_limit"  # best point so far returned; levels may be suboptimal
    LEVEL_FAILURE = "level_failure"  # a backend gave up on some level (e.g. DAQP exit 3)
    NUMERICAL_FAILURE = "numerical_failure"


@dataclass
class HQPSolution:
    """Result of :func:`dynstack.hqp.solve`.

    Attributes:
        x: (n,) the solution.
        violations: one (m_k,) array per level, the signed row violation w_k at x.
        status: :class:`HQPStatus`.
        iterations: backend-specific count (active-set changes for ``active_set``).
        active_set: opaque warm-start object, pass back as ``warm_start`` (None if unsupported).
        solver: name of the backend.
    """

    x: np.ndarray
    violations: list[np.ndarray]
    status: HQPStatus
    iterations: int
    active_set: Any = None
    solver: str = ""
    info: dict = field(default_factory=dict)

    @property
    def level_costs(self) -> np.ndarray:
        """Squared violation norm per level, ||w_k||^2."""
        return np.array([float(w @ w) for w in self.violations])


class StackedProblem(NamedTuple):
    """The levels stacked: rows ``ends[k]:ends[k+1]`` of A belong to level k (immutable;
    a NamedTuple, built in a fraction of a frozen dataclass's time on every solve).
    ``damping``: λ_k of each level (module docstring), or None: no level is damped."""

    A: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    ends: np.ndarray
    names: tuple[str, ...]
    damping: np.ndarray | None = None

    def damping_or_zeros(self) -> np.ndarray:
        """λ_k of every level, zeros when no level is damped."""
        return np.zeros(len(self.ends) - 1) if self.damping is None else self.damping

    @property
    def n(self) -> int:
        return self.A.shape[1]

    def level_rows(self, k: int) -> slice:
        return slice(int(self.ends[k]), int(self.ends[k + 1]))

    def violations(self, x: np.ndarray) -> list[np.ndarray]:
        w = row_violation(self.A @ x, self.lower, self.upper)
        return [w[self.level_rows(k)].copy() for k in range(len(self.names))]


def _label(k: int, name: str) -> str:
    return f"level {k} ({name!r})" if name else f"level {k}"


@njit(cache=True, fastmath={"reassoc"})
def stacked_valid(A, lower, upper, ends):
    """True when the stacked levels are valid, in one compiled pass (also called from the
    kernels that write levels): ``ends`` = [0, ..., rows] non-decreasing (consecutive
    levels), A finite, bounds not NaN, lower < +inf, upper > -inf, lower <= upper.

    A is checked by summing A * 0 (NaN as soon as one entry is NaN or ±inf): one loop
    without an early exit over A's entries in memory order (``ravel``, a view of a
    C-contiguous A), whose sum LLVM vectorises once reassociation is allowed (the only
    fast-math flag: NaN and inf keep their meaning). 116 × 44: 3.6 µs with an early exit,
    1.8 row by row, 0.6 over the flat entries."""
    if ends.shape[0] < 2 or ends[0] != 0 or ends[-1] != A.shape[0]:
        return False
    for k in range(ends.shape[0] - 1):
        if ends[k + 1] < ends[k]:
            return False
    entries = A.ravel()
    total = 0.0
    for j in range(entries.shape[0]):
        total += entries[j] * 0.0
    if total != 0.0:
        return False
    for i in range(lower.shape[0]):
        lo, up = lower[i], upper[i]
        if not (lo <= up) or lo == np.inf or up == -np.inf:  # NaN fails lo <= up
            return False
    return True


def _stack_if_valid(levels: list) -> StackedProblem | None:
    """Fast path of :func:`validate_levels`: per-level shape checks only (one pass that
    also gathers the arrays), then one compiled check over the stacked arrays. Returns None
    when anything is wrong (the slow path then names the level and row)."""
    if not isinstance(levels[0], Level):
        return None
    n = levels[0].A.shape[-1]
    ends, As, lowers, uppers, names, dampings = [0], [], [], [], [], []
    rows = 0
    for level in levels:
        if not isinstance(level, Level):
            return None
        A, lower, upper = level.A, level.lower, level.upper
        shape = A.shape
        if len(shape) != 2 or shape[1] != n:
            return None
        m = shape[0]
        if lower.shape != (m,) or upper.shape != (m,):
            return None
        rows += m
        ends.append(rows)
        As.append(A)
        lowers.append(lower)
        uppers.append(upper)
        names.append(level.name)
        dampings.append(level.damping)
    if len(levels) == 1:
        A = As[0]
        if not (A.flags.c_contiguous and A.dtype == np.float64):
            A = np.ascontiguousarray(A, dtype=np.float64)
        lower, upper = lowers[0], uppers[0]
    else:
        A = np.concatenate(As, axis=0)
        bounds = np.concatenate(lowers + uppers)  # one copy for both
        lower, upper = bounds[:rows], bounds[rows:]
    ends = np.array(ends, dtype=np.int64)
    if A.dtype != np.float64 or lower.dtype != np.float64 or upper.dtype != np.float64:
        return None
    if not stacked_valid(A, lower, upper, ends):
        return None
    damping = _check_damping(dampings, names) if any(dampings) else None
    return StackedProblem(A, lower, upper, ends, tuple(names), damping)


def checked_damping(value, label: str) -> float:
    """``value`` as a damping λ: a finite float ≥ 0.

    Raises:
        ValueError: anything else, naming ``label`` (the level).
    """
    try:
        damping = float(value)
    except (TypeError, ValueError):
        damping = float("nan")
    if not (np.isfinite(damping) and damping >= 0.0):
        raise ValueError(f"{label}: damping must be a finite number ≥ 0, got {value!r}")
    return damping


def _check_damping(damping, names) -> np.ndarray | None:
    """The validated ``damping`` of levels ``names``: a float64 array, or None when it is
    None or all zeros (no level damped).

    Raises:
        ValueError: not one finite λ ≥ 0 per level, naming the level.
    """
    if damping is None:
        return None
    given = list(np.ravel(np.asarray(damping, dtype=object)))
    if len(given) != len(names):
        raise ValueError(f"damping has {len(given)} values for {len(names)} levels")
    values = np.array([checked_damping(value, _label(k, names[k]))
                       for k, value in enumerate(given)])
    return values if values.any() else None


def validate_stacked(A, lower, upper, ends, names: Sequence[str] = (),
                     damping=None) -> StackedProblem:
    """Check levels given already stacked (rows ``ends[k]:ends[k+1]`` of A are level k),
    with ``damping`` (one λ_k ≥ 0 per level, or None).

    The cheap entry point of a control loop that writes its levels into one array: one
    compiled pass over the values and the ends, no copy when A is C-contiguous float64. On
    bad input the levels are split and :func:`validate_levels` raises its ``ValueError``
    naming the level and row.
    """
    if type(A) is not np.ndarray:
        A = np.asarray(A)
    if type(lower) is not np.ndarray:
        lower = np.asarray(lower)
    if type(upper) is not np.ndarray:
        upper = np.asarray(upper)
    if type(ends) is not np.ndarray or ends.dtype != np.int64:
        ends = np.asarray(ends, dtype=np.int64)
    n_levels = ends.shape[0] - 1 if ends.ndim == 1 else 0
    names = tuple(names) if names else ("",) * max(n_levels, 0)
    if (
        A.ndim == 2 and A.dtype == np.float64 and lower.dtype == np.float64
        and upper.dtype == np.float64 and ends.ndim == 1
        and lower.shape == upper.shape == (A.shape[0],) and len(names) == n_levels
        and stacked_valid(A, lower, upper, ends)
    ):
        if not A.flags.c_contiguous:
            A = np.ascontiguousarray(A)
        return StackedProblem(A, lower, upper, ends, names, _check_damping(damping, names))
    if not (A.ndim == 2 and ends.ndim == 1 and _ends_split(ends, A.shape[0])):
        raise ValueError(f"ends {ends.tolist()} do not split the {A.shape[0] if A.ndim else 0} "
                         "rows of A into consecutive levels")
    if len(names) != n_levels:
        raise ValueError(f"{len(names)} names for {n_levels} levels")
    bounds = ends.tolist()
    checked = _check_damping(damping, names)
    dampings = checked if checked is not None else np.zeros(len(names))
    levels = [Level(A[bounds[k]:bounds[k + 1]], lower[bounds[k]:bounds[k + 1]],
                    upper[bounds[k]:bounds[k + 1]], name=names[k], damping=dampings[k])
              for k in range(len(names))]
    return validate_levels(levels)


def _ends_split(ends, rows) -> bool:
    """True when ``ends`` = [0, ..., rows] is non-decreasing (consecutive levels); the slow
    path's check, for the message."""
    values = ends.tolist()
    return (len(values) >= 2 and values[0] == 0 and values[-1] == rows
            and all(b >= a for a, b in pairwise(values)))


def validate_levels(levels: Sequence[Level]) -> StackedProblem:
    """Check the levels and stack them.

    Raises:
        ValueError: empty list, non-Level entries, shapes that disagree, column counts that
            differ between levels, NaN/inf in A, NaN bounds, ``lower > upper``, a damping
            that is not a finite number ≥ 0; the message names the level and the row.
    """
    levels = list(levels)
    if not levels:
        raise ValueError("levels is empty: expected at least one Level")
    problem = _stack_if_valid(levels)
    if problem is not None:
        return problem
    # slow path: something is wrong, find the first offending level and row for the message
    n = None
    for k, level in enumerate(levels):
        if not isinstance(level, Level):
            raise ValueError(f"levels[{k}] is {type(level).__name__}, expected Level")
        label = _label(k, level.name)
        A, lo, up = level.A, level.lower, level.upper
        if A.ndim != 2:
            raise ValueError(f"{label}: A has {A.ndim} dimensions, expected 2")
        m = A.shape[0]
        if n is None:
            n = A.shape[1]
        elif A.shape[1] != n:
            raise ValueError(f"{label}: A has {A.shape[1]} columns, expected {n} like level 0")
        if lo.shape != (m,) or up.shape != (m,):
            raise ValueError(
                f"{label}: lower has shape {lo.shape} and upper {up.shape}, expected ({m},)"
            )
        bad = ~np.isfinite(A)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise ValueError(f"{label} row {i}: A[{i}, {j}] = {A[i, j]}, expected a finite number")
        for what, b in (("lower", lo), ("upper", up)):
            if np.isnan(b).any():
                i = int(np.flatnonzero(np.isnan(b))[0])
                raise ValueError(f"{label} row {i}: {what} is NaN")
        if (lo == np.inf).any() or (up == -np.inf).any():
            i = int(np.flatnonzero((lo == np.inf) | (up == -np.inf))[0])
            raise ValueError(f"{label} row {i}: bounds [{lo[i]}, {up[i]}] admit no value")
        if (lo > up).any():
            i = int(np.flatnonzero(lo > up)[0])
            raise ValueError(f"{label} row {i}: lower ({lo[i]}) > upper ({up[i]})")
    ends = np.zeros(len(levels) + 1, dtype=np.int64)
    ends[1:] = np.cumsum([level.n_rows for level in levels])
    names = tuple(level.name for level in levels)
    return StackedProblem(
        A=np.ascontiguousarray(np.vstack([level.A for level in levels]).reshape(-1, n)),
        lower=np.concatenate([level.lower for level in levels]),
        upper=np.concatenate([level.upper for level in levels]),
        ends=ends,
        names=names,
        damping=_check_damping([level.damping for level in levels], names),
    )
