"""The numba kernels of :class:`~dynstack.tasks.self_collision.SelfCollisionAvoidance`.

Their state is one array, made at the task's construction, so that a cycle's call
passes few arguments (each costs its dispatch). Its first rows, ``bodies`` (``split``),
describe the body pairs: row k holds the rows ``slot_a, slot_b`` of pair k's frames in
``Robot.frame_batch``, its geometry pairs ``first ≤ g < last``, the damper's ``margin,
influence, speed, dt``, the number of body pairs and, written by the kernels, the
relative placement T = H_b⁻¹ H_a of the last call (rotation row by row, then
translation). The other rows, ``pieces``, describe the geometry pairs: row g holds a
ball ``(centre, radius)`` (frame a's coordinates) holding its piece on body a, the T at
which its distance was last computed, then that distance.
"""

from __future__ import annotations

import numpy as np
from numba import njit

STATE_WIDTH = 21
"""Columns of the state: a body pair's slots (2), geometry pairs (2), damper (4), the
number of body pairs, T (12); a geometry pair's ball (4), seen T (12), distance."""

BODY_PAIRS = 8
"""The column of a body pair's row holding the number of body pairs."""

BODY_T = 9
"""First column of T in a body pair's row."""

PIECE_SEEN = 4
"""First column of the seen T (then the distance) in a geometry pair's row."""

NORMAL_FROM_POINTS = 1e-4
"""Distance (m) above which the normal is taken from the witness points (``pair_row``)."""

DONE_NEAR, DONE_FAR, NEEDS_DISTANCE = -1, -2, -3
"""``pair_row``'s codes: row written, the distance below the influence distance; row
written, at or beyond it; the distance is needed (``pair_row_from_points``)."""


def new_state(n_bodies: int, n_pieces: int) -> np.ndarray:
    """A zero state of ``n_bodies`` body pairs and ``n_pieces`` geometry pairs (their
    distances never computed: no bound)."""
    state = np.zeros((n_bodies + n_pieces, STATE_WIDTH))
    state[:n_bodies, BODY_PAIRS] = n_bodies
    state[n_bodies:, PIECE_SEEN + 12] = -np.inf
    return state


@njit(cache=True)
def split(state):
    """(bodies, pieces): the state's rows of the body pairs and of the geometry pairs."""
    n = int(state[0, BODY_PAIRS])
    return state[:n], state[n:]


@njit(cache=True)
def _relative(frame_H, body):
    """body's T ← H_b⁻¹ H_a at the frames' current placements."""
    Ha, Hb = frame_H[int(body[0])], frame_H[int(body[1])]
    for i in range(3):
        for j in range(3):
            body[BODY_T + 3 * i + j] = (Hb[0, i] * Ha[0, j] + Hb[1, i] * Ha[1, j]
                                        + Hb[2, i] * Ha[2, j])
        body[BODY_T + 9 + i] = (Hb[0, i] * (Ha[0, 3] - Hb[0, 3]) + Hb[1, i] * (Ha[1, 3] - Hb[1, 3])
                                + Hb[2, i] * (Ha[2, 3] - Hb[2, 3]))


@njit(cache=True)
def lower_bound(relative, piece):
    """A lower bound on the distance of a geometry pair at T = ``relative`` (12: R row
    by row, t), from its row of ``pieces``.

    Moving T from the one it was seen at (S) moves every point of the piece (in the ball
    of centre c and radius r) by at most |T c − S c| + ‖R − R_S‖₂ r, with ‖R − R_S‖₂ =
    2 sin(θ/2) = √(3 − tr(R_Sᵀ R)) for the angle θ between the rotations. The distance of
    two convex sets (signed: a penetration's too) changes by at most that displacement,
    so the bound is the seen distance less it (−inf for a pair never computed)."""
    trace, shift = 0.0, 0.0
    for i in range(3):
        moved = relative[9 + i] - piece[PIECE_SEEN + 9 + i]
        for j in range(3):
            trace += relative[3 * i + j] * piece[PIECE_SEEN + 3 * i + j]
            moved += (relative[3 * i + j] - piece[PIECE_SEEN + 3 * i + j]) * piece[j]
        shift += moved * moved
    return piece[PIECE_SEEN + 12] - np.sqrt(shift) - np.sqrt(max(0.0, 3.0 - trace)) * piece[3]


