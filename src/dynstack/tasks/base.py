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

import math

from collections.abc import Mapping, Sequence
from typing import NamedTuple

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

    __slots__ = ("E_qdd", "E_tau", "E_f", "lower", "upper", "_finite")

    def __init__(self, E_qdd=None, E_tau=None, E_f=None, lower=None, upper=None):
        if lower is None or upper is None:
            raise ValueError("lower and upper are required (use lower == upper for equalities)")
        lower = _bounds("lower", lower)
        upper = lower if upper is lower else _bounds("upper", upper)
        m = lower.shape[0]
        if upper.shape != (m,):
            raise ValueError(f"upper has shape {upper.shape}, expected ({m},) like lower")
        if upper is not lower:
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
        self._finite = True

    @classmethod
    def unchecked(cls, E_qdd=None, E_tau=None, E_f=None, lower=None, upper=None) -> TaskRows:
        """Rows built by a task that guarantees their consistency (no validation, no copy;
        :meth:`check` then checks every value)."""
        rows = cls.__new__(cls)
        rows.E_qdd = E_qdd
        rows.E_tau = E_tau
        rows.E_f = E_f
        rows.lower = lower
        rows.upper = upper
        rows._finite = False
        return rows

    @property
    def n_rows(self) -> int:
        return self.lower.shape[0]

    @property
    def is_equality(self) -> bool:
        """True when every row is an equality (``lower == upper``)."""
        return bool(np.array_equal(self.lower, self.upper))

    def check(self, nv: int, na: int, contacts: Mapping | None = None,
              values: bool | None = None) -> None:
        """Validate the shapes against the robot (nv, na) and the active contacts, and the
        values (finite blocks, no NaN bound, ``lower <= upper``) when ``values`` is True;
        by default, only for rows made by :meth:`unchecked` (the constructor checked them).

        Args:
            nv: size of q̈.
            na: number of actuated joints (size of τ).
            contacts: the active contacts (name -> Contact); when given, every key of
                ``E_f`` must be one of them with a block of width ``3 k``.
            values: check the values too (default: ``not`` validated at construction).

        Raises:
            ValueError: naming the block or bound whose shape or values are wrong.
        """
        m = self.n_rows
        if values is None:
            values = not self._finite
        for argname, block, width in (("E_qdd", self.E_qdd, nv), ("E_tau", self.E_tau, na)):
            if block is not None:
                _check_block(argname, block, m, width, values)
        for name, block in (self.E_f or {}).items():
            if contacts is None:
                _check_block(f"E_f[{name!r}]", block, m, block.shape[-1], values)
                continue
            if name not in contacts:
                raise ValueError(
                    f"E_f refers to contact {name!r}, which is not active "
                    f"(active: {sorted(contacts)})"
                )
            _check_block(f"E_f[{name!r}]", block, m, contacts[name].n_forces, values)
        for argname, bound in (("lower", self.lower), ("upper", self.upper)):
            if getattr(bound, "shape", None) != (m,):
                raise ValueError(f"{argname} has shape {getattr(bound, 'shape', None)}, "
                                 f"expected ({m},)")
        if values:
            if _has_nan(self.lower) or _has_nan(self.upper):
                raise ValueError("lower/upper contain NaN")
            if self.upper is not self.lower and (self.lower > self.upper).any():
                raise ValueError("lower > upper on some rows")

    def __repr__(self) -> str:
        used = [n for n in ("E_qdd", "E_tau") if getattr(self, n) is not None]
        if self.E_f:
            used.append(f"E_f{sorted(self.E_f)}")
        kind = "equality" if self.is_equality else "inequality"
        return f"TaskRows({self.n_rows} {kind} rows on {', '.join(used)})"


def _bounds(argname: str, values) -> np.ndarray:
    array = np.asarray(values, dtype=float)
    if array.ndim == 0:
        array = array.reshape(1)
    if array.ndim != 1:
        raise ValueError(f"{argname} has shape {array.shape}, expected (m,)")
    if _has_nan(array):
        raise ValueError(f"{argname} contains NaN")
    return array


def _has_nan(vector: np.ndarray) -> bool:
    """True when the vector has a NaN (v·v is NaN exactly then: ±inf squares to +inf)."""
    return math.isnan(vector @ vector)


def _finite(block: np.ndarray) -> bool:
    """True when every entry of the 2-D block is finite (one product screens the common
    case; an overflow to inf falls back to the entrywise test)."""
    flat = block.reshape(-1)
    return math.isfinite(flat @ flat) or bool(np.isfinite(block).all())


