"""numba kernel of the checks of :meth:`dynstack.robot.Robot.update` and of the
normalisation of its free-flyer quaternion: one call instead of numpy reductions and a
square root through Python."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def normalize_state(q, v, has_free_flyer, quaternion_tolerance):
    """True when every entry of q and v is finite and, with a free flyer, the quaternion
    q[3:7] has a norm within ``quaternion_tolerance`` of 1; that quaternion is then
    divided by its norm, in place. False (q unchanged) otherwise."""
    for x in q:
        if not math.isfinite(x):
            return False
    for x in v:
        if not math.isfinite(x):
            return False
    if has_free_flyer:
        norm = math.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6])
        if not abs(norm - 1.0) <= quaternion_tolerance:
            return False
        if norm != 1.0:
            for i in range(3, 7):
                q[i] /= norm
    return True
