"""What a task gives the compiled cycle: its rows as a row-writer kind and parameters.

A task whose rows a numba row writer of :mod:`dynstack.tasks._row_writers` can write
implements ``Task.compiled_rows(robot, contacts)`` (the description below) and
``Task.compiled_key()`` (the objects that description was made from). The compiled cycle
(:mod:`dynstack.compiled_cycle`) keeps a description while every object of the task's
key is still the one it was made from (gains and references are replaced by assignment,
never changed in place: gain arrays are read-only) and asks again otherwise.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from dynstack.tasks.trajectories import Constant, MinJerk, MinJerkSE3


class CompiledRows(NamedTuple):
    """A task's rows for :func:`dynstack.tasks._row_writers.write_task_rows`.

    Attributes:
        kind: the row writer (``_row_writers.SE3``, ``COM``, ...; their docstrings give the
            layout of ints, floats and the sample).
        frame: the frame whose ``Robot.frame_motion`` the writer reads, or None.
        n_rows: the number of rows.
        ints: int64 parameters.
        floats: float64 parameters.
        n_samples: the size of the reference sample of a cycle.
        sample: ``sample(t, out)`` writes the reference sample at time t into ``out``
            (n_samples,).
        constant: the sample does not depend on t (a constant reference): it is written
            once, when the description is taken.
        weight: the rows are multiplied by it (``Weighted``).
        trajectory: the reference trajectory ``sample`` reads, when the compiled cycle may
            sample it itself (a :class:`MinJerk` or :class:`MinJerkSE3`, not a subclass,
            whose samples are the layout above, :func:`trajectory_data`); None or another
            object: ``sample`` is called.
    """

    kind: int
    frame: str | None
    n_rows: int
    ints: np.ndarray
    floats: np.ndarray
    n_samples: int
    sample: Callable[[float, np.ndarray], None]
    constant: bool
    weight: float = 1.0
    trajectory: object = None


NO_TRAJECTORY, VECTOR_MIN_JERK, SE3_MIN_JERK = 0, 1, 2
"""Trajectory kinds the row writers sample (:func:`_row_writers.sample_trajectories`)."""


def trajectory_data(rows: CompiledRows):
    """(kind, number of keyframes, float data) of ``rows.trajectory`` for the compiled
    sampling, or None when ``sample`` must be called instead. The data: MinJerk, the
    times, keyframes (n × d) and their differences; MinJerkSE3, the times, positions
    (n × 3), position differences, rotations (n × 3 × 3) and rotation-vector differences."""
    trajectory = rows.trajectory
    if type(trajectory) is MinJerk and trajectory._columns.shape[1] * 3 == rows.n_samples:
        return (VECTOR_MIN_JERK, trajectory.times.shape[0],
                float_parameters(trajectory.times, trajectory._columns, trajectory._deltas))
    if type(trajectory) is MinJerkSE3 and rows.n_samples == 28:
        return (SE3_MIN_JERK, trajectory.times.shape[0],
                float_parameters(trajectory.times, trajectory._positions,
                                 trajectory._position_deltas, trajectory._rotations,
                                 trajectory._rotation_deltas))
    return None


def _defining_class(cls, attribute: str):
    return next(klass for klass in cls.__mro__ if attribute in klass.__dict__)


def has_row_writer(task) -> bool:
    """True when ``task.compiled_rows`` describes the rows of its ``compute``: both are
    defined by the same class (a subclass that overrides ``compute`` alone has none)."""
    from dynstack.tasks.base import Task

    cls = type(task)
    writer = _defining_class(cls, "compiled_rows")
    return writer is not Task and writer is _defining_class(cls, "compute")


def no_sample(t: float, out: np.ndarray) -> None:
    """The sample of a task without reference (nothing to write)."""


def _constant_block_rows(kind: int, block, rows) -> CompiledRows:
    """The description of constant rows ``block`` (m × width) on one variable, with the
    bounds of ``rows`` (a task's TaskRows): the layout of ``_row_writers.TORQUE_ROWS`` and
    ``FORCE_ROWS``."""
    return CompiledRows(kind, None, rows.lower.shape[0], int_parameters(),
                        float_parameters(block, rows.lower, rows.upper), 0, no_sample, True)


def constant_torque_rows(rows) -> CompiledRows:
    """The description of constant rows on τ only (``rows``: the task's TaskRows)."""
    from dynstack.tasks import _row_writers

    return _constant_block_rows(_row_writers.TORQUE_ROWS, rows.E_tau, rows)


def constant_force_rows(rows, contacts) -> CompiledRows:
    """The description of constant rows on the point forces only (``rows``: the task's
    TaskRows for the active ``contacts``, its E_f blocks placed in their columns)."""
    from dynstack.tasks import _row_writers

    m = rows.lower.shape[0]
    blocks = [rows.E_f.get(name, np.zeros((m, contact.n_forces)))
              for name, contact in contacts.items()]
    return _constant_block_rows(_row_writers.FORCE_ROWS, np.hstack(blocks), rows)


def int_parameters(*parts) -> np.ndarray:
    """The int64 concatenation of index arrays (a task's ``ints``)."""
    return np.concatenate([np.asarray(part, dtype=np.int64).ravel() for part in parts]
                          + [np.zeros(0, dtype=np.int64)])


def float_parameters(*parts) -> np.ndarray:
    """The float64 concatenation of scalars and arrays, row-major (a task's ``floats``)."""
    return np.concatenate([np.asarray(part, dtype=float).ravel() for part in parts]
                          + [np.zeros(0)])


def vector_sampler(sample: Callable, size: int) -> Callable[[float, np.ndarray], None]:
    """``sample(t, out)`` from a ``t -> (value, velocity, acceleration)`` sampler of
    (size,) arrays: out = (value, velocity, acceleration), 3 × size."""

    def write(t: float, out: np.ndarray) -> None:
        value, velocity, acceleration = sample(t)
        out[:size] = value
        out[size : 2 * size] = velocity
        out[2 * size :] = acceleration

    return write


def is_constant(reference) -> bool:
    """True for a :class:`Constant` reference (its sample does not depend on t)."""
    return isinstance(reference, Constant)
