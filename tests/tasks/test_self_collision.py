"""SelfCollisionAvoidance: its rows against finite differences and closed forms (two
spheres on the robot), and a closed loop in which a hand driven through the torso stops
at the margin."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hand_into_torso import hand_into_torso
from shared_references import random_state
from task_references import Reference, along, first_derivative, second_derivative

import dynstack
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import SelfCollisionAvoidance

RADII = (0.06, 0.11)
OFFSETS = (np.array([0.02, -0.01, 0.03]), np.array([0.05, 0.0, 0.1]))


def spheres(robot, bodies, radii=RADII):
    """A geometry model of one sphere on each of two bodies (at OFFSETS in their frames)."""
    geometry = pin.GeometryModel()
    for body, radius, offset in zip(bodies, radii, OFFSETS):
        frame = robot.model.frames[robot.model.getFrameId(body)]
        placement = frame.placement * pin.SE3(np.eye(3), offset)
        obj = pin.GeometryObject(f"{body}_sphere", frame.parentJoint,
                                 robot.model.getFrameId(body), placement,
                                 pin.hppfcl.Sphere(radius) if hasattr(pin, "hppfcl")
                                 else __import__("coal").Sphere(radius))
        geometry.addGeometryObject(obj)
    return geometry


def centre(reference, q, body, k):
    return reference.placement(q, body).act(OFFSETS[k])


@pytest.fixture()
def bodies(robot):
    return robot.frames["right_hand"], robot.frames["chest"]


@pytest.mark.parametrize("seen", [False, True], ids=["first call", "distance seen"])
@pytest.mark.parametrize("radii", [RADII, (0.4, 0.6)], ids=["apart", "overlapping"])
def test_sphere_distance_rate_and_drift_in_closed_form(robot, bodies, radii, seen):
    """Apart, the normal is taken from the witness points; overlapping (a negative
    distance), from coal. At a first call the rows use coal's distance; once it has been
    seen there, apart, the witness points' (``pair_row_from_points``)."""
    rng = np.random.default_rng(41)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    reference = Reference(robot.model)
    task = SelfCollisionAvoidance(robot, [bodies], influence=10.0,
                                  geometry_model=spheres(robot, bodies, radii))
    rows = task.compute(robot, {}, 0.0) if not seen else None
    result = task.distances(robot)[0]
    if seen:
        rows = task.compute(robot, {}, 0.0)

    def distance(qq):
        return (np.linalg.norm(centre(reference, qq, bodies[1], 1)
                               - centre(reference, qq, bodies[0], 0)) - sum(radii))

    assert (distance(q) > 0.0) == (radii == RADII)
    assert result.min_distance == pytest.approx(distance(q), abs=1e-9)
    rate = first_derivative(lambda s: distance(along(robot, q, v, s)))
    assert rows.E_qdd[0] @ v == pytest.approx(rate, rel=1e-5, abs=1e-7)

    normal = np.asarray(result.normal)
    accelerations = [second_derivative(lambda s, k=k: centre(reference, along(robot, q, v, s),
                                                             bodies[k], k)) for k in (0, 1)]
    spin = 0.0
    for k, body in enumerate(bodies):
        omega = reference.velocity(q, v, body)[3:]
        spin += radii[k] * (omega @ omega - (omega @ normal) ** 2)
    drift = normal @ (accelerations[1] - accelerations[0]) + spin
    expected_lower = (-task.speed * (distance(q) - task.margin)
                      / (task.influence - task.margin) - rate) / task.dt - drift
    assert rows.lower[0] == pytest.approx(expected_lower, rel=1e-4, abs=1e-3)
    assert rows.upper[0] == np.inf


@pytest.mark.parametrize("seen", [False, True], ids=["first call", "distance seen"])
def test_mesh_distance_rate_by_finite_differences(robot, bodies, seen):
    """Convex hulls of the URDF's collision meshes: ḋ = E v (the witness points move
    along the hulls' faces; d is differentiable away from the hulls' edges), from coal's
    distance and from the witness points' (a second call)."""
    rng = np.random.default_rng(42)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    task = SelfCollisionAvoidance(robot, [bodies], influence=10.0)
    if seen:
        task.distances(robot)
    rows = task.compute(robot, {}, 0.0)

    def distance(s):
        robot.update(along(robot, q, v, s), v)
        return task.distances(robot)[0].min_distance

    rate = first_derivative(distance, step=1e-6)
    robot.update(q, v)
    assert rows.E_qdd[0] @ v == pytest.approx(rate, rel=1e-3, abs=1e-5)


def world_vertices(robot, obj):
    """The vertices of a URDF collision mesh (scaled when loaded) in the world, at the
    robot's last update."""
    placement = robot.data.oMi[obj.parentJoint] * obj.placement
    return np.asarray(obj.geometry.vertices()) @ placement.rotation.T + placement.translation


