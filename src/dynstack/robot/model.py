"""The `Robot` cache: one Pinocchio evaluation per control cycle, read by every task.

`Robot.update(q, v)` runs the smallest set of Pinocchio algorithms that yields what the
tasks, contacts and formulations read (interfaces.md, section 2):

1. ``crba(q, Convention.WORLD)``: the joint placements, the joint-space inertia A and,
   as a by-product of the WORLD convention, the joint Jacobians ``data.J``, so no
   separate ``computeJointJacobians`` pass is needed. Unlike the LOCAL convention (upper
   triangle only), the WORLD variant fills the whole symmetric matrix (checked by the
   tests), so no symmetrisation pass is needed;
2. ``nonLinearEffects(q, v)``: b = gravity + Coriolis, what ``rnea(q, v, 0)`` returns
   (to round-off) without the joint-acceleration terms of RNEA (4.6 against 7.2 µs on
   Talos), and on the way the joints' spatial velocities (``data.v``) and their spatial
   accelerations at q̈ = 0 with gravity (``data.a_gf``): the drift terms J̇q̇ and the
   COM drift come from them (:mod:`dynstack.robot._frame_kernels` adds g back);
3. the COM's position, velocity, drift and Jacobian by one numba call on the joints'
   placements, velocities, accelerations and Jacobians
   (:func:`~dynstack.robot._frame_kernels.com_terms_from_joints`: what
   ``centerOfMass(ACCELERATION)`` and ``jacobianCenterOfMass`` give).

Without the joint views below (a Pinocchio whose Data is laid out otherwise), update
runs ``forwardKinematics(q, v, 0)``, ``centerOfMass(ACCELERATION)`` and
``jacobianCenterOfMass`` instead of step 3, and the frames are read by Pinocchio's frame
functions, which read ``data.a``: the accelerations at q̈ = 0 without gravity. With them,
that pass is saved (3.7 µs on Talos).

Frame quantities (placement, LOCAL_WORLD_ALIGNED Jacobian, velocity and classical
acceleration at q̈ = 0) of the registered frames are read lazily, all at once: the first
read of any of them after an update computes the four of every registered frame in one
numba call (:meth:`Robot.frame_batch`) on read-only views of the joints' placements,
velocities, accelerations (with gravity) and Jacobians in ``data``
(:mod:`dynstack.robot._frame_kernels`). A task reads its frame's four with one lookup
(:meth:`Robot.frame_motion`); the control cycle hands the batch to its contact kernel.
The values are those of an evaluation right after the update, as long as no other code
runs a Pinocchio algorithm on ``Robot.data`` (it is the Robot's own cache).
"""

from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynstack.robot._data_views import joint_views
from dynstack.robot._frame_kernels import com_terms_from_joints, frames_from_joints
from dynstack.robot._state_kernels import normalize_state
from dynstack.robot.joints import (
    check_supported,
    position_limits_in_velocity_order,
    unit_norm_slices,
)

LOCAL_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

QUATERNION_NORM_TOLERANCE = 1e-3
"""Largest | ‖quat‖ − 1 | (relative to the unit norm) of the free-flyer quaternion that
``update`` accepts; it divides such a quaternion by its norm. Round-off, a logged or
single-precision state and an integrator between its renormalisations stay far below
it; a norm off by more is a caller's bug (a wrong layout or integration), refused. The
same tolerance holds for the unit coordinates of the other nq ≠ nv joints (continuous,
spherical, planar: :mod:`dynstack.robot.joints`)."""


@dataclass(frozen=True)
class ContactSurface:
    """A planar contact surface rigidly attached to a frame.

    Attributes:
        name: surface name, e.g. ``"left_sole"``.
        frame: name of the Pinocchio frame the points are expressed in.
        points: (k, 3) contact points in ``frame`` coordinates (corners of the surface).
        normal_in_frame: (3,) unit outward normal of the surface, in ``frame``
            coordinates; the environment pushes along it.
    """

    name: str
    frame: str
    points: np.ndarray
    normal_in_frame: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        points = np.array(self.points, dtype=float)
        normal = np.array(self.normal_in_frame, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3:
            raise ValueError(f"points of surface {self.name!r} have shape {points.shape}, "
                             "expected (k, 3)")
        if normal.shape != (3,) or abs(np.linalg.norm(normal) - 1.0) > 1e-9:
            raise ValueError(f"normal_in_frame of surface {self.name!r} must be a unit (3,) "
                             f"vector, got {normal}")
        points.flags.writeable = False
        normal.flags.writeable = False
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "normal_in_frame", normal)


