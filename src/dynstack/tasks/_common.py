"""Input validation and index bookkeeping shared by the task constructors."""

from __future__ import annotations

import difflib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from dynstack.tasks.trajectories import Constant, MinJerk, Sampled


def gain(argname: str, value, size: int) -> np.ndarray:
    """A non-negative gain as a (size,) array (a scalar is broadcast)."""
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be a number or an array, got {value!r}") from None
    if array.ndim > 1 or (array.ndim == 1 and array.shape[0] not in (1, size)):
        raise ValueError(f"{argname} has shape {array.shape}, expected a scalar or ({size},)")
    if not np.isfinite(array).all():
        raise ValueError(f"{argname} must be finite, got {value!r}")
    if (array < 0).any():
        raise ValueError(f"{argname} must be non-negative, got {value!r}")
    return np.broadcast_to(array, (size,)).copy()


class Gain:
    """A task's gain attribute (``kp``, ``kd``): every assignment is validated by
    :func:`gain` and stored as a float array of the task's size (a scalar is broadcast),
    the form the numba kernels read. The cycle reads it at every step.

    Args:
        size: the number of rows the gain weighs, or a function task -> that number.

    Only ``__set__`` is defined: reads come straight from the instance dictionary.
    """

    def __init__(self, size):
        self.size = size

    def __set_name__(self, owner, name: str) -> None:
        self.name = name

    def __set__(self, task, value) -> None:
        size = self.size(task) if callable(self.size) else self.size
        task.__dict__[self.name] = gain(self.name, value, size)


def positive(argname: str, value) -> float:
    """A strictly positive finite float."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be a positive number, got {value!r}") from None
    if not np.isfinite(number) or number <= 0:
        raise ValueError(f"{argname} must be a positive finite number, got {value!r}")
    return number


def vector(argname: str, value, size: int) -> np.ndarray:
    """A finite float vector of shape (size,)."""
    array = np.array(value, dtype=float)
    if array.shape != (size,):
        raise ValueError(f"{argname} has shape {array.shape}, expected ({size},)")
    if not np.isfinite(array).all():
        raise ValueError(f"{argname} contains NaN or inf")
    return array


@dataclass(frozen=True)
class JointSelection:
    """Selected actuated joints and their index bookkeeping.

    A row is one velocity dof of a selected joint (one per joint for one-dof joints).

    Attributes:
        joints: the joint names, in the order given.
        dofs: (m,) each row's index among the ``na`` actuated velocities.
        idx_v: (m,) each row's index in v.
        idx_q: (m,) each row's coordinate in q: the matching coordinate of an nq = nv
            joint; the joint's first coordinate for an nq ≠ nv joint (whose dof is no
            coordinate: its position differs through ``pin.difference``).
        configuration: (k,) the coordinates in q of the selected joints, joint after
            joint (k = m when every joint has nq = nv).
        vector_space: whether every selected joint has nq = nv (then q_ref − q,
            coordinate by coordinate, is ``pin.difference``).
    """

    joints: list[str]
    dofs: np.ndarray
    idx_v: np.ndarray
    idx_q: np.ndarray
    configuration: np.ndarray
    vector_space: bool


def actuated_joints(robot, joints: Sequence[str] | None, argname: str = "joints") -> JointSelection:
    """The :class:`JointSelection` of actuated joints ``joints``, in the order given
    (default: all of them, in velocity order).

    Raises:
        ValueError: a joint that is not actuated (with close matches), a repeated joint,
            a string instead of a list, or an empty list.
    """
    names = list(dict.fromkeys(robot.actuated_joint_names))
    if joints is None:
        joints = names
    elif isinstance(joints, str):
        raise ValueError(f"{argname} must be a list of joint names, got the string {joints!r}")
    joints = list(joints)
    if not joints:
        raise ValueError(f"{argname} is empty")
    if len(set(joints)) != len(joints):
        raise ValueError(f"{argname} contains repeated joints: {joints}")
    model = robot.model
    first_actuated = robot.nv - robot.na
    dofs, idx_v, idx_q, configuration = [], [], [], []
    vector_space = True
    for joint in joints:
        if joint not in names:
            close = difflib.get_close_matches(str(joint), names, n=3)
            hint = f"; did you mean {close}?" if close else ""
            raise ValueError(f"{argname}: {joint!r} is not an actuated joint of {robot.name}{hint}")
        model_joint = model.joints[model.getJointId(joint)]
        same = model_joint.nq == model_joint.nv
        vector_space = vector_space and same
        for k in range(model_joint.nv):
            idx_v.append(model_joint.idx_v + k)
            dofs.append(model_joint.idx_v + k - first_actuated)
            idx_q.append(model_joint.idx_q + (k if same else 0))
        configuration.extend(range(model_joint.idx_q, model_joint.idx_q + model_joint.nq))
    return JointSelection(joints, np.array(dofs, dtype=np.int64), np.array(idx_v, dtype=np.int64),
                          np.array(idx_q, dtype=np.int64), np.array(configuration, dtype=np.int64),
                          vector_space)


def compact_index(indices) -> slice | np.ndarray:
    """Integer indices as a slice when they are consecutive and increasing (indexing then
    gives a view instead of a copy), else as an index array."""
    indices = np.asarray(indices, dtype=int)
    if indices.size and (np.diff(indices) == 1).all():
        return slice(int(indices[0]), int(indices[-1]) + 1)
    return indices


def is_trajectory(value) -> bool:
    """True for objects with ``sample(t) -> (value, velocity, acceleration)``."""
    return callable(getattr(value, "sample", None))


def array_sampler(trajectory, size: int):
    """``trajectory.sample`` when it returns float arrays of shape (size,) (``Constant``,
    ``MinJerk`` and ``Sampled`` of vectors), else a wrapper broadcasting its samples to
    such arrays: what the numba kernels of the tasks take."""
    if (isinstance(trajectory, (Constant, MinJerk, Sampled))
            and np.shape(trajectory.sample(0.0)[0]) == (size,)):
        return trajectory.sample

    def sample(t: float):
        return tuple(np.broadcast_to(np.asarray(x, dtype=float), (size,))
                     for x in trajectory.sample(t))

    return sample


class VectorReference:
    """A task attribute holding a reference trajectory (``sample(t) -> (value, vel, acc)``);
    a constant vector of ``size`` is validated and wrapped in ``Constant`` on assignment.
    Stored as ``_<name>`` on the task, with ``_<name>_sample`` its :func:`array_sampler`."""

    def __init__(self, size: int):
        self.size = size

    def __set_name__(self, owner, name: str) -> None:
        self.name, self.private = name, "_" + name

    def __get__(self, task, owner=None):
        return self if task is None else getattr(task, self.private)

    def __set__(self, task, value) -> None:
        if not is_trajectory(value):
            value = Constant(vector(self.name, value, self.size))
        setattr(task, self.private, value)
        setattr(task, self.private + "_sample", array_sampler(value, self.size))

