"""Self-collision avoidance: velocity-damper inequalities between pairs of bodies."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.tasks._collision_kernels import (DONE_NEAR, NEEDS_DISTANCE, NORMAL_FROM_POINTS,
                                               closest_bound, new_state, pair_row,
                                               pair_row_from_points, record, split)
from dynstack.tasks._common import positive
from dynstack.tasks.base import RowLayout, Task

GJK_TOLERANCE = 1e-9
"""coal's GJK tolerance for the distances (its default, 1e-6, stops early on hulls of
thousands of vertices, g1's: ḋ = E v was then 10 % off its finite differences)."""


_INF = float("inf")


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

    and nothing (a lower bound of −inf, a zero row) farther away.

    Cost: a body is several geometries (Talos's right hand: 10 against the torso's 1),
    but a cycle computes one distance per pair, as a rule. The task keeps, per geometry
    pair, the distance last computed and the bodies' relative placement then; as a piece
    moves by at most |Δ(T c)| + 2 sin(Δθ/2) r (its bounding ball (c, r), T = H_b⁻¹ H_a),
    that distance less this motion bounds the current one from below. The pair found
    closest last cycle is computed first (GJK warm-started from its last solution), and
    another only while its bound is below the smallest distance computed, so the result
    is that of computing every pair; a pair whose bounds all exceed d_i costs no
    distance (its cost: docs/benchmarks.md, the bench's task rows of one more level).
    When that bound shows the computed pair apart, d is |p_b − p_a| (the same to
    rounding), so a cycle reads only the witness points from coal; the numba kernels
    keep their state in one array, so that each call passes few arguments. The hulls
    are exact (qhull's): GJK climbs a hull's neighbours and visits a few vertices
    however many it has, so simplified hulls (inflated by their deviation, to stay
    conservative) would cost accuracy for no speed.

    Args:
        robot: the Robot (``urdf_path`` and ``package_dirs`` give its collision
            geometry, unless ``geometry_model`` is given).
        pairs: (body a, body b) pairs of frame names: the collision geometries moved by
            each frame's joint are kept apart from the other's.
        margin: the distance kept (m); influence: d_i (m), > margin.
        speed: ξ (m/s), the approach speed allowed at d_i.
        dt: the control period (s).
        geometry_model: a ``pin.GeometryModel`` of the robot to read the bodies from
            (default: the URDF's collision geometry); each body's meshes are
            replaced by their convex hulls (qhull's, through coal).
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
        margin, influence = positive("margin", margin), positive("influence", influence)
        if influence <= margin:
            raise ValueError(f"influence ({influence}) must exceed margin ({margin})")
        damper = (margin, influence, positive("speed", speed), positive("dt", dt))
        self.pairs = pairs
        source = geometry_model if geometry_model is not None else _collision_model(robot)
        self._geometry, groups = _pair_geometry(robot, source, pairs)
        self._geometry_data = pin.GeometryData(self._geometry)
        for request in self._geometry_data.distanceRequests:
            request.gjk_initial_guess = pin.hppfcl.GJKInitialGuess.CachedGuess  # last cycle's
            request.gjk_tolerance = GJK_TOLERANCE
        self._state = new_state(len(pairs), len(self._geometry.collisionPairs))
        bodies, pieces = split(self._state)  # (its layout: _collision_kernels)
        for row, (a, b), group in zip(bodies, pairs, groups):
            row[:8] = (robot.frame_slot(a), robot.frame_slot(b), group[0], group[-1] + 1, *damper)
        pieces[:, :4] = _piece_balls(robot.model, self._geometry, pairs, groups)
        self._influence = influence
        self._last = [group[0] for group in groups]
        self._near = [True] * len(pairs)
        self._placed_for = None
        self._spare_rows = (np.empty((len(pairs), robot.nv)), np.empty(len(pairs)),
                            np.empty(len(pairs)))

    margin = property(lambda self: float(self._state[0, 4]), doc="the distance kept (m)")
    influence = property(lambda self: float(self._state[0, 5]), doc="d_i (m)")
    speed = property(lambda self: float(self._state[0, 6]), doc="ξ (m/s)")
    dt = property(lambda self: float(self._state[0, 7]), doc="the control period (s)")

    def distances(self, robot) -> list[pin.DistanceResult]:
        """For each pair, coal's result for the closest of its geometry pairs at the
        robot's last update (min_distance, nearest points, normal from a to b)."""
        batch = robot.frame_batch()
        return [self._closest(robot, batch, k, np.inf, *self._spare_rows)
                for k in range(len(self.pairs))]

    def _closest(self, robot, batch, k: int, cutoff: float, E, lower, upper):
        """Coal's result for pair k's closest geometry pair, with row k of (``E``,
        ``lower``, ``upper``) ← its row (``pair_row``); None and row k's bounds ← (−inf,
        inf) when no geometry pair can be closer than ``cutoff`` (``E``'s row, zero in a
        cycle's block, as it is).

        The geometry pair found closest last time is computed first (or, when that one was
        beyond the influence distance, the one of smallest lower bound, if below
        ``cutoff``); another one is computed only while its lower bound
        (``_collision_kernels``: its last computed distance less how far its piece has
        moved since) is below the smallest distance computed: the result is that of
        computing them all. As a rule the distance is the witness points' (``pair_row``:
        two reads of coal's result), and :meth:`_settle` finishes the other cases."""
        H, J, v, drift = batch
        g = self._last[k]
        if not self._near[k]:
            g, lowest = closest_bound(H, self._state, k)
            if lowest >= cutoff:
                lower[k], upper[k] = -_INF, _INF
                return None
        if self._placed_for is not H:  # Robot.frame_batch: new arrays at every update
            pin.updateGeometryPlacements(robot.model, robot.data, self._geometry,
                                         self._geometry_data)
            self._placed_for = H
        result = pin.computeDistance(self._geometry, self._geometry_data, g)
        code = pair_row_from_points(H, J, v, drift, self._state, k, g,
                                    result.getNearestPoint1(), result.getNearestPoint2(), E,
                                    lower, upper)
        if code >= 0 or code == NEEDS_DISTANCE:
            g, result, code = self._settle(batch, k, g, result, E, lower, upper)
        self._last[k], self._near[k] = g, code == DONE_NEAR
        return result

    def _settle(self, batch, k: int, g: int, result, E, lower, upper):
        """(g, coal's result, ``pair_row``'s code) for pair k from geometry pair g's
        ``result``, with coal's distance (and, near contact, its normal), computing the
        geometry pairs that may be closer."""
        state = self._state
        while True:
            distance = result.min_distance
            point_a = result.getNearestPoint1()
            code = pair_row(*batch, state, k, g, distance, point_a,
                            result.getNearestPoint2(),
                            point_a if distance > NORMAL_FROM_POINTS else result.normal,
                            E, lower, upper)
            if code < 0:
                return g, result, code
            candidate = pin.computeDistance(self._geometry, self._geometry_data, code)
            record(state, k, code, candidate.min_distance)
            if candidate.min_distance < distance:
                g, result = code, candidate

    def error(self, robot, t: float) -> np.ndarray:
        """(n_pairs,) the distance of each pair minus the margin (negative: too close)."""
        return np.array([r.min_distance for r in self.distances(robot)]) - self.margin

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(len(self.pairs))

    def write_rows(self, robot, contacts, t: float, block) -> None:
        batch, E, lower, upper = robot.frame_batch(), block.E_qdd, block.lower, block.upper
        for k in range(len(self.pairs)):
            self._closest(robot, batch, k, self._influence, E, lower, upper)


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
            if hasattr(shape, "buildConvexHull"):  # a mesh: its hull (qhull's), whose
                shape.buildConvexHull(True, "Qt")  # neighbours GJK's support climbs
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


def _piece_balls(model, geometry: pin.GeometryModel, pairs, groups) -> np.ndarray:
    """(n geometry pairs, 4): per geometry pair, a ball (centre in the coordinates of
    body a's frame, radius) holding its piece on body a (its local AABB's)."""
    balls = np.empty((len(geometry.collisionPairs), 4))
    for (a, _), group in zip(pairs, groups):
        frame = model.frames[model.getFrameId(a)].placement
        for g in group:
            obj = geometry.geometryObjects[geometry.collisionPairs[g].first]
            obj.geometry.computeLocalAABB()
            balls[g, :3] = (frame.inverse() * obj.placement).act(obj.geometry.aabb_center)
            balls[g, 3] = obj.geometry.aabb_radius
    return balls
