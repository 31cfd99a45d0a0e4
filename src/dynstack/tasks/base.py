"""Rows on the physical variables and the task base class.

Every task and constraint of dynstack is written once, as linear rows on the physical
variables (q̈, τ, f) (see ``DESIGN.md``)::

    lower <= E_qdd q̈ + E_tau τ + Σ_c E_f[c] f_c <= upper

with q̈ the generalized accelerations (nv), τ the actuated torques (na) and f_c the
stacked 3D point forces of contact ``c`` (3k, world frame, applied by the environment on
the robot). Equality rows have ``lower == upper``. Each formulation projects these rows
on its own variable by its affine maps; a task never knows which formulation runs it.

Conventions shared by the tasks:

- A task feature e(q) with Jacobian J and drift J̇ q̇ (the feature's second derivative
  at q̈ = 0) gives the rows of eq. (3) with a PD reference acceleration::

      J q̈ = ë* − J̇ q̇,   ë* = ë_ref + kd (ė_ref − ė) + kp (e_ref − e)

- ``Task.error`` returns reference minus current (so ``kp * error`` is the
  proportional term). Spatial quantities are in world axes, (linear, angular), as the
  Robot's LOCAL_WORLD_ALIGNED Jacobians.
- Tasks read the Robot's cache only (no Pinocchio algorithm is called in a task).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence

import numpy as np


class TaskRows:
    """Rows ``lower <= E_qdd q̈ + E_tau τ + Σ_c E_f[c] f_c <= upper``.

    Args:
        E_qdd: (m, nv) block on q̈, or None when the rows do not involve q̈.
        E_tau: (m, na) block on τ, or None.
        E_f: dict contact name -> (m, 3k) block on that contact's point forces, or None.
        lower: (m,) lower bounds, ``-inf`` allowed.
        upper: (m,) upper bounds, ``+inf`` allowed; ``lower == upper`` for equalities.

    The constructor validates what it can without the robot (2-D blocks with m rows,
    finite blocks, no NaN bound, ``lower <= upper``) and raises ``ValueError`` naming the
    argument; :meth:`check` adds the widths (nv, na, 3k). Tasks that build consistent
    rows every control cycle use :meth:`unchecked` to skip these checks.

    The arrays of the rows a task returns may be shared, never to be modified in place:
    views of the Robot's cache (e.g. the selected rows of a frame Jacobian), or
    constant read-only arrays kept by the task (selection matrices, torque bounds). What
    changes from cycle to cycle is a new array at every call, never a buffer
    overwritten later, so rows stay valid when kept across cycles.
    """

    __slots__ = ("E_qdd", "E_tau", "E_f", "lower", "upper")

    def __init__(self, E_qdd=None, E_tau=None, E_f=None, lower=None, upper=None):
        if lower is None or upper is None:
            raise ValueError("lower and upper are required (use lower == upper for equalities)")
        lower = np.array(lower, dtype=float, ndmin=1)
        upper = np.array(upper, dtype=float, ndmin=1)
        if lower.ndim != 1:
            raise ValueError(f"lower has shape {lower.shape}, expected (m,)")
        m = lower.shape[0]
        if upper.shape != (m,):
            raise ValueError(f"upper has shape {upper.shape}, expected ({m},) like lower")
        if np.isnan(lower).any():
            raise ValueError("lower contains NaN")
        if np.isnan(upper).any():
            raise ValueError("upper contains NaN")
        inverted = np.flatnonzero(lower > upper)
        if inverted.size:
            i = inverted[0]
            raise ValueError(
                f"lower > upper on row {i} ({lower[i]} > {upper[i]}); "
                f"{inverted.size} inverted row(s) in total"
            )
        blocks = {}
        for argname, block in (("E_qdd", E_qdd), ("E_tau", E_tau)):
            blocks[argname] = None if block is None else _as_row_block(argname, block, m)
        if E_f is not None:
            if not isinstance(E_f, Mapping):
                raise ValueError(
                    f"E_f must be a dict contact name -> block, got {type(E_f).__name__}"
                )
            E_f = {name: _as_row_block(f"E_f[{name!r}]", block, m) for name, block in E_f.items()}
            if not E_f:
                E_f = None
        if blocks["E_qdd"] is None and blocks["E_tau"] is None and E_f is None:
            raise ValueError("at least one of E_qdd, E_tau, E_f must be given")
        self.E_qdd = blocks["E_qdd"]
        self.E_tau = blocks["E_tau"]
        self.E_f = E_f
        self.lower = lower
        self.upper = upper

    @classmethod
    def unchecked(cls, E_qdd=None, E_tau=None, E_f=None, lower=None, upper=None) -> TaskRows:
        """Rows built by a task that guarantees their consistency (no validation, no copy)."""
        rows = cls.__new__(cls)
        rows.E_qdd = E_qdd
        rows.E_tau = E_tau
        rows.E_f = E_f
        rows.lower = lower
        rows.upper = upper
        return rows

    @property
    def n_rows(self) -> int:
        return self.lower.shape[0]

    @property
    def is_equality(self) -> bool:
        """True when every row is an equality (``lower == upper``)."""
        return bool(np.array_equal(self.lower, self.upper))

    def check(self, nv: int, na: int, contacts: Mapping | None = None) -> None:
        """Validate the block widths against the robot (nv, na) and the active contacts.

        Args:
            nv: size of q̈.
            na: number of actuated joints (size of τ).
            contacts: the active contacts (name -> Contact); when given, every key of
                ``E_f`` must be one of them with a block of width ``3 k``.

        Raises:
            ValueError: naming the block whose shape is wrong or which is not finite.
        """
        m = self.n_rows
        for argname, block, width in (("E_qdd", self.E_qdd, nv), ("E_tau", self.E_tau, na)):
            if block is not None:
                _check_block(argname, block, m, width)
        for name, block in (self.E_f or {}).items():
            if contacts is None:
                _check_block(f"E_f[{name!r}]", block, m, block.shape[-1])
                continue
            if name not in contacts:
                raise ValueError(
                    f"E_f refers to contact {name!r}, which is not active "
                    f"(active: {sorted(contacts)})"
                )
            _check_block(f"E_f[{name!r}]", block, m, contacts[name].n_forces)
        if np.isnan(self.lower).any() or np.isnan(self.upper).any():
            raise ValueError("lower/upper contain NaN")
        if (self.lower > self.upper).any():
            raise ValueError("lower > upper on some rows")

    def __repr__(self) -> str:
        used = [n for n in ("E_qdd", "E_tau") if getattr(self, n) is not None]
        if self.E_f:
            used.append(f"E_f{sorted(self.E_f)}")
        kind = "equality" if self.is_equality else "inequality"
        return f"TaskRows({self.n_rows} {kind} rows on {', '.join(used)})"


def _as_row_block(argname: str, block, m: int) -> np.ndarray:
    block = np.array(block, dtype=float)
    if block.ndim != 2 or block.shape[0] != m:
        raise ValueError(
            f"{argname} has shape {block.shape}, expected ({m}, n) with m = len(lower)"
        )
    if not np.isfinite(block).all():
        raise ValueError(f"{argname} contains NaN or inf")
    return block


def _check_block(argname: str, block: np.ndarray, m: int, width: int) -> None:
    if block.shape != (m, width):
        raise ValueError(f"{argname} has shape {block.shape}, expected ({m}, {width})")
    if not np.isfinite(block).all():
        raise ValueError(f"{argname} contains NaN or inf")


class Task(ABC):
    """A task of the stack: rows on (q̈, τ, f) recomputed every control cycle.

    Subclasses take the robot as the first constructor argument, register the frames they
    read (``robot.register_frame``, which raises ``ValueError`` with close matches for an
    unknown frame) and implement :meth:`compute`. Gains and references are plain
    attributes that may be changed between cycles.

    Attributes:
        name: the task's name (for logs and stacks).
        frames: the frame names the task reads.
    """

    def __init__(self, robot, name: str, frames: Sequence[str] = ()):
        self.name = str(name)
        self.frames = tuple(frames)
        for frame in self.frames:
            robot.register_frame(frame)

    @abstractmethod
    def compute(self, robot, contacts: Mapping, t: float) -> TaskRows:
        """The task rows at the robot's last ``update`` and time ``t``.

        Args:
            robot: the ``dynstack.robot.Robot`` after ``update(q, v)``.
            contacts: the active contacts, name -> ``Contact``, in order.
            t: the time in seconds (samples the reference trajectories).
        """

    def error(self, robot, t: float) -> np.ndarray | None:
        """The task error (reference minus current) for plots and logs; None if none."""
        return None

    def compiled_rows(self, robot, contacts):
        """The rows of :meth:`compute` as a numba row writer's description
        (:class:`dynstack.tasks.compiled.CompiledRows`) for the active ``contacts`` (name
        -> Contact, in order), or None (the default) when no row writer computes them: a
        stack with such a task runs the generic cycle."""
        return None

    def compiled_key(self) -> tuple:
        """The objects :meth:`compiled_rows` reads (gains, references, limits): its
        description stays valid while each is still the same object."""
        return ()

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"