class _FrameReader:
    """What :func:`dynstack.robot._frame_kernels.frames_from_joints` reads of frames
    ``frame_ids`` besides the joints' quantities: each frame's parent joint, placement in
    it and support columns."""

    def __init__(self, model, frame_ids: tuple[int, ...]) -> None:
        self.frame_ids = frame_ids
        frames = [model.frames[frame_id] for frame_id in frame_ids]
        self.parents = np.array([frame.parentJoint for frame in frames], dtype=np.int64)
        self.local_rotations = np.array([frame.placement.rotation for frame in frames])
        self.local_translations = np.array([frame.placement.translation for frame in frames])
        self.supports = np.zeros((len(frames), model.nv), dtype=np.uint8)
        for k, frame in enumerate(frames):
            for joint in model.supports[frame.parentJoint][1:]:
                first = model.idx_vs[joint]
                self.supports[k, first : first + model.nvs[joint]] = 1

    def read(self, joint_views, homogeneous, jacobian, velocity, drift) -> None:
        """The frames' quantities from the joints' (``_data_views.joint_views``), in one call."""
        placements, velocities, accelerations, jacobians = joint_views
        frames_from_joints(placements, velocities, accelerations, jacobians, self.parents,
                           self.local_rotations, self.local_translations, self.supports,
                           homogeneous, jacobian, velocity, drift)

    def read_by_pinocchio(self, model, data, homogeneous, jacobian, velocity, drift) -> None:
        """The same quantities from Pinocchio's frame functions, four calls per frame."""
        for k, frame_id in enumerate(self.frame_ids):
            homogeneous[k] = pin.updateFramePlacement(model, data, frame_id).homogeneous
            jacobian[k] = pin.getFrameJacobian(model, data, frame_id, LOCAL_WORLD_ALIGNED)
            velocity[k] = pin.getFrameVelocity(model, data, frame_id, LOCAL_WORLD_ALIGNED).vector
            drift[k] = pin.getFrameClassicalAcceleration(model, data, frame_id,
                                                         LOCAL_WORLD_ALIGNED).vector


class _FrameCache:
    """The quantities of one registered frame at update number ``stamp``: views of its
    row of the Robot's frame batch (:meth:`Robot.frame_batch`): the homogeneous placement
    matrix (and the pin.SE3 of it, made on first use), LOCAL_WORLD_ALIGNED Jacobian,
    velocity and classical acceleration at q̈ = 0. The batch is new at every update
    (never a view of ``data``), so values kept from an earlier cycle stay valid."""

    __slots__ = ("frame_id", "slot", "stamp", "_placement", "homogeneous", "jacobian",
                 "velocity", "drift")

    def __init__(self, frame_id: int, slot: int) -> None:
        self.frame_id = frame_id
        self.slot = slot
        self.stamp = -1

    def refresh(self, batch, stamp: int) -> None:
        slot = self.slot
        homogeneous, jacobian, velocity, drift = batch
        self.homogeneous, self.jacobian = homogeneous[slot], jacobian[slot]
        self.velocity, self.drift = velocity[slot], drift[slot]
        self._placement = None
        self.stamp = stamp

    @property
    def placement(self) -> pin.SE3:
        """The placement as a pin.SE3, made when first asked (the readers of every cycle,
        task errors and support points, use ``homogeneous``)."""
        if self._placement is None:
            self._placement = pin.SE3(self.homogeneous)
        return self._placement


