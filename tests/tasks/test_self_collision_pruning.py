"""SelfCollisionAvoidance computes a geometry pair again only while a lower bound on its
distance is below the smallest one computed: the bound against coal's distance of every
geometry pair, and the task's results against those of computing every pair, along
random walks with jumps."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from shared_references import random_state

from dynstack.tasks import SelfCollisionAvoidance
from dynstack.tasks._collision_kernels import lower_bound, split
from dynstack.tasks.self_collision import GJK_TOLERANCE

AGREE = 1e-9
"""How far apart coal's distances from two initial guesses may be (m), its GJK run to
the task's tolerance."""


@pytest.fixture()
def bodies(robot):
    return robot.frames["right_hand"], robot.frames["chest"]


def every_distance(robot, geometry):
    """coal's result for every collision pair of ``geometry`` at the robot's last update,
    on a GeometryData of its own (GJK from its default guess, to the task's tolerance)."""
    data = pin.GeometryData(geometry)
    for request in data.distanceRequests:
        request.gjk_tolerance = GJK_TOLERANCE
    pin.updateGeometryPlacements(robot.model, robot.data, geometry, data)
    return [pin.computeDistance(geometry, data, g) for g in range(len(geometry.collisionPairs))]


def pieces(task):
    """The task's kernel state's rows of its geometry pairs (ball, seen T, distance)."""
    return split(task._state)[1]


def relative_placement(robot, bodies):
    """T = H_b⁻¹ H_a as a row of the bounds' state (rotation row by row, translation)."""
    T = robot.placement(bodies[1]).inverse() * robot.placement(bodies[0])
    return np.concatenate([T.rotation.ravel(), T.translation])


def test_the_balls_hold_the_pieces(robot, bodies):
    task = SelfCollisionAvoidance(robot, [bodies])
    frame = robot.model.frames[robot.model.getFrameId(bodies[0])].placement
    checked = 0
    for g, pair in enumerate(task._geometry.collisionPairs):
        obj = task._geometry.geometryObjects[pair.first]
        if not hasattr(obj.geometry, "points"):
            continue
        M = (frame.inverse() * obj.placement).homogeneous
        vertices = np.asarray(obj.geometry.points()) @ M[:3, :3].T + M[:3, 3]
        centre, radius = pieces(task)[g, :3], pieces(task)[g, 3]
        assert np.linalg.norm(vertices - centre, axis=1).max() <= radius + 1e-12
        checked += 1
    assert checked > 0


@pytest.mark.parametrize("step", [1e-4, 1e-2, 0.3, None], ids=["1e-4", "1e-2", "0.3", "jump"])
def test_lower_bound_below_coal_distance(robot, bodies, step):
    """From the distances seen at q, the bound at q' is at most coal's distance at q' for
    every geometry pair, and within the motion of the pieces of it for a small step."""
    rng = np.random.default_rng(7)
    task = SelfCollisionAvoidance(robot, [bodies])
    geometry = task._geometry
    for _ in range(15):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        seen = [np.concatenate([relative_placement(robot, bodies), [r.min_distance]])
                for r in every_distance(robot, geometry)]
        q_next = (random_state(robot, rng)[0] if step is None
                  else pin.integrate(robot.model, q, step * v / np.linalg.norm(v)))
        robot.update(q_next, v)
        relative = relative_placement(robot, bodies)
        for g, result in enumerate(every_distance(robot, geometry)):
            bound = lower_bound(relative, np.concatenate([pieces(task)[g, :4], seen[g]]))
            assert bound <= result.min_distance + 1e-9
            if step == 1e-4:  # a point of the body moves by at most ~ 1e-4 × (1 + lever)
                assert bound >= result.min_distance - 5e-4


def random_walk(robot, rng, steps: int):
    """(q, v) along a walk at 1 kHz from random states, a new one every 40 steps."""
    states = []
    for i in range(steps):
        if i % 40 == 0:
            q, v = random_state(robot, rng, velocity_noise=0.3)
        q = pin.integrate(robot.model, q, v * 1e-3)
        states.append((q, v))
    return states


@pytest.mark.parametrize("reach", ["all within", "half within"])
def test_results_are_those_of_computing_every_pair(robot, bodies, reach, monkeypatch):
    """Along random walks: the closest pair's distance, witness points that realise it,
    and the row's bound (−inf exactly when the closest pair is beyond the influence
    distance: half of the states), as if every geometry pair were computed; and fewer
    pairs are."""
    states = random_walk(robot, np.random.default_rng(8), 200)
    geometry = SelfCollisionAvoidance(robot, [bodies])._geometry
    expected = []
    for q, v in states:
        robot.update(q, v)
        expected.append(min(r.min_distance for r in every_distance(robot, geometry)))
    influence = 10.0 if reach == "all within" else float(np.median(expected))
    task = SelfCollisionAvoidance(robot, [bodies], influence=influence)
    compute_distance, calls = pin.computeDistance, []

    def counted(*args):
        calls.append(args[-1])
        return compute_distance(*args)

    for (q, v), distance in zip(states, expected):
        robot.update(q, v)
        with monkeypatch.context() as patch:
            patch.setattr(pin, "computeDistance", counted)
            rows = task.compute(robot, {}, 0.0)
            result = task.distances(robot)[0]
        assert result.min_distance == pytest.approx(distance, abs=AGREE)
        gap = result.getNearestPoint2() - result.getNearestPoint1()  # (the witness points
        assert np.linalg.norm(gap) == pytest.approx(abs(result.min_distance), abs=1e-9)
        assert gap @ result.normal == pytest.approx(result.min_distance, abs=1e-9)
        # of parallel faces are not unique: GJK's guess picks them)
        if distance >= influence:
            assert rows.lower[0] == -np.inf and not rows.E_qdd[0].any()
        else:
            assert np.isfinite(rows.lower[0]) and rows.E_qdd[0].any()
    assert len(calls) < 0.5 * 2 * len(states) * len(geometry.collisionPairs)
