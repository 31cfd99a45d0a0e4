"""Reference trajectories: ``sample(t) -> (value, velocity, acceleration)``.

Tasks accept either a constant reference or any object with this ``sample`` method.
For placements the value is a ``pin.SE3`` and velocity/acceleration are 6-vectors in
world axes, (linear, angular), i.e. the time derivatives of the frame origin's world
position and the world angular velocity and its derivative (the LOCAL_WORLD_ALIGNED
convention of ``Robot.velocity``/``Robot.drift``).

Before the first keyframe time the first keyframe is held, after the last the last one
is held (zero velocity and acceleration).

Placement trajectories (``MinJerkSE3``, ``Constant`` of a ``pin.SE3``) also offer
``sample_homogeneous(t) -> (H (4, 4), motion (2, 6))``: the same sample as arrays, the
homogeneous matrix of the placement and the rows (velocity, acceleration), without
building a ``pin.SE3`` (what ``SE3Task`` reads every cycle). The sampling arithmetic
runs in the numba kernels of ``dynstack.tasks._kernels``.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pinocchio as pin

from dynstack.tasks._kernels import min_jerk_sample, min_jerk_se3_sample


def _keyframe_times(times, n_keyframes: int) -> np.ndarray:
    times = np.array(times, dtype=float)
    if times.ndim != 1 or times.shape[0] < 2:
        raise ValueError(f"times has shape {times.shape}, expected (n,) with n >= 2")
    if times.shape[0] != n_keyframes:
        raise ValueError(
            f"times has {times.shape[0]} entries but there are {n_keyframes} keyframes"
        )
    if not np.isfinite(times).all():
        raise ValueError("times contains NaN or inf")
    if (np.diff(times) <= 0).any():
        raise ValueError(f"times must be strictly increasing, got {times.tolist()}")
    return times


class Constant:
    """A constant reference: ``sample(t) = (value, 0, 0)``.

    Args:
        value: an array (any shape; velocity and acceleration are zeros of the same
            shape) or a ``pin.SE3`` (velocity and acceleration are zero 6-vectors).

    The value is a copy, read-only for an array: a task's constant reference changes by
    assigning a new one (``task.reference = ...``), which validates it.
    """

    def __init__(self, value):
        if isinstance(value, pin.SE3):
            self.value = value.copy()
            zeros = np.zeros(6)
        else:
            self.value = np.array(value, dtype=float)
            if not np.isfinite(self.value).all():
                raise ValueError("value contains NaN or inf")
            self.value.flags.writeable = False
            zeros = np.zeros_like(self.value)
        zeros.flags.writeable = False
        self._zeros = zeros
        motion = np.zeros((2, 6))
        motion.flags.writeable = False
        self._zero_motion = motion

    def sample(self, t: float):
        return self.value, self._zeros, self._zeros

    def sample_homogeneous(self, t: float):
        """(H (4, 4), zero motion (2, 6)) of a constant placement (see the module docstring).

        Raises:
            TypeError: the value is not a ``pin.SE3``.
        """
        if not isinstance(self.value, pin.SE3):
            raise TypeError(f"sample_homogeneous needs a pin.SE3 value, got {type(self.value).__name__}")
        return self.value.homogeneous, self._zero_motion

    def __repr__(self) -> str:
        return f"Constant({self.value!r})"


class MinJerk:
    """Piecewise minimum-jerk interpolation of vectors through keyframes.

    On [t_i, t_{i+1}] with T = t_{i+1} − t_i and τ = (t − t_i)/T::

        x(t) = k_i + (k_{i+1} − k_i) s(τ),   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵

    so the velocity and acceleration are zero at every keyframe (the trajectory stops at
    each keyframe; position, velocity and acceleration are continuous).

    Args:
        times: (n,) strictly increasing keyframe times, n >= 2.
        keyframes: (n, d) keyframe values (or (n,) for scalars).
    """

    def __init__(self, times, keyframes):
        keyframes = np.array(keyframes, dtype=float)
        if keyframes.ndim not in (1, 2):
            raise ValueError(f"keyframes has shape {keyframes.shape}, expected (n, d) or (n,)")
        if not np.isfinite(keyframes).all():
            raise ValueError("keyframes contains NaN or inf")
        self.times = _keyframe_times(times, keyframes.shape[0])
        self.keyframes = keyframes
        self._columns = keyframes.reshape(keyframes.shape[0], -1)
        self._deltas = np.diff(self._columns, axis=0)
        for array in (self.times, self.keyframes, self._deltas):
            array.flags.writeable = False  # a trajectory is replaced, never changed in place

    def sample(self, t: float):
        out = np.empty((3, self._columns.shape[1]))
        min_jerk_sample(self.times, self._columns, self._deltas, float(t), out)
        if self.keyframes.ndim == 1:
            return out[0, 0], out[1, 0], out[2, 0]
        return out[0], out[1], out[2]


class MinJerkSE3:
    """Piecewise minimum-jerk interpolation of placements.

    On each segment the position follows :class:`MinJerk` and the rotation the geodesic
    with the same time scaling s(t), in world axes::

        R(t) = exp3(s(t) ω_i) R_i,   ω_i = log3(R_{i+1} R_iᵀ)

    so the world angular velocity is ṡ ω_i and its derivative s̈ ω_i.

    Args:
        times: (n,) strictly increasing keyframe times, n >= 2.
        placements: n ``pin.SE3`` keyframes.

    ``sample(t)`` returns ``(pin.SE3, velocity (6,), acceleration (6,))``, world axes,
    (linear, angular).
    """

    def __init__(self, times, placements):
        placements = list(placements)
        for i, placement in enumerate(placements):
            if not isinstance(placement, pin.SE3):
                raise ValueError(
                    f"placements[{i}] is a {type(placement).__name__}, expected pin.SE3"
                )
        self.times = _keyframe_times(times, len(placements))
        self.placements = [placement.copy() for placement in placements]
        self._positions = np.array([p.translation for p in placements])
        self._position_deltas = np.diff(self._positions, axis=0)
        self._rotations = np.array([p.rotation for p in placements])
        self._rotation_deltas = np.array(
            [pin.log3(b.rotation @ a.rotation.T) for a, b in pairwise(placements)]
        )
        for array in (self.times, self._positions, self._position_deltas, self._rotations,
                      self._rotation_deltas):
            array.flags.writeable = False  # a trajectory is replaced, never changed in place

    def sample(self, t: float):
        homogeneous, motion = self.sample_homogeneous(t)
        return pin.SE3(homogeneous), motion[0], motion[1]

    def sample_homogeneous(self, t: float):
        """(H (4, 4), motion (2, 6)): :meth:`sample` as arrays (see the module docstring)."""
        homogeneous, motion = np.empty((4, 4)), np.empty((2, 6))
        min_jerk_se3_sample(self.times, self._positions, self._position_deltas, self._rotations,
                            self._rotation_deltas, float(t), homogeneous, motion)
        return homogeneous, motion


def se3_keyframes(trajectory):
    """(times, positions, position deltas, rotations, rotation deltas) of a
    :class:`MinJerkSE3`, or of a :class:`Constant` placement as two equal keyframes (the
    arrays ``tasks._kernels.min_jerk_se3_sample`` reads: its sample is then the constant,
    bitwise); None for any other trajectory."""
    if type(trajectory) is MinJerkSE3:
        return (trajectory.times, trajectory._positions, trajectory._position_deltas,
                trajectory._rotations, trajectory._rotation_deltas)
    if type(trajectory) is Constant and isinstance(trajectory.value, pin.SE3):
        placement = trajectory.value
        zeros = np.zeros((1, 3))
        return (np.array([0.0, 1.0]), np.array([placement.translation] * 2), zeros,
                np.array([placement.rotation] * 2), zeros)
    return None
