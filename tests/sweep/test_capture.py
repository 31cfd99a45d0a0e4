"""The capture-point bound against closed forms on a rectangle and against the linear
inverted pendulum integrated numerically."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynstack.sweep.capture import capture_bound, edge_distance, support_polygon

RECTANGLE = (-0.03, 0.05, -0.12, 0.10)  # x0, x1, y0, y1


def rectangle_points(extra=()):
    x0, x1, y0, y1 = RECTANGLE
    points = [(x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0), *extra]
    return np.array(points)[np.random.default_rng(3).permutation(len(points))]


def closed_form(px, py, angle):
    """Distance from (px, py) inside the rectangle to its boundary along angle."""
    x0, x1, y0, y1 = RECTANGLE
    c, s = math.cos(angle), math.sin(angle)
    candidates = []
    if c > 1e-15:
        candidates.append((x1 - px) / c)
    if c < -1e-15:
        candidates.append((x0 - px) / c)
    if s > 1e-15:
        candidates.append((y1 - py) / s)
    if s < -1e-15:
        candidates.append((y0 - py) / s)
    return min(candidates)


@pytest.mark.parametrize("point", [(0.0, 0.0), (0.04, -0.1), (-0.02, 0.05)])
def test_edge_distance_matches_the_rectangle(point):
    # interior points and a shuffled order must not change the hull
    polygon = support_polygon(rectangle_points(extra=[(0.0, 0.0, 0.0), (0.01, 0.02, 0.0)]))
    assert len(polygon) == 4
    for degrees in np.arange(0.0, 360.0, 7.5):
        angle = math.radians(degrees)
        got = edge_distance(polygon, point, (math.cos(angle), math.sin(angle)))
        assert got == pytest.approx(closed_form(*point, angle), rel=1e-12, abs=1e-15)


def test_outside_point_has_no_room_and_degenerate_support_raises():
    polygon = support_polygon(rectangle_points())
    assert edge_distance(polygon, (0.2, 0.0), (1.0, 0.0)) == 0.0
    with pytest.raises(ValueError, match="no area"):
        support_polygon([(0, 0, 0), (1, 0, 0), (2, 0, 0)])


def _stops(impulse, mass, com, edge, g):
    """The LIP c'' = ω²(c − p) with p on the edge (the best the ankles can do), from
    ċ = J/m towards the edge: whether the COM stops before passing over p."""
    omega2 = g / com[2]
    velocity = impulse / mass
    distance = edge

    def rhs(_, y):
        return [y[1], omega2 * (y[0] - distance)]

    def stopped(_, y):
        return y[1]
    stopped.terminal = True

    def passed(_, y):
        return y[0] - distance
    passed.terminal = True
    sol = solve_ivp(rhs, (0, 20), [0.0, velocity], events=(stopped, passed), rtol=1e-10,
                    atol=1e-12, max_step=0.01)
    return len(sol.t_events[0]) > 0


@pytest.mark.parametrize("degrees", [0.0, 90.0, 200.0, 315.0])
def test_bound_is_where_the_pendulum_stops(degrees):
    mass, com, g = 90.0, np.array([0.01, -0.02, 0.87]), 9.81
    points = rectangle_points()
    result = capture_bound(mass, com, points, degrees, gravity=g, ground=0.0)
    angle = math.radians(degrees)
    d = closed_form(com[0], com[1], angle)
    assert result["distance"] == pytest.approx(d, rel=1e-12)
    assert result["bound"] == pytest.approx(mass * math.sqrt(g / com[2]) * d, rel=1e-12)
    assert _stops(0.99 * result["bound"], mass, com, d, g)
    assert not _stops(1.01 * result["bound"], mass, com, d, g)
