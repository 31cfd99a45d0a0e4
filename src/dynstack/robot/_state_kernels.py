"""numba kernel of the checks of :meth:`dynstack.robot.Robot.update`: one call instead
of three numpy reductions and a square root through Python (4 µs a cycle)."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def state_is_valid(q, v, has_free_flyer, quaternion_tolerance):
    """True when every entry of q and v is finite and, with a free flyer, the quaternion
    q[3:7] has a norm within ``quaternion_tolerance`` of 1."""
    for x in q:
        if not math.isfinite(x):
            return False
    for x in v:
        if not math.isfinite(x):
            return False
    if has_free_flyer:
        norm = math.sqrt(q[3] * q[3] + q[4] * q[4] + q[5] * q[5] + q[6] * q[6])
        return abs(norm - 1.0) <= quaternion_tolerance
    return True