class Robot:
    """A Pinocchio model with its per-cycle cache of everything the tasks read.

    Build one with :func:`dynstack.load_robot`, which also fills ``urdf_path``,
    ``package_dirs``, ``source`` and ``notes``. After construction the state is
    ``(q_ref, 0)``, already evaluated, so accessors work before the first control cycle.
    Every update allocates fresh arrays, so values kept from an earlier cycle stay
    valid; the returned arrays are shared with other readers and must not be mutated.
    The model's sizes, mass, gravity, limits and its bodies' masses and centres of mass
    (for the COM terms) are read at construction: build a new Robot after changing them.

    Attributes:
        name: the robot's name (its catalogue name, or the URDF's robot name).
        urdf_path: the URDF the model was built from (Path), None when not given.
        package_dirs: list[str], the folders where the URDF's ``package://`` URIs resolve.
        source: JSON-able ``{"robot": <catalogue name or path>, **keywords}`` such that
            ``load_robot(source.pop("robot"), **source)`` rebuilds this robot; None for a
            Robot made by this constructor directly.
        notes: what the description adjusted and why.
        model, data: the Pinocchio model and its data (the cache of one evaluation;
            frame quantities are read from it lazily, so no other code may run a
            Pinocchio algorithm on it).
        nq, nv, na: sizes of q, v and of the actuated velocities (the last ``na`` of v).
        parent_dof: (nv,) int64, the velocity index before each one on the path to the
            root (the previous dof of the same joint, else the last dof of the parent
            joint; −1 at the root): A[i, j] ≠ 0 only where one of i, j is an ancestor of
            the other, the sparsity the reduced formulation's factorisation follows.
        has_free_flyer: whether the root joint is a free flyer (then ``na = nv - 6``).
        mass: total mass [kg]. gravity: (3,) gravity vector [m/s²], world frame.
        q_ref: (nq,) standing reference posture (feet flat on z = 0 for humanoids).
        frames: role -> frame name (roles among left_foot, right_foot, left_hand,
            right_hand, waist, chest, head, camera; tool for arms).
        surfaces: name -> :class:`ContactSurface`.
        lower_position_limit, upper_position_limit, velocity_limit, effort_limit:
            (na,) limits of the actuated joints, one per velocity dof, in velocity order.
            A dof of an nq = nv joint has its coordinate's position limits; a dof of an
            nq ≠ nv joint (continuous, spherical, planar) has ±inf position limits
            (:mod:`dynstack.robot.joints`). A velocity or effort limit the URDF leaves at 0
            (unspecified, e.g. romeo's fingers) is +inf.
        actuated_joint_names: names of the actuated joints, in velocity order.
        q, v: state of the last update.
        A: (nv, nv) symmetric joint-space inertia. b: (nv,) gravity + Coriolis,
            b = rnea(q, v, 0) (computed by nonLinearEffects), so that A q̈ + b = Sᵀτ + Jᵀf.
        com, com_velocity, com_drift: (3,) COM position, velocity and acceleration at
            q̈ = 0 (J̇_com q̇). J_com: (3, nv) COM Jacobian.
    """

    def __init__(self, name: str, model: pin.Model, q_ref: np.ndarray,
                 frames: dict[str, str], surfaces: dict[str, ContactSurface],
                 urdf_path=None, package_dirs=(), notes: str = "") -> None:
        check_supported(model, name)
        self.name = name
        self.urdf_path = None if urdf_path is None else Path(urdf_path)
        self.package_dirs = [str(folder) for folder in package_dirs]
        self.source: dict | None = None
        self.notes = notes
        self.model = model
        self.data = model.createData()
        self.nq = model.nq
        self.nv = model.nv
        self.has_free_flyer = (model.njoints > 1
                               and model.joints[1].shortname() == "JointModelFreeFlyer")
        root_nv = 6 if self.has_free_flyer else 0
        self.na = self.nv - root_nv
        self.parent_dof = _parent_dofs(model)
        self._unit_norm = unit_norm_slices(model, 2 if self.has_free_flyer else 1)
        self.mass = float(pin.computeTotalMass(model))
        self.gravity = np.array(model.gravity.linear)
        self.frames = dict(frames)
        self.surfaces = dict(surfaces)
        self.actuated_joint_names = [model.names[j] for j in range(1, model.njoints)
                                     if model.joints[j].idx_v >= root_nv
                                     for _ in range(model.joints[j].nv)]
        self.lower_position_limit, self.upper_position_limit = \
            position_limits_in_velocity_order(model, root_nv)
        self.velocity_limit = _unspecified_as_infinite(model.velocityLimit[root_nv:])
        self.effort_limit = _unspecified_as_infinite(model.effortLimit[root_nv:])
        self._zero_acceleration = np.zeros(self.nv)
        self._masses = np.array([inertia.mass for inertia in model.inertias])
        self._levers = np.array([inertia.lever for inertia in model.inertias])
        self._joint_parents = np.array(model.parents, dtype=np.int64)
        self._joint_first_dof = np.array(model.idx_vs, dtype=np.int64)
        self._joint_dofs = np.array(model.nvs, dtype=np.int64)
        self._frame_cache: dict[str, _FrameCache] = {}
        self._frame_readers: dict[tuple[int, ...], _FrameReader] = {}
        self._frames, self._frames_stamp = (np.empty((0, 4, 4)),), -1
        self._batch_reader: _FrameReader | None = None
        # views of data's memory that do not keep it alive: data is held with them
        self._joint_views, self._views_of = joint_views(self.data), self.data
        self._stamp = 0  # number of successful updates: frame values of older stamps are stale
        for frame in list(self.frames.values()) + [s.frame for s in self.surfaces.values()]:
            self._require_frame(frame)
        self.q_ref = self._checked(q_ref, "q_ref", self.nq)
        self.q_ref.flags.writeable = False
        self.update(self.q_ref, np.zeros(self.nv))

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, nq={self.nq}, nv={self.nv}, na={self.na})"

    # ------------------------------------------------------------------ frames
    def register_frame(self, name: str) -> None:
        """Mark frame ``name`` as in use: its quantities follow every update.

        Registering is idempotent; the quantities are those of the current state, the
        four computed at the frame's first read (see the module docstring). Raises
        ValueError (with close matches) for an unknown frame.
        """
        if name not in self._frame_cache:
            self._frame_cache[name] = _FrameCache(self._frame_id(name), len(self._frame_cache))

    @property
    def registered_frames(self) -> list[str]:
        """Names of the frames in use, in registration order."""
        return list(self._frame_cache)

    def placement(self, frame: str) -> pin.SE3:
        """World placement of ``frame``: a copy, which its caller may change (a target
        made by shifting it moves nothing of the robot's, nor what another task reads)."""
        return self._frame(frame).placement.copy()

    def jacobian(self, frame: str) -> np.ndarray:
        """(6, nv) LOCAL_WORLD_ALIGNED Jacobian of ``frame``, rows (linear, angular)."""
        return self._frame(frame).jacobian

    def velocity(self, frame: str) -> np.ndarray:
        """(6,) LOCAL_WORLD_ALIGNED spatial velocity (linear, angular) of ``frame``."""
        return self._frame(frame).velocity

    def drift(self, frame: str) -> np.ndarray:
        """(6,) classical acceleration of ``frame`` at q̈ = 0, LOCAL_WORLD_ALIGNED: J̇q̇.

        The linear part is the second time derivative of the frame origin (not the
        spatial acceleration), so that d²p/dt² = J_lin q̈ + drift[:3].
        """
        return self._frame(frame).drift

    def frame_motion(self, frame: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(homogeneous placement (4, 4), jacobian, velocity, drift) of ``frame``: the
        four quantities above in one call (what a motion task reads every cycle)."""
        cache = self._frame(frame)
        return cache.homogeneous, cache.jacobian, cache.velocity, cache.drift

    def frame_ids(self, frames) -> tuple[int, ...]:
        """The Pinocchio ids of ``frames`` (registering each): what :meth:`read_frames`
        takes."""
        for frame in frames:
            self.register_frame(frame)
        return tuple(self._frame_cache[frame].frame_id for frame in frames)

    def frame_slot(self, frame: str) -> int:
        """The row of ``frame`` (registering it) in the arrays of :meth:`frame_batch`."""
        self.register_frame(frame)
        return self._frame_cache[frame].slot

    def frame_batch(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(homogeneous (n, 4, 4), jacobian (n, 6, nv), velocity (n, 6), drift (n, 6)):
        the :meth:`frame_motion` of every registered frame at the last update, row
        :meth:`frame_slot` for each. Read in one call at the first access after an update
        (or after a new frame is registered); new arrays at every update."""
        batch = self._frames
        if self._frames_stamp != self._stamp or batch[0].shape[0] != len(self._frame_cache):
            n = len(self._frame_cache)
            if self._batch_reader is None or len(self._batch_reader.frame_ids) != n:
                ids = tuple(cache.frame_id for cache in self._frame_cache.values())
                self._batch_reader = _FrameReader(self.model, ids)
            batch = (np.empty((n, 4, 4)), np.empty((n, 6, self.nv)), np.empty((n, 6)),
                     np.empty((n, 6)))
            views = self._current_joint_views()
            if views is None:
                self._batch_reader.read_by_pinocchio(self.model, self.data, *batch)
            else:
                self._batch_reader.read(views, *batch)
            self._frames, self._frames_stamp = batch, self._stamp
        return batch

    def read_frames(self, frame_ids, homogeneous, jacobian, velocity, drift) -> None:
        """Write the :meth:`frame_motion` of frames ``frame_ids`` (:meth:`frame_ids`) at
        the last update into row k of homogeneous (n, 4, 4), jacobian (n, 6, nv),
        velocity (n, 6) and drift (n, 6), without the per-frame cache (what the compiled
        cycle reads every cycle): one numba call on views of the joints' quantities in
        ``data`` (:mod:`dynstack.robot._frame_kernels`), or Pinocchio's frame functions
        frame by frame when those views are not available (``_data_views.joint_views``)."""
        reader = self._frame_readers.get(frame_ids)
        if reader is None:
            reader = self._frame_readers[frame_ids] = _FrameReader(self.model, frame_ids)
        views = self._current_joint_views()
        if views is None:
            reader.read_by_pinocchio(self.model, self.data, homogeneous, jacobian, velocity,
                                     drift)
        else:
            reader.read(views, homogeneous, jacobian, velocity, drift)

    def _current_joint_views(self):
        """The joint views of ``self.data`` (``_data_views.joint_views``), remade when a new Data
        was assigned (the old views would dangle), or None when not available."""
        if self._views_of is not self.data:
            self._joint_views, self._views_of = joint_views(self.data), self.data
        return self._joint_views

    # ------------------------------------------------------------------ update
    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Evaluate the model at (q, v): one call per control cycle.

        The free-flyer quaternion q[3:7], and the unit coordinates of the other nq ≠ nv
        joints, are normalised when their norm is within ``QUATERNION_NORM_TOLERANCE`` of
        1 (``Robot.q`` is then the normalised copy; the caller's array is not modified).

        Raises ValueError when q or v have the wrong shape, contain NaN/inf, or when such
        a norm is farther from 1; the Robot's state and cache are then those of the
        previous update.
        """
        q, v = np.array(q, dtype=float), np.array(v, dtype=float)
        if (q.shape != (self.nq,) or v.shape != (self.nv,)
                or not normalize_state(q, v, self.has_free_flyer, QUATERNION_NORM_TOLERANCE)):
            self._raise_invalid_state(q, v)
        if self._unit_norm:
            self._normalize_joints(q)
        self.q, self.v = q, v
        model, data = self.model, self.data
        # Pinocchio's bindings return these as new arrays (not views of data)
        self.A = pin.crba(model, data, q, pin.Convention.WORLD)
        self.b = pin.nonLinearEffects(model, data, q, v)
        views = self._current_joint_views()
        if views is None:  # Pinocchio's frame functions and COM read data.a
            pin.forwardKinematics(model, data, q, v, self._zero_acceleration)
            self.com = pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
            self.com_drift = data.acom[0].copy()
            self.com_velocity = data.vcom[0].copy()
            self.J_com = pin.jacobianCenterOfMass(model, data, False)
        else:
            self.com, self.com_velocity, self.com_drift = np.empty(3), np.empty(3), np.empty(3)
            self.J_com = np.empty((3, self.nv))
            com_terms_from_joints(views[0], views[1], views[2], views[3], self._masses,
                                  self._levers, self._joint_parents, self._joint_first_dof,
                                  self._joint_dofs, self.com, self.com_velocity,
                                  self.com_drift, self.J_com)
        self._stamp += 1

    # ------------------------------------------------------------------ internals
    def _frame(self, frame: str) -> _FrameCache:
        """The quantities of ``frame`` at the last update (registering the frame)."""
        cache = self._frame_cache.get(frame)
        if cache is None:
            self.register_frame(frame)
            cache = self._frame_cache[frame]
        if cache.stamp != self._stamp:
            cache.refresh(self.frame_batch(), self._stamp)
        return cache

    def _frame_id(self, name: str) -> int:
        self._require_frame(name)
        return self.model.getFrameId(name)

    def _require_frame(self, name: str) -> None:
        if not isinstance(name, str) or not self.model.existFrame(name):
            known = [frame.name for frame in self.model.frames]
            close = difflib.get_close_matches(str(name), known, n=5, cutoff=0.5)
            hint = f"; close matches: {', '.join(close)}" if close else ""
            raise ValueError(f"unknown frame {name!r} for {self.name}{hint}")

    def _raise_invalid_state(self, q: np.ndarray, v: np.ndarray) -> None:
        """The ValueError of :meth:`update` for the state (q, v) that failed its checks."""
        self._checked(q, "q", self.nq)
        self._checked(v, "v", self.nv)
        norm = math.sqrt(q[3:7] @ q[3:7])
        raise ValueError(f"q[3:7] is the free-flyer quaternion, its norm is {norm!r}, "
                         f"expected 1 within {QUATERNION_NORM_TOLERANCE} for {self.name} "
                         "(QUATERNION_NORM_TOLERANCE: a norm within it is normalised)")

    def _checked(self, value, label: str, size: int) -> np.ndarray:
        array = np.array(value, dtype=float)
        if array.shape != (size,):
            raise ValueError(f"{label} has shape {array.shape}, expected ({size},) for {self.name}")
        if not all_finite(array):
            raise ValueError(f"{label} contains NaN or inf for {self.name}: {array}")
        return array

    def _normalize_joints(self, q: np.ndarray) -> None:
        """Divide the unit coordinates of the nq ≠ nv joints below the root by their norm,
        in place; ValueError naming the joint when a norm is off by more than the
        tolerance."""
        for joint, start, stop in self._unit_norm:
            norm = math.sqrt(q[start:stop] @ q[start:stop])
            if not abs(norm - 1.0) <= QUATERNION_NORM_TOLERANCE:
                raise ValueError(f"q[{start}:{stop}] holds the unit coordinates of joint "
                                 f"{joint!r}, its norm is {norm!r}, expected 1 within "
                                 f"{QUATERNION_NORM_TOLERANCE} for {self.name}")
            q[start:stop] /= norm


def all_finite(x: np.ndarray) -> bool:
    """True when every entry of the vector x is finite. One dot product screens the common
    case (NaN/inf always make it non-finite; only an overflow needs the entrywise test):
    in a control cycle it costs a fraction of ``np.isfinite(x).all()``."""
    return math.isfinite(x @ x) or bool(np.isfinite(x).all())


def _parent_dofs(model: pin.Model) -> np.ndarray:
    """:attr:`Robot.parent_dof` of ``model`` (read-only)."""
    parent = np.full(model.nv, -1, dtype=np.int64)
    for joint in range(1, model.njoints):
        first, count = model.idx_vs[joint], model.nvs[joint]
        above = model.parents[joint]
        if above > 0:
            parent[first] = model.idx_vs[above] + model.nvs[above] - 1
        parent[first + 1 : first + count] = np.arange(first, first + count - 1)
    if not (parent < np.arange(model.nv)).all():  # Pinocchio orders parents first
        raise ValueError("a joint's velocity index precedes its parent's")
    parent.flags.writeable = False
    return parent


def _unspecified_as_infinite(limits: np.ndarray) -> np.ndarray:
    """URDF velocity/effort limits with 0 meaning "not given" (Pinocchio's default)."""
    limits = np.array(limits, dtype=float)
    limits[limits == 0.0] = np.inf
    return limits
