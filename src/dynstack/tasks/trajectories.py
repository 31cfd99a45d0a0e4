"""Reference trajectories: ``sample(t) -> (value, velocity, acceleration)``.

Tasks accept either a constant reference or any object with this ``sample`` method.
For placements the value is a ``pin.SE3`` and velocity/acceleration are 6-vectors in
world axes, (linear, angular), i.e. the time derivatives of the frame origin's world
position and the world angular velocity and its derivative (the LOCAL_WORLD_ALIGNED
convention of ``Robot.velocity``/``Robot.drift``).

Before the first keyframe time the first keyframe is held, after the last the last one
is held (zero velocity and acceleration).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def _min_jerk_profile(tau: float) -> tuple[float, float, float]:
    """s(τ) = 10τ³ − 15τ⁴ + 6τ⁵ and its first two derivatives in τ (τ in [0, 1]).

    The quintic with s(0) = 0, s(1) = 1 and zero first and second derivatives at both
    ends: the minimum-jerk time scaling.
    """
    tau2 = tau * tau
    s = tau2 * tau * (10.0 - 15.0 * tau + 6.0 * tau2)
    ds = 30.0 * tau2 * (1.0 - 2.0 * tau + tau2)
    dds = 60.0 * tau * (1.0 - 3.0 * tau + 2.0 * tau2)
    return s, ds, dds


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


class _Segments:
    """Locates t among keyframe times and returns the segment's time scaling."""

    def __init__(self, times: np.ndarray):
        self.times = times
        self.durations = np.diff(times)

    def locate(self, t: float) -> tuple[int, float, float, float]:
        """(segment index, s, ds/dt, d²s/dt²) at time t, s clamped to [0, 1] outside."""
        times = self.times
        if t <= times[0]:
            return 0, 0.0, 0.0, 0.0
        if t >= times[-1]:
            return len(self.durations) - 1, 1.0, 0.0, 0.0
        segment = int(np.searchsorted(times, t, side="right")) - 1
        duration = self.durations[segment]
        s, ds, dds = _min_jerk_profile((t - times[segment]) / duration)
        return segment, s, ds / duration, dds / (duration * duration)


class Constant:
    """A constant reference: ``sample(t) = (value, 0, 0)``.

    Args:
        value: an array (any shape; velocity and acceleration are zeros of the same
            shape) or a ``pin.SE3`` (velocity and acceleration are zero 6-vectors).
    """

    def __init__(self, value):
        if isinstance(value, pin.SE3):
            self.value = value.copy()
            zeros = np.zeros(6)
        else:
            self.value = np.array(value, dtype=float)
            if not np.isfinite(self.value).all():
                raise ValueError("value contains NaN or inf")
            zeros = np.zeros_like(self.value)
        zeros.flags.writeable = False
        self._zeros = zeros

    def sample(self, t: float):
        return self.value, self._zeros, self._zeros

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
        self._segments = _Segments(_keyframe_times(times, keyframes.shape[0]))
        self.times = self._segments.times
        self.keyframes = keyframes
        self._deltas = np.diff(keyframes, axis=0)

    def sample(self, t: float):
        segment, s, ds, dds = self._segments.locate(t)
        delta = self._deltas[segment]
        return self.keyframes[segment] + s * delta, ds * delta, dds * delta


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
        self._segments = _Segments(_keyframe_times(times, len(placements)))
        self.times = self._segments.times
        self.placements = [placement.copy() for placement in placements]
        self._translation = MinJerk(self.times, [p.translation for p in placements])
        self._rotation_deltas = [
            pin.log3(b.rotation @ a.rotation.T) for a, b in zip(placements[:-1], placements[1:])
        ]

    def sample(self, t: float):
        position, linear_velocity, linear_acceleration = self._translation.sample(t)
        segment, s, ds, dds = self._segments.locate(t)
        delta = self._rotation_deltas[segment]
        rotation = pin.exp3(s * delta) @ self.placements[segment].rotation
        velocity = np.concatenate((linear_velocity, ds * delta))
        acceleration = np.concatenate((linear_acceleration, dds * delta))
        return pin.SE3(rotation, position), velocity, acceleration