def test_mesh_distance_is_that_of_the_meshes_convex_hulls(robot, bodies):
    """On random states, each body's pieces against the other's: coal's distance is the
    distance of the hulls of the URDF meshes' vertices: its witness points lie in the
    hulls (scipy's), so d ≥ the hulls' distance, and the hulls' supports along its normal
    are d apart, so d ≤ it (a separating gap bounds the distance from below)."""
    from scipy.spatial import ConvexHull

    from dynstack.tasks.self_collision import _collision_model

    source = _collision_model(robot)
    task = SelfCollisionAvoidance(robot, [bodies], influence=10.0)
    rng = np.random.default_rng(43)
    checked = 0
    for _ in range(5):
        robot.update(*random_state(robot, rng))
        data = pin.GeometryData(task._geometry)
        pin.updateGeometryPlacements(robot.model, robot.data, task._geometry, data)
        for g, pair in enumerate(task._geometry.collisionPairs):
            objects = [task._geometry.geometryObjects[i] for i in (pair.first, pair.second)]
            meshes = [source.geometryObjects[source.getGeometryId(obj.name)] for obj in objects]
            if not all(hasattr(mesh.geometry, "vertices") for mesh in meshes):
                continue
            result = pin.computeDistance(task._geometry, data, g)
            vertices = [world_vertices(robot, mesh) for mesh in meshes]
            for points, witness in zip(vertices, (result.getNearestPoint1(),
                                                  result.getNearestPoint2())):
                hull = ConvexHull(points)
                assert (hull.equations[:, :3] @ witness + hull.equations[:, 3]).max() < 1e-9
            normal = np.asarray(result.normal)
            gap = (vertices[1] @ normal).min() - (vertices[0] @ normal).max()
            assert gap <= result.min_distance + 1e-12
            assert gap == pytest.approx(result.min_distance, abs=1e-6)  # 5e-7 m seen on g1's
            # curved hulls of ~2000 vertices, where GJK converges slowly
            checked += 1
    assert checked > 0


def _hand_through_torso(robot, avoid: bool, geometry=None, seconds: float = 1.5,
                        dt: float = 2e-3):
    """Talos standing, the right hand driven to the chest frame's origin (inside the
    torso); the smallest distance between the right gripper and the torso over the run."""
    controller, avoidance = hand_into_torso(robot, avoid, dt, geometry)
    integrator = RigidContactIntegrator(robot, dt)
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    closest = np.inf
    for i in range(int(seconds / dt)):
        command = controller.step(q, v, i * dt)
        assert command.ok, command.status
        closest = min(closest, avoidance.distances(robot)[0].min_distance)
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
    return closest, avoidance.margin


def test_a_hand_driven_into_a_torso_sphere_stops_at_the_margin():
    """Spheres (smooth: the witness points move continuously): the damper's margin holds."""
    robot = dynstack.load_robot("talos")
    hand, chest = robot.frames["right_hand"], robot.frames["chest"]
    proxies = spheres(robot, (hand, chest))
    closest_free, margin = _hand_through_torso(robot, False, proxies)
    closest, _ = _hand_through_torso(robot, True, proxies)
    print(f"\nclosest gripper-torso sphere distance: {closest_free:.4f} m without, "
          f"{closest:.4f} m with the avoidance (margin {margin} m)")
    assert closest_free < 0.0
    assert margin - 1e-3 <= closest < 0.25  # held inside the influence distance


def test_a_hand_driven_through_the_torso_meshes_does_not_touch_it():
    """The convex hulls of the URDF's meshes: the witness points jump between faces as
    the hand slides along the torso, and each jump costs some of the margin."""
    robot = dynstack.load_robot("talos")
    closest_free, margin = _hand_through_torso(robot, avoid=False)
    closest, _ = _hand_through_torso(robot, avoid=True)
    print(f"\nclosest gripper-torso hull distance: {closest_free:.4f} m without, "
          f"{closest:.4f} m with the avoidance (margin {margin} m)")
    assert closest_free < 0.0  # the hand goes into the torso
    assert closest >= margin - 0.01


def test_bad_pairs(robot, bodies):
    with pytest.raises(ValueError, match="pairs"):
        SelfCollisionAvoidance(robot, [(bodies[0], bodies[0])])
    with pytest.raises(ValueError, match="influence"):
        SelfCollisionAvoidance(robot, [bodies], margin=0.2, influence=0.1)
    with pytest.raises(ValueError, match="no collision geometry"):
        SelfCollisionAvoidance(robot, [bodies], geometry_model=pin.GeometryModel())
