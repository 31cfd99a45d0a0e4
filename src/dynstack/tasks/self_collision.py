"""Self-collision avoidance: velocity-damper inequalities between pairs of bodies."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.tasks._collision_kernels import distance_row
from dynstack.tasks._common import positive
from dynstack.tasks.base import RowLayout, Task


class SelfCollisionAvoidance(Task):
    """Keep pairs of bodies at least ``margin`` apart (Faverjon & Tournassoud's velocity
    damper, written on q̈), from the distances of their collision geometries.

    For each pair, coal (through Pinocchio's geometry model) gives the distance d of the
    two bodies' convex hulls, the witness points p_a, p_b and the unit normal n from a to
    b. With the LOCAL_WORLD_ALIGNED quantities of each body's frame f (origin o, J, drift,
    ω) and r = p − o, the witness point of a body moves with

        nᵀ ṗ = (nᵀ J_lin + (r × n)ᵀ J_ang) q̇,
        nᵀ p̈ = (same row) q̈ + nᵀ a + α·(r × n) + nᵀ (ω × (ω × r))   (a, α: the drift)

    so ḋ = E q̇ with E = row_b − row_a, and d̈ ≥ E q̈ + (the drifts' difference) (the term
    |ṗ_b − ṗ_a|²_⊥ / d left out is ≥ 0 for point witnesses: the rows are conservative).
    Within the influence distance d_i, one row per pair asks that the distance rate at
    the next cycle stays above the damper's::

        E q̈ ≥ (−ξ (d − margin) / (d_i − margin) − ḋ) / dt − drift,   d < d_i

    and nothing (a lower bound of −inf) farther away.

    Args:
        robot: the Robot (``urdf_path`` and ``package_dirs`` give its collision
            geometry, unless ``geometry_model`` is given).
        pairs: (body a, body b) pairs of frame names: the collision geometries moved by
            each frame's joint are kept apart from the other's.
        margin: the distance kept (m); influence: d_i (m), > margin.
        speed: ξ (m/s), the approach speed allowed at d_i.
        dt: the control period (s).
        geometry_model: a ``pin.GeometryModel`` of the robot to read the bodies from
            (default: the URDF's collision geometry); each body's geometries are
            replaced by their convex hulls.
        name: default ``"self_collision"``.
    """

    def __init__(self, robot, pairs, margin: float = 0.03, influence: float = 0.10,
                 speed: float = 0.3, dt: float = 1e-3, geometry_model=None,
                 name: str = "self_collision"):
        pairs = [tuple(pair) for pair in pairs]
        if not pairs or any(len(pair) != 2 or pair[0] == pair[1] for pair in pairs):
            raise ValueError(f"pairs must be (body a, body b) pairs of distinct bodies, "
                             f"got {pairs!r}")
        super().__init__(robot, name, tuple(dict.fromkeys(body for pair in pairs for body in pair)))
        self.margin = positive("margin", margin)
        self.influence = positive("influence", influence)
        if self.influence <= self.margin:
            raise ValueError(f"influence ({influence}) must exceed margin ({margin})")
        self.speed = positive("speed", speed)
        self.dt = positive("dt", dt)
        self.pairs = pairs
        source = geometry_model if geometry_model is not None else _collision_model(robot)
        self._geometry, self._pairs = _pair_geometry(robot, source, pairs)
        self._geometry_data = pin.GeometryData(self._geometry)
        self._slots = [(robot.frame_slot(a), robot.frame_slot(b)) for a, b in pairs]

    def distances(self, robot) -> list[pin.DistanceResult]:
        """For each pair, coal's result for the closest of its geometry pairs at the
        robot's last update (min_distance, nearest points, normal from a to b)."""
        pin.updateGeometryPlacements(robot.model, robot.data, self._geometry,
                                     self._geometry_data)
        results = []
        for indices in self._pairs:
            best = None
            for index in indices:
                result = pin.computeDistance(self._geometry, self._geometry_data, index)
                if best is None or result.min_distance < best.min_distance:
                    best = result
            results.append(best)
        return results

    def error(self, robot, t: float) -> np.ndarray:
        """(n_pairs,) the distance of each pair minus the margin (negative: too close)."""
        return np.array([r.min_distance for r in self.distances(robot)]) - self.margin

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(len(self.pairs))

    def write_rows(self, robot, contacts, t: float, block) -> None:
        batch = robot.frame_batch()
        block.upper[:] = np.inf
        for k, (result, (slot_a, slot_b)) in enumerate(zip(self.distances(robot), self._slots)):
            rate, drift = distance_row(*batch, slot_a, slot_b, result.getNearestPoint1(),
                                       result.getNearestPoint2(), result.normal,
                                       block.E_qdd[k])
            d = result.min_distance
            if d >= self.influence:
                block.lower[k] = -np.inf
                continue
            damper = -self.speed * (d - self.margin) / (self.influence - self.margin)
            block.lower[k] = (damper - rate) / self.dt - drift


def _collision_model(robot) -> pin.GeometryModel:
    urdf = getattr(robot, "urdf_path", None)
    if urdf is None:
        raise ValueError(f"{robot.name} has no urdf_path: give SelfCollisionAvoidance a "
                         "geometry_model")
    return pin.buildGeomFromUrdf(robot.model, str(urdf), pin.GeometryType.COLLISION,
                                 package_dirs=getattr(robot, "package_dirs", None) or [])


def _pair_geometry(robot, source: pin.GeometryModel, pairs):
    """A geometry model holding only the geometries of the bodies of ``pairs`` (those
    on each body frame's joint, meshes as their convex hulls) and, per pair, the indices
    of its collision pairs in it."""
    model = robot.model
    by_body: dict[str, list] = {}
    for body in {body for pair in pairs for body in pair}:
        joint = model.frames[model.getFrameId(body)].parentJoint
        found = [obj for obj in source.geometryObjects if obj.parentJoint == joint]
        if not found:
            moving = sorted({model.names[obj.parentJoint] for obj in source.geometryObjects})
            raise ValueError(f"body {body!r} (moved by joint {model.names[joint]!r}) has no "
                             f"collision geometry; joints that carry some: "
                             f"{', '.join(moving[:12])}{' ...' if len(moving) > 12 else ''}")
        by_body[body] = found
    geometry = pin.GeometryModel()
    ids: dict[str, list[int]] = {}
    for body, objects in by_body.items():
        ids[body] = []
        for obj in objects:
            copy = obj.copy()
            shape = copy.geometry
            if hasattr(shape, "buildConvexRepresentation"):
                shape.buildConvexRepresentation(False)
                copy.geometry = shape.convex
            ids[body].append(geometry.addGeometryObject(copy))
    indices = []
    for a, b in pairs:
        first = len(geometry.collisionPairs)
        for i in ids[a]:
            for j in ids[b]:
                geometry.addCollisionPair(pin.CollisionPair(i, j))
        indices.append(list(range(first, len(geometry.collisionPairs))))
    return geometry, indices