@njit(cache=True)
def _lowest_other(body, pieces, g, below):
    """(h, its lower bound) for the geometry pair h ≠ g of the body pair (row ``body`` of
    ``bodies``) of smallest lower bound, if below ``below``; else (−1, below)."""
    relative = body[BODY_T:]
    other, lowest = -1, below
    for h in range(int(body[2]), int(body[3])):
        if h != g:
            bound = lower_bound(relative, pieces[h])
            if bound < lowest:
                other, lowest = h, bound
    return other, lowest


@njit(cache=True)
def closest_bound(frame_H, state, k):
    """Body pair k's T ← its current one; returns (g, its lower bound) for its geometry
    pair of smallest lower bound (``lower_bound``)."""
    bodies, pieces = split(state)
    body = bodies[k]
    _relative(frame_H, body)
    g, lowest = _lowest_other(body, pieces, -1, np.inf)
    return (g if g >= 0 else int(body[2])), lowest


@njit(cache=True)
def record(state, k, g, distance):
    """Geometry pair g of body pair k seen at ``distance`` at the body pair's T."""
    bodies, pieces = split(state)
    pieces[g, PIECE_SEEN:PIECE_SEEN + 12] = bodies[k, BODY_T:]
    pieces[g, PIECE_SEEN + 12] = distance


@njit(cache=True)
def pair_row(frame_H, frame_J, frame_v, frame_drift, state, k, g, distance, point_a,
             point_b, normal, E, lower, upper):
    """Records geometry pair g of body pair k at ``distance`` at the current T (body k's
    T ← it; ``record``) and writes row k of (``E``, ``lower``, ``upper``) when no other
    geometry pair of the body pair can be closer (its lower bound is at least
    ``distance``); returns DONE_NEAR or DONE_FAR then, else the one of smallest lower
    bound (the row as it is).

    Beyond the damper's influence distance the row is 0 and its bounds (−inf, inf);
    within it E is ``distance_row``'s and the lower bound (−speed (d − margin) /
    (influence − margin) − ḋ) / dt − drift. The normal is the unit vector from
    ``point_a`` to ``point_b`` when ``distance > NORMAL_FROM_POINTS`` (coal's normal of
    separated shapes, to rounding; ``normal`` is not read then), else ``normal``."""
    _relative(frame_H, split(state)[0][k])
    return _row(frame_H, frame_J, frame_v, frame_drift, state, k, g, distance, point_a,
                point_b, normal, E, lower, upper)


@njit(cache=True)
def pair_row_from_points(frame_H, frame_J, frame_v, frame_drift, state, k, g, point_a,
                         point_b, E, lower, upper):
    """``pair_row`` at the distance |point_b − point_a|, when g's lower bound exceeds
    NORMAL_FROM_POINTS (the shapes are apart: that is their distance, to rounding); when
    it does not, nothing is written and the return is NEEDS_DISTANCE."""
    bodies, pieces = split(state)
    body = bodies[k]
    _relative(frame_H, body)
    if lower_bound(body[BODY_T:], pieces[g]) <= NORMAL_FROM_POINTS:
        return NEEDS_DISTANCE
    return _row(frame_H, frame_J, frame_v, frame_drift, state, k, g,
                _gap(point_a, point_b), point_a, point_b, point_a, E, lower, upper)


@njit(cache=True)
def _gap(point_a, point_b):
    """|point_b − point_a|."""
    return np.sqrt((point_b[0] - point_a[0]) ** 2 + (point_b[1] - point_a[1]) ** 2
                   + (point_b[2] - point_a[2]) ** 2)


