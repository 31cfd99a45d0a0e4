"""The swing foot's trajectory: min-jerk in x, y and yaw, a bump in height.

With s = (t − t_lift) / (t_touchdown − t_lift) in [0, 1] and the min-jerk profile
σ(s) = 10 s³ − 15 s⁴ + 6 s⁵::

    (x, y, yaw)(t) = start + σ(s) (end − start)
    z(t) = z_start + σ(s) (z_end − z_start) + h · 64 s³ (1 − s)³

so that x, y, yaw and z leave and land with zero velocity and zero acceleration, and the
foot is h above the straight line between the two heights at mid-swing (64 s³(1 − s)³
peaks at 1 for s = ½). The rotation is R(t) = Rz(yaw(t) − yaw_start) R_start: the end
placement must differ from the start by a rotation about the world z axis. Before
t_lift the start is held, after t_touchdown the end, with zero velocity.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit

#: Largest distance (rad) of the end rotation from a world-z rotation of the start one.
ROTATION_TOLERANCE = 1e-6


@njit(cache=True)
def min_jerk(s):
    """σ(s), σ'(s), σ''(s) of 10 s³ − 15 s⁴ + 6 s⁵ (the minimum-jerk profile from 0 at
    s = 0 to 1 at s = 1), of a float or elementwise of an array of s."""
    return (s ** 3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2,
            60 * s * (1 - s) * (1 - 2 * s))


@njit(cache=True)
def _bump(s: float) -> tuple[float, float, float]:
    """b(s), b'(s), b''(s) of 64 s³ (1 − s)³."""
    return (64 * s ** 3 * (1 - s) ** 3, 192 * s * s * (1 - s) ** 2 * (1 - 2 * s),
            384 * s * (1 - s) * (5 * s * s - 5 * s + 1))


def _yaw_of(rotation: np.ndarray) -> float:
    return math.atan2(rotation[1, 0], rotation[0, 0])


def _rz(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@njit(cache=True)
def swing_sample(start, delta, turn, height, lift, touchdown, t, H, motion):
    """H (4, 4), motion (2, 6) = the placement, velocity and acceleration at ``t`` of the
    swing from the placement ``start`` (4, 4) by ``delta`` (3,) and ``turn`` (rad about
    world z), ``height`` above the straight line at mid-swing (module docstring)."""
    duration = touchdown - lift
    s = min(max((t - lift) / duration, 0.0), 1.0)
    sigma, dsigma, ddsigma = min_jerk(s)
    bump, dbump, ddbump = _bump(s)
    rate, rate2 = (1.0 / duration, 1.0 / duration ** 2) if 0.0 < s < 1.0 else (0.0, 0.0)
    c, sn = math.cos(sigma * turn), math.sin(sigma * turn)
    for j in range(3):
        H[0, j] = c * start[0, j] - sn * start[1, j]
        H[1, j] = sn * start[0, j] + c * start[1, j]
        H[2, j] = start[2, j]
        H[j, 3] = start[j, 3] + sigma * delta[j]
        H[3, j] = 0.0
        motion[0, j] = dsigma * rate * delta[j]
        motion[1, j] = ddsigma * rate2 * delta[j]
        motion[0, 3 + j] = 0.0
        motion[1, 3 + j] = 0.0
    H[3, 3] = 1.0
    H[2, 3] += height * bump
    motion[0, 2] += height * dbump * rate
    motion[1, 2] += height * ddbump * rate2
    motion[0, 5] = dsigma * rate * turn
    motion[1, 5] = ddsigma * rate2 * turn


class SwingTrajectory:
    """A placement trajectory ``sample(t) -> (pin.SE3, velocity (6,), acceleration (6,))``
    (world axes, (linear, angular), as ``dynstack.tasks.trajectories``) from ``start`` at
    ``lift`` to ``end`` at ``touchdown``, ``height`` (m, >= 0) above the straight line at
    mid-swing (module docstring)."""

    def __init__(self, start: pin.SE3, end: pin.SE3, lift: float, touchdown: float,
                 height: float):
        for argname, value in (("start", start), ("end", end)):
            if not isinstance(value, pin.SE3) or not np.isfinite(value.homogeneous).all():
                raise ValueError(f"{argname} must be a finite pin.SE3, got {value!r}")
        if not (math.isfinite(lift) and math.isfinite(touchdown) and touchdown > lift):
            raise ValueError(f"touchdown ({touchdown!r}) must come after lift ({lift!r})")
        if not (math.isfinite(height) and height >= 0):
            raise ValueError(f"height must be a non-negative number of metres, got {height!r}")
        relative = end.rotation @ start.rotation.T
        turn = _yaw_of(relative)
        if np.linalg.norm(pin.log3(_rz(turn).T @ relative)) > ROTATION_TOLERANCE:
            raise ValueError("end must differ from start by a rotation about the world z axis "
                             f"(the relative rotation is {pin.log3(relative).round(6)})")
        self.start, self.end = start.copy(), end.copy()
        self.lift, self.touchdown, self.height = float(lift), float(touchdown), float(height)
        self._turn = turn
        self._delta = end.translation - start.translation
        self._start_h = start.homogeneous.copy()

    def sample_homogeneous(self, t: float):
        """(H (4, 4), motion (2, 6): velocity and acceleration) at ``t``
        (:func:`swing_sample`)."""
        H, motion = np.empty((4, 4)), np.empty((2, 6))
        swing_sample(self._start_h, self._delta, self._turn, self.height, self.lift,
                     self.touchdown, float(t), H, motion)
        return H, motion

    def sample(self, t: float):
        H, motion = self.sample_homogeneous(t)
        return pin.SE3(H[:3, :3], H[:3, 3]), motion[0].copy(), motion[1].copy()