def _as_row_block(argname: str, block, m: int) -> np.ndarray:
    block = np.asarray(block, dtype=float)
    if block.ndim != 2 or block.shape[0] != m:
        raise ValueError(
            f"{argname} has shape {block.shape}, expected ({m}, n) with m = len(lower)"
        )
    if not _finite(block):
        raise ValueError(f"{argname} contains NaN or inf")
    return block


def _check_block(argname: str, block, m: int, width: int, values: bool) -> None:
    shape = getattr(block, "shape", None)
    if shape != (m, width):
        raise ValueError(f"{argname} has shape {shape}, expected ({m}, {width})")
    if values and not _finite(block):
        raise ValueError(f"{argname} contains NaN or inf")


class RowLayout(NamedTuple):
    """The shape of a task's rows: their number and the variables they involve."""

    n_rows: int
    on_tau: bool = False
    on_forces: bool = False
    on_qdd: bool = True


class RowBlock:
    """A task's slice of the cycle's stacked rows, written in place by
    :meth:`Task.write_rows`: ``lower <= E_qdd q̈ + E_tau τ + E_f f <= upper``.

    Attributes:
        E_qdd: (m, nv) view, zero when the task is called.
        E_tau: (m, na) view, zero when called; None when no task of the stack is on τ.
        E_f: (m, 3K) view on the point forces of every active contact, in order, zero
            when called; None when no task of the stack is on f.
        force_columns: contact name -> its columns of ``E_f``.
        lower, upper: (m,) views, to be written entirely (``upper = lower`` for
            equalities).
    """

    __slots__ = ("E_qdd", "E_tau", "E_f", "force_columns", "lower", "upper", "on_qdd")

    def __init__(self, E_qdd, E_tau, E_f, force_columns, lower, upper, on_qdd=True):
        self.E_qdd, self.E_tau, self.E_f = E_qdd, E_tau, E_f
        self.force_columns = force_columns
        self.lower, self.upper = lower, upper
        self.on_qdd = on_qdd

    @classmethod
    def empty(cls, layout: RowLayout, nv: int, na: int, contacts: Mapping) -> RowBlock:
        """A zeroed block of its own for ``layout`` (what :meth:`Task.compute` fills)."""
        m = layout.n_rows
        columns, E_f = {}, None
        if layout.on_forces:
            start = 0
            for name, contact in contacts.items():
                columns[name] = slice(start, start + contact.n_forces)
                start += contact.n_forces
            E_f = np.zeros((m, start))
        return cls(np.zeros((m, nv)), np.zeros((m, na)) if layout.on_tau else None, E_f,
                   columns, np.zeros(m), np.zeros(m), layout.on_qdd)

    def rows(self) -> TaskRows:
        """The block as a ``TaskRows`` (its arrays, not copies; no q̈ block for rows that
        are not on q̈)."""
        E_f = None
        if self.E_f is not None:
            E_f = {name: self.E_f[:, columns] for name, columns in self.force_columns.items()}
        return TaskRows.unchecked(E_qdd=self.E_qdd if self.on_qdd else None, E_tau=self.E_tau,
                                  E_f=E_f,
                                  lower=self.lower, upper=self.upper)

    def scale(self, weight: float) -> None:
        """Multiply the block, bounds included, by ``weight``."""
        for array in (self.E_qdd, self.E_tau, self.E_f, self.lower, self.upper):
            if array is not None:
                array *= weight