@njit(cache=True)
def _row(frame_H, frame_J, frame_v, frame_drift, state, k, g, distance, point_a, point_b,
         normal, E, lower, upper):
    """``pair_row`` once body k's T is current."""
    bodies, pieces = split(state)
    body = bodies[k]
    record(state, k, g, distance)
    other, _ = _lowest_other(body, pieces, g, distance)
    if other >= 0:
        return other
    margin, influence, speed, dt = body[4], body[5], body[6], body[7]
    upper[k] = np.inf
    if distance >= influence:
        E[k, :] = 0.0
        lower[k] = -np.inf
        return DONE_FAR
    n = (normal[0], normal[1], normal[2])
    if distance > NORMAL_FROM_POINTS:
        gap = _gap(point_a, point_b)
        n = ((point_b[0] - point_a[0]) / gap, (point_b[1] - point_a[1]) / gap,
             (point_b[2] - point_a[2]) / gap)
    rate, drift = distance_row(frame_H, frame_J, frame_v, frame_drift, int(body[0]),
                               int(body[1]), point_a, point_b, n, E[k])
    lower[k] = (-speed * (distance - margin) / (influence - margin) - rate) / dt - drift
    return DONE_NEAR


@njit(cache=True)
def distance_row(frame_H, frame_J, frame_v, frame_drift, slot_a, slot_b, point_a, point_b,
                 normal, row):
    """row ← E = row_b − row_a with row_x = nᵀ J_lin + (r × n)ᵀ J_ang at the witness point
    p_x of the body of frame row ``slot_x`` (r = p_x − o_x), and returns (ḋ = E q̇, the
    drift nᵀ(p̈_b − p̈_a) at q̈ = 0): the formulas of ``SelfCollisionAvoidance``. The
    unit normal n is a tuple of 3 floats (scalars throughout: no allocation)."""
    lever_a, moment_a = _lever_moment(frame_H[slot_a], point_a, normal)
    lever_b, moment_b = _lever_moment(frame_H[slot_b], point_b, normal)
    Ja, Jb = frame_J[slot_a], frame_J[slot_b]
    for k in range(Ja.shape[1]):
        row[k] = -_along(Ja[:, k], normal, moment_a) + _along(Jb[:, k], normal, moment_b)
    rate_a, accel_a = _point_motion(frame_v[slot_a], frame_drift[slot_a], lever_a, moment_a,
                                    normal)
    rate_b, accel_b = _point_motion(frame_v[slot_b], frame_drift[slot_b], lever_b, moment_b,
                                    normal)
    return -rate_a + rate_b, -accel_a + accel_b


@njit(cache=True)
def _lever_moment(H, point, n):
    """(r, r × n) for the point and the frame of placement H (r = point − origin)."""
    r = (point[0] - H[0, 3], point[1] - H[1, 3], point[2] - H[2, 3])
    return r, (r[1] * n[2] - r[2] * n[1], r[2] * n[0] - r[0] * n[2], r[0] * n[1] - r[1] * n[0])


@njit(cache=True)
def _along(twist, n, moment):
    """nᵀ twist_lin + momentᵀ twist_ang of a 6-vector (a column of J, a velocity, ...)."""
    return (n[0] * twist[0] + n[1] * twist[1] + n[2] * twist[2]
            + moment[0] * twist[3] + moment[1] * twist[4] + moment[2] * twist[5])


@njit(cache=True)
def _point_motion(v, drift, r, moment, n):
    """(nᵀ ṗ, nᵀ p̈ at q̈ = 0) of a point at lever r of a frame of velocity v and drift:
    the drift's nᵀ a + (r × n)ᵀ α plus the centripetal nᵀ (ω × (ω × r))."""
    w0, w1, w2 = v[3], v[4], v[5]
    c0, c1, c2 = w1 * r[2] - w2 * r[1], w2 * r[0] - w0 * r[2], w0 * r[1] - w1 * r[0]
    centripetal = (n[0] * (w1 * c2 - w2 * c1) + n[1] * (w2 * c0 - w0 * c2)
                   + n[2] * (w0 * c1 - w1 * c0))
    return _along(v, n, moment), _along(drift, n, moment) + centripetal
