"""The numba kernels of :class:`~dynstack.tasks.self_collision.SelfCollisionAvoidance`.

A body pair k is described by ``pair = (slot_a, slot_b, first, last)``: the rows of its
frames in ``Robot.frame_batch`` and its geometry pairs ``first ≤ g < last``. Geometry
pair g's piece on body a lies in the ball ``balls[g] = (centre, radius)`` (frame a's
coordinates); ``seen[g]`` holds the relative placement T = H_b⁻¹ H_a (rotation, row by
row, then translation) at which its distance ``seen[g, 12]`` was last computed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

SEEN_WIDTH = 13
"""Columns of ``seen``: T's rotation (9, row-major), its translation (3), the distance."""

NORMAL_FROM_POINTS = 1e-4
"""Distance (m) above which the normal is taken from the witness points (``pair_row``)."""


@njit(cache=True)
def _relative(frame_H, pair, relative):
    """relative ← (R, t) of T = H_b⁻¹ H_a, laid out as a row of ``seen``."""
    Ha, Hb = frame_H[pair[0]], frame_H[pair[1]]
    for i in range(3):
        for j in range(3):
            relative[3 * i + j] = Hb[0, i] * Ha[0, j] + Hb[1, i] * Ha[1, j] + Hb[2, i] * Ha[2, j]
        relative[9 + i] = (Hb[0, i] * (Ha[0, 3] - Hb[0, 3]) + Hb[1, i] * (Ha[1, 3] - Hb[1, 3])
                           + Hb[2, i] * (Ha[2, 3] - Hb[2, 3]))


@njit(cache=True)
def _lower_bound(relative, ball, seen):
    """A lower bound on the distance of a geometry pair at T = ``relative``.

    Moving T from the one it was seen at (S) moves every point of the piece (in the ball
    of centre c and radius r) by at most |T c − S c| + ‖R − R_S‖₂ r, with ‖R − R_S‖₂ =
    2 sin(θ/2) = √(3 − tr(R_Sᵀ R)) for the angle θ between the rotations. The distance of
    two convex sets (signed: a penetration's too) changes by at most that displacement,
    so the bound is ``seen[12]`` less it."""
    trace, shift = 0.0, 0.0
    for i in range(3):
        moved = relative[9 + i] - seen[9 + i]
        for j in range(3):
            trace += relative[3 * i + j] * seen[3 * i + j]
            moved += (relative[3 * i + j] - seen[3 * i + j]) * ball[j]
        shift += moved * moved
    return seen[12] - np.sqrt(shift) - np.sqrt(max(0.0, 3.0 - trace)) * ball[3]


@njit(cache=True)
def closest_bound(frame_H, pair, balls, seen, relative):
    """relative ← the body pair's T; returns (g, its lower bound) for the geometry pair
    of smallest lower bound (``_lower_bound``)."""
    _relative(frame_H, pair, relative)
    best, lowest = pair[2], np.inf
    for g in range(pair[2], pair[3]):
        bound = _lower_bound(relative, balls[g], seen[g])
        if bound < lowest:
            best, lowest = g, bound
    return best, lowest


@njit(cache=True)
def pair_row(frame_H, frame_J, frame_v, frame_drift, pair, balls, seen, relative, g,
             distance, point_a, point_b, normal, damper, E, lower, upper, k):
    """Records geometry pair g at ``distance`` at the current T (``relative`` ← T,
    ``seen[g]`` ← (T, distance)) and returns −1 with row k of (``E``, ``lower``,
    ``upper``) written when no other geometry pair of the body pair can be closer (its
    lower bound is at least ``distance``), else the one of smallest lower bound (the row
    as it is).

    With ``damper = (margin, influence, speed, dt)``: beyond the influence distance the
    row is 0 and its bounds (−inf, inf); within it E is ``distance_row``'s and the lower
    bound (−speed (d − margin) / (influence − margin) − ḋ) / dt − drift. The normal is the
    unit vector from ``point_a`` to ``point_b`` when ``distance > NORMAL_FROM_POINTS``
    (coal's normal of separated shapes, to rounding), else ``normal``."""
    _relative(frame_H, pair, relative)
    seen[g, :12] = relative
    seen[g, 12] = distance
    other, lowest = -1, distance
    for h in range(pair[2], pair[3]):
        if h != g:
            bound = _lower_bound(relative, balls[h], seen[h])
            if bound < lowest:
                other, lowest = h, bound
    if other >= 0:
        return other
    margin, influence, speed, dt = damper[0], damper[1], damper[2], damper[3]
    upper[k] = np.inf
    if distance >= influence:
        E[k, :] = 0.0
        lower[k] = -np.inf
        return -1
    if distance > NORMAL_FROM_POINTS:
        normal = (point_b - point_a) / np.sqrt(np.sum((point_b - point_a) ** 2))
    rate, drift = distance_row(frame_H, frame_J, frame_v, frame_drift, pair[0], pair[1],
                               point_a, point_b, normal, E[k])
    lower[k] = (-speed * (distance - margin) / (influence - margin) - rate) / dt - drift
    return -1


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
