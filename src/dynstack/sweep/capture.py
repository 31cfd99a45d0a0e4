"""The linear inverted pendulum's bound on the base impulse a standing robot absorbs.

A robot that keeps its centre of pressure in the support polygon and its centroidal
angular momentum constant behaves, horizontally, as a linear inverted pendulum of height
z (the COM above the ground): c̈ = ω² (c − p), ω = √(g / z), p the ZMP in the polygon.
An impulse J on the base changes the COM velocity by J / m, which moves the
instantaneous capture point ξ = c + ċ / ω by J / (m ω). The robot can stop without a
step only while ξ stays in the polygon, so from rest the largest impulse towards the unit
horizontal direction u is

    J_max(u) = m ω d(u),

d(u) the distance from the COM's ground projection to the polygon's edge along u (a ray
from c in direction u). A hip strategy (a rate of centroidal angular momentum, the
trunk rotating) moves the centroidal moment pivot out of the polygon and can beat it.

Everything here is read from the robot's own state: its mass, COM and the points of the
controller's active contacts (the ``com`` and ``support/<contact>`` columns of a log).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

#: Half-planes whose normal is this close to orthogonal to the ray never stop it.
PARALLEL = 1e-12


def support_polygon(points) -> np.ndarray:
    """(k, 2) vertices, counter-clockwise, of the convex hull of the x-y projections of
    ``points`` ((n, 3) or (n, 2)); ValueError when they span no area."""
    xy = np.asarray(points, dtype=float)[:, :2]
    if len(xy) < 3:
        raise ValueError(f"a support polygon needs 3 points or more, got {len(xy)}")
    try:
        hull = ConvexHull(xy)
    except Exception as error:  # scipy's QhullError: collinear or repeated points
        raise ValueError(f"the support points span no area: {error}") from None
    return xy[hull.vertices]  # counter-clockwise for 2-D hulls


def edge_distance(polygon, point, direction) -> float:
    """Distance from ``point`` (x, y) along the horizontal ``direction`` to the boundary
    of the convex ``polygon`` (counter-clockwise vertices); 0 when the point lies outside
    (or on the boundary) so that no step that way stays inside."""
    polygon = np.asarray(polygon, dtype=float)
    p = np.asarray(point, dtype=float)[:2]
    u = np.asarray(direction, dtype=float)[:2]
    u = u / np.linalg.norm(u)
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.column_stack([edges[:, 1], -edges[:, 0]])  # outward for counter-clockwise
    offsets = np.einsum("ij,ij->i", normals, polygon)
    slack = offsets - normals @ p  # ≥ 0 inside
    if (slack <= 0).any():
        return 0.0
    rate = normals @ u
    leaving = rate > PARALLEL * np.linalg.norm(normals, axis=1)
    return float(np.min(slack[leaving] / rate[leaving]))


def capture_bound(mass: float, com, support_points, direction_deg: float,
                  gravity: float = 9.81, ground: float | None = None) -> dict:
    """The impulse bound m ω d(u) (module docstring) for a push towards ``direction_deg``
    degrees from +x: ``{"bound": N·s, "distance": d m, "omega": 1/s, "height": z m}``.
    ``ground``: the ground height (default the mean height of the support points)."""
    points = np.asarray(support_points, dtype=float)
    com = np.asarray(com, dtype=float)
    ground = float(points[:, 2].mean()) if ground is None else float(ground)
    height = com[2] - ground
    if not height > 0:
        raise ValueError(f"the COM is not above the ground ({height} m)")
    omega = math.sqrt(gravity / height)
    angle = math.radians(direction_deg)
    distance = edge_distance(support_polygon(points), com[:2], (math.cos(angle), math.sin(angle)))
    return {"bound": mass * omega * distance, "distance": distance, "omega": omega,
            "height": height}