class Task:
    """A task of the stack: rows on (q̈, τ, f) recomputed every control cycle.

    Subclasses take the robot as the first constructor argument, register the frames they
    read (``robot.register_frame``, which raises ``ValueError`` with close matches for an
    unknown frame) and implement one of two equivalent ways to give their rows:

    - :meth:`compute`, which returns them as a ``TaskRows`` (the simple way; the cycle
      checks them and copies them into the task's slice of the stacked rows);
    - or :meth:`row_layout` and :meth:`write_rows`, which fills the task's slice in place
      (the fast way, the built-in tasks'; :meth:`compute` then comes from it).

    Either way the task runs on the one control cycle (``Controller.step``). Gains and
    references are plain attributes that may be changed between cycles.

    Attributes:
        name: the task's name (for logs and stacks).
        frames: the frame names the task reads.
    """

    def __init__(self, robot, name: str, frames: Sequence[str] = ()):
        if not (_overrides(type(self), "compute") or _overrides(type(self), "write_rows")):
            raise TypeError(f"{type(self).__name__} must implement compute() or write_rows()")
        self.name = str(name)
        self.frames = tuple(frames)
        for frame in self.frames:
            robot.register_frame(frame)

    def compute(self, robot, contacts: Mapping, t: float) -> TaskRows:
        """The task rows at the robot's last ``update`` and time ``t``.

        Args:
            robot: the ``dynstack.robot.Robot`` after ``update(q, v)``.
            contacts: the active contacts, name -> ``Contact``, in order.
            t: the time in seconds (samples the reference trajectories).

        The default writes :meth:`write_rows` into a block of its own.
        """
        block = RowBlock.empty(self.row_layout(robot, contacts), robot.nv, robot.na, contacts)
        self.write_rows(robot, contacts, t, block)
        return block.rows()

    def row_layout(self, robot, contacts: Mapping) -> RowLayout:
        """The number of rows and the variables they involve for the active ``contacts``,
        at the robot's last update (the default asks :meth:`compute` at t = 0)."""
        rows = self.compute(robot, contacts, 0.0)
        if not isinstance(rows, TaskRows):
            raise ValueError(f"compute() returned {type(rows).__name__}, expected TaskRows")
        return RowLayout(rows.n_rows, rows.E_tau is not None, bool(rows.E_f),
                         rows.E_qdd is not None)

    def write_rows(self, robot, contacts: Mapping, t: float, block: RowBlock) -> None:
        """Write the rows of :meth:`compute` into ``block`` (zero when called, of the
        shape :meth:`row_layout` gives); the default copies :meth:`compute`'s rows."""
        copy_rows(self.compute(robot, contacts, t), block)

    def writes_in_place(self) -> bool:
        """True when :meth:`write_rows` is the task's own, False when its rows come from
        :meth:`compute` (alone, or overridden below the class that writes them): the
        cycle then checks them (:func:`checked_copy`)."""
        cls = type(self)
        writer, computer = _definer(cls, "write_rows"), _definer(cls, "compute")
        return writer is not Task and (computer is Task or issubclass(writer, computer))

    def error(self, robot, t: float) -> np.ndarray | None:
        """The task error (reference minus current) for plots and logs; None if none."""
        return None

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


def _definer(cls, attribute: str):
    return next(klass for klass in cls.__mro__ if attribute in klass.__dict__)


def _overrides(cls, attribute: str) -> bool:
    return _definer(cls, attribute) is not Task


def copy_rows(rows: TaskRows, block: RowBlock) -> None:
    """Copy ``rows`` into ``block`` (trusted to have its shape)."""
    if rows.E_qdd is not None:
        block.E_qdd[:] = rows.E_qdd
    if rows.E_tau is not None:
        block.E_tau[:] = rows.E_tau
    for name, forces in (rows.E_f or {}).items():
        block.E_f[:, block.force_columns[name]] = forces
    block.lower[:] = rows.lower
    block.upper[:] = rows.upper


class LayoutChanged(Exception):
    """A task's rows no longer fit the layout the stack was planned with (another number
    of rows, or rows on τ or f that the plan has no room for): plan the stack again."""


def checked_copy(rows, block: RowBlock, nv: int, na: int, contacts: Mapping) -> None:
    """Copy a task's ``rows`` (from its ``compute``) into ``block`` after checking their
    shapes (their values are checked by :func:`invalid_values`, when the cycle's levels
    turn out invalid: a NaN reaches them whatever the formulation).

    Raises LayoutChanged when they do not fit the block, and ValueError for rows that are
    not a ``TaskRows``, or have a block of the wrong width.
    """
    if not isinstance(rows, TaskRows):
        raise ValueError(f"compute() returned {type(rows).__name__}, expected TaskRows")
    if (rows.n_rows != block.lower.shape[0] or (rows.E_tau is not None and block.E_tau is None)
            or (rows.E_f and block.E_f is None)):
        raise LayoutChanged
    rows.check(nv, na, contacts, values=False)
    copy_rows(rows, block)


def invalid_values(block: RowBlock) -> str | None:
    """What is wrong with the values of a block (a NaN or inf in a row block, a NaN or an
    inverted bound), or None."""
    for argname, array in (("E_qdd", block.E_qdd), ("E_tau", block.E_tau), ("E_f", block.E_f)):
        if array is not None and not _finite(array):
            return f"{argname} contains NaN or inf"
    if _has_nan(block.lower) or _has_nan(block.upper):
        return "lower/upper contain NaN"
    inverted = np.flatnonzero(~(block.lower <= block.upper))
    if inverted.size:
        i = inverted[0]
        return f"lower > upper on row {i} ({block.lower[i]} > {block.upper[i]})"
    return None


def fill_rows(task, robot, contacts: Mapping, t: float, block: RowBlock) -> None:
    """The rows of ``task`` into ``block``: its own :meth:`Task.write_rows`, or its
    :meth:`Task.compute` checked (:func:`checked_copy`)."""
    if task.writes_in_place():
        task.write_rows(robot, contacts, t, block)
    else:
        checked_copy(task.compute(robot, contacts, t), block, robot.nv, robot.na, contacts)
