"""The numba kernel of :class:`~dynstack.tasks.self_collision.SelfCollisionAvoidance`."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def distance_row(frame_H, frame_J, frame_v, frame_drift, slot_a, slot_b, point_a, point_b,
                 normal, row):
    """row ← E = row_b − row_a with row_x = nᵀ J_lin + (r × n)ᵀ J_ang at the witness point
    p_x of the body of frame row ``slot_x`` (r = p_x − o_x), and returns (ḋ = E q̇, the
    drift nᵀ(p̈_b − p̈_a) at q̈ = 0): the formulas of ``SelfCollisionAvoidance``."""
    rate, accel = 0.0, 0.0
    row[:] = 0.0
    for slot, point, sign in ((slot_a, point_a, -1.0), (slot_b, point_b, 1.0)):
        H = frame_H[slot]
        lever = np.empty(3)
        for i in range(3):
            lever[i] = point[i] - H[i, 3]
        moment = np.empty(3)
        moment[0] = lever[1] * normal[2] - lever[2] * normal[1]
        moment[1] = lever[2] * normal[0] - lever[0] * normal[2]
        moment[2] = lever[0] * normal[1] - lever[1] * normal[0]
        J = frame_J[slot]
        for k in range(J.shape[1]):
            row[k] += sign * (normal[0] * J[0, k] + normal[1] * J[1, k] + normal[2] * J[2, k]
                              + moment[0] * J[3, k] + moment[1] * J[4, k]
                              + moment[2] * J[5, k])
        v, a = frame_v[slot], frame_drift[slot]
        w0, w1, w2 = v[3], v[4], v[5]
        # ω × (ω × r)
        c0, c1, c2 = w1 * lever[2] - w2 * lever[1], w2 * lever[0] - w0 * lever[2], w0 * lever[1] - w1 * lever[0]
        centripetal = (normal[0] * (w1 * c2 - w2 * c1) + normal[1] * (w2 * c0 - w0 * c2)
                       + normal[2] * (w0 * c1 - w1 * c0))
        rate += sign * (normal[0] * v[0] + normal[1] * v[1] + normal[2] * v[2]
                        + moment[0] * w0 + moment[1] * w1 + moment[2] * w2)
        accel += sign * (normal[0] * a[0] + normal[1] * a[1] + normal[2] * a[2]
                         + moment[0] * a[3] + moment[1] * a[4] + moment[2] * a[5]
                         + centripetal)
    return rate, accel
