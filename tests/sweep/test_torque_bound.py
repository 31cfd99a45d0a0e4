"""The ZMP's reach with the efforts, against Newton's laws and the support polygon."""

import math

import numpy as np
import pytest

from dynstack.sweep import Variation
from dynstack.sweep.capture import edge_distance, support_polygon
from dynstack.sweep.run_one import build_run
from dynstack.sweep.torque_bound import effort_ratio, torque_limited_reach


@pytest.fixture(scope="module")
def standing():
    scenario, *_ = build_run(Variation(support="sole"))
    return scenario.robot, scenario.q0.copy(), list(scenario.controller.contacts.values())


def test_forces_decelerate_the_mass_with_the_zmp_where_the_pendulum_puts_it(standing):
    robot, q, contacts = standing
    acceleration = np.array([-0.8, -1.1, 0.0])
    out = effort_ratio(robot, q, contacts, acceleration)
    forces, points = out["forces"], out["points"]
    # Newton: the contact forces carry the weight and give every body a
    g = float(np.linalg.norm(robot.gravity))
    assert forces.sum(axis=0) == pytest.approx(robot.mass * (acceleration + [0, 0, g]),
                                               abs=1e-6)
    # their ZMP on the ground is the pendulum's: p = c − z a / g
    robot.update(q, np.zeros(robot.nv))
    height = robot.com[2] - points[:, 2].mean()
    zmp = (forces[:, 2] @ points[:, :2]) / forces[:, 2].sum()
    assert zmp == pytest.approx(robot.com[:2] - height * acceleration[:2] / g, abs=1e-6)
    assert (forces[:, 2] >= -1e-9).all()
    # the least effort ratio scales as 1 / the efforts
    robot.effort_limit = robot.effort_limit * 2.0
    try:
        halved = effort_ratio(robot, q, contacts, acceleration)["ratio"]
    finally:
        robot.effort_limit = robot.effort_limit / 2.0
    assert halved == pytest.approx(out["ratio"] / 2.0, rel=1e-6)


def test_reach_ends_at_the_polygon_or_where_an_effort_runs_out(standing):
    robot, q, contacts = standing
    robot.update(q, np.zeros(robot.nv))
    points = np.vstack([c.point_positions(robot) for c in contacts])
    polygon = support_polygon(points)
    out = torque_limited_reach(robot, q, contacts, 90.0)
    assert out["distance"] == pytest.approx(edge_distance(polygon, robot.com[:2], (0, 1)))
    assert out["reach"] == out["distance"] and out["ratio_at_edge"] < 1.0
    # past the edge no admissible force exists
    g = float(np.linalg.norm(robot.gravity))
    height = robot.com[2] - points[:, 2].mean()
    beyond = np.array([0.0, -g * 1.05 * out["distance"] / height, 0.0])
    assert math.isinf(effort_ratio(robot, q, contacts, beyond)["ratio"])
    # with efforts cut to 0.6 of the ratio at the edge, the reach stops short where the
    # ratio is 1
    saved = robot.effort_limit.copy()
    robot.effort_limit = saved * 0.6 * out["ratio_at_edge"]
    try:
        short = torque_limited_reach(robot, q, contacts, 90.0)
        inside = np.array([0.0, -g * short["reach"] / height, 0.0])
        assert short["reach"] < out["distance"]
        assert effort_ratio(robot, q, contacts, inside)["ratio"] == pytest.approx(1.0, abs=1e-3)
    finally:
        robot.effort_limit = saved
