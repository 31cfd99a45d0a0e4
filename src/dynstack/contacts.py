"""Rigid contacts of robot bodies through sets of 3D point forces.

(A surface contact whose force variable is one 6D wrench instead:
:class:`dynstack.surface_contact.SurfaceContact`, a subclass; what the contact set and
the formulations read of a contact is the same for both: ``n_forces``, ``X``,
``force_inequality``, ``normal_force_row``.)

Sign convention (``docs/interfaces.md``): f_i is the force the environment applies ON
the robot at contact point i, in world axes, so the dynamics read

    A q̈ + b = Sᵀ τ + Σ_i J_iᵀ f_i,        unilaterality  n · f_i ≥ f_min.

The paper (eq. (9)) writes Jᵀ f on the left-hand side; we flip the sign of f so that a
robot standing on the ground has n · f_i > 0.

A contact keeps its body fixed (6D rigid contact, eq. (10)): J6 q̈ + J̇6 q̇ = 0, with
J6 the LOCAL_WORLD_ALIGNED Jacobian of the contact frame; a PD corrector on the
placement drift can be added. The point forces act through the map X of Sec. III-E:
J_points = X J6 with, for point i at world offset r_i from the frame origin, the rows
[I₃, −[r_i]×] (velocity of the point = v + ω × r_i).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from dynstack.tasks._kernels import contact_rhs, se3_error

#: Friction-pyramid rows use the pyramid inscribed in the cone: |t_j · f| <= μ/√2 n · f
#: for two orthogonal tangents, which implies ‖f_t‖ <= μ n · f.
INNER_PYRAMID_FACTOR = 1.0 / np.sqrt(2.0)

UNLOADED_FORCE_FRACTION = 1e-9
"""A contact whose total normal force Σ n·f_i is at most this fraction of the robot's
weight carries no load: its CoP is NaN, and so is the ZMP when F_z is that small. Below
it a CoP is a ratio of rounding errors (a foot the solver unloads keeps forces of about
1e-12 N, and their CoP can land anywhere)."""


POINTS = 0
"""``Contact.kernel_kind`` of a contact with a point force at each of its points."""

WRENCH = 1
"""``Contact.kernel_kind`` of a contact with one wrench (force, moment) at one point."""

CONTACT_MODELS = ("points", "wrench")
"""The force models of a surface contact (:meth:`Contact.from_surface`)."""


def unloaded_force(robot) -> float:
    """The normal force [N] at or below which a contact counts as unloaded
    (``UNLOADED_FORCE_FRACTION`` of the robot's weight)."""
    return UNLOADED_FORCE_FRACTION * robot.mass * math.hypot(*robot.gravity)


def _skew(r: np.ndarray) -> np.ndarray:
    """[r]× such that [r]× y = r × y."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


def _nonnegative(argname: str, value) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be a number, got {value!r}") from None
    if not np.isfinite(number) or number < 0:
        raise ValueError(f"{argname} must be a non-negative finite number, got {value!r}")
    return number


def placement_error(reference: pin.SE3, placement: pin.SE3) -> np.ndarray:
    """e = (p_ref − p, log3(R_ref Rᵀ)) in world axes (linear, angular): reference minus
    current, by the kernel of the contact correctors
    (:func:`dynstack.tasks._kernels.se3_error`)."""
    error = np.empty(6)
    se3_error(reference.homogeneous, placement.homogeneous, error)
    return error


class Contact:
    """A rigid contact of the body carrying ``frame`` through k point forces.

    Args:
        name: the contact's name (key of the active-contact dict and of ``TaskRows.E_f``).
        frame: the frame of the body in contact (the centre of the 6D contact).
        points: (k, 3) contact points in that frame's coordinates, k >= 1.
        mu: friction coefficient (> 0), used by the friction pyramid.
        normal: contact normal in the WORLD frame, pointing from the environment into the
            robot (normalised here); (0, 0, 1) for flat ground.
        f_min: lower bound of each normal force, n · f_i >= f_min (>= 0).
        kp, kd: gains of the placement-drift corrector in :meth:`motion_rows` (>= 0).
        friction: add the linearised friction pyramid to :meth:`force_inequality` (the
            default). ``False`` keeps the paper's unilateral rows alone (eq. 19): with
            several points or contacts the tangential internal forces are then free, and
            a strict hierarchy may trade huge ones for a lower level (the waist run in
            MuJoCo fell that way with frictionless soles, docs/mujoco.md).
        reference: the placement (pin.SE3) the kp-corrector holds; default: the frame's
            placement when :meth:`set_reference` is called (by :meth:`from_surface`, or
            at the first :meth:`motion_rows`).

    Attributes (besides the arguments): ``normal`` (unit, world), ``tangents`` (2, 3)
    the two unit tangents of the friction pyramid, ``reference`` the held placement.
    ``mu``, ``normal``, ``f_min`` and ``friction`` are validated when set and the force
    rows follow them; ``kp``, ``kd`` and ``reference`` are read at every call.

    The frame name is checked against the robot when the contact first meets it
    (:meth:`set_reference`, :meth:`from_surface`, or the first accessor), through
    ``robot.register_frame``, which lists close matches of an unknown name.
    """

    def __init__(
        self,
        name: str,
        frame: str,
        points,
        mu: float = 0.7,
        normal=(0.0, 0.0, 1.0),
        f_min: float = 0.0,
        kp: float = 0.0,
        kd: float = 0.0,
        friction: bool = True,
        reference: pin.SE3 | None = None,
    ):
        self.name = str(name)
        if not isinstance(frame, str) or not frame:
            raise ValueError(f"frame must be a frame name, got {frame!r}")
        self.frame = frame
        self._parameters = None
        self.points = points
        self.mu = mu
        self.normal = normal
        self.f_min = f_min
        self.kp = kp
        self.kd = kd
        self.friction = friction
        self.reference = reference
        self._registered_on = None

    @property
    def points(self) -> np.ndarray:
        """(k, 3) contact points in the frame (read-only; changed by assignment)."""
        return self._points

    @points.setter
    def points(self, value) -> None:
        points = np.array(value, dtype=float)
        if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] < 1:
            raise ValueError(f"points has shape {points.shape}, expected (k, 3) with k >= 1")
        if not np.isfinite(points).all():
            raise ValueError("points contains NaN or inf")
        points.flags.writeable = False
        self._points = points
        self._force_rows = self._force_lower = self._parameters = None

    @property
    def kp(self) -> float:
        return self._kp

    @kp.setter
    def kp(self, value) -> None:
        self._kp, self._parameters = _nonnegative("kp", value), None

    @property
    def kd(self) -> float:
        return self._kd

    @kd.setter
    def kd(self, value) -> None:
        self._kd, self._parameters = _nonnegative("kd", value), None

    @property
    def reference(self) -> pin.SE3 | None:
        """The placement the kp-corrector holds (None until set)."""
        return self._reference

    @reference.setter
    def reference(self, value) -> None:
        if value is not None and not isinstance(value, pin.SE3):
            raise ValueError(f"reference must be a pin.SE3, got {type(value).__name__}")
        if value is not None and not np.isfinite(value.homogeneous).all():
            raise ValueError(f"reference contains NaN or inf: {value}")
        self._reference = None if value is None else value.copy()
        self._parameters = None

    def corrector_parameters(self) -> np.ndarray:
        """(kp, kd, the reference's homogeneous matrix (16, row-major; I when there is
        none), the points of :attr:`kernel_points` (row-major)): what the contact kernel
        reads (:func:`dynstack.formulations._contact_kernels.write_contact_motion`)."""
        if self._parameters is None:
            reference = np.eye(4) if self._reference is None else self._reference.homogeneous
            self._parameters = np.concatenate(((self._kp, self._kd), reference.ravel(),
                                               self.kernel_points.ravel()))
        return self._parameters

    kernel_kind = POINTS
    """How the contact kernel writes this contact's rows of X and J
    (:mod:`dynstack.formulations._contact_kernels`): a point force per point of
    :attr:`kernel_points`."""

    @property
    def kernel_points(self) -> np.ndarray:
        """(k, 3) the points, in the frame, at which the kernel writes point rows."""
        return self._points

    @classmethod
    def from_surface(cls, robot, surface_name: str, name: str | None = None,
                     model: str = "points", **kwargs) -> Contact:
        """A contact on one of ``robot.surfaces`` (its frame, points and normal).

        The surface normal (given in the frame) is rotated to the world at the current
        placement, unless ``normal`` is passed. The reference placement is set from the
        robot's current state (:meth:`set_reference`) unless ``reference`` is passed.

        Args:
            robot: the Robot (after ``update``).
            surface_name: key of ``robot.surfaces``, e.g. ``"left_sole"``.
            name: the contact's name, default the surface name.
            model: ``"points"`` (a point force at each corner, this class) or
                ``"wrench"`` (one 6D wrench in the contact wrench cone of the surface's
                rectangle: :class:`dynstack.surface_contact.SurfaceContact`).
            **kwargs: the other :class:`Contact` arguments.
        """
        if model not in CONTACT_MODELS:
            raise ValueError(f"model must be one of {CONTACT_MODELS}, got {model!r}")
        surfaces = robot.surfaces
        if surface_name not in surfaces:
            raise ValueError(
                f"surface_name {surface_name!r} is not a surface of {robot.name}; "
                f"known: {sorted(surfaces)}"
            )
        surface = surfaces[surface_name]
        robot.register_frame(surface.frame)
        if model == "wrench":
            from dynstack.surface_contact import SurfaceContact

            return SurfaceContact.from_surface(robot, surface_name, name=name, **kwargs)
        if "normal" not in kwargs:
            rotation = robot.placement(surface.frame).rotation
            kwargs["normal"] = rotation @ np.asarray(surface.normal_in_frame, dtype=float)
        contact = cls(
            surface_name if name is None else name, surface.frame, surface.points, **kwargs
        )
        if contact.reference is None:
            contact.set_reference(robot)
        else:
            contact._register(robot)
        return contact

    # -- sizes ---------------------------------------------------------------------------

    @property
    def n_points(self) -> int:
        return self.points.shape[0]

    @property
    def n_forces(self) -> int:
        """Size of this contact's block of f: 3 k."""
        return 3 * self.points.shape[0]

    @property
    def force_shape(self) -> tuple[int, ...]:
        """The shape of this contact's block of f in ``Command.forces``: (k, 3)."""
        return (self.points.shape[0], 3)

    def normal_force_row(self) -> np.ndarray:
        """(n_forces,) the row r with r · f_c = the total normal force Σ n · f_i."""
        return np.tile(self.normal, self.n_points)

    def normal_force(self, f) -> float:
        """The total normal force Σ n · f_i of this contact's block ``f``."""
        return float(np.asarray(f, dtype=float).ravel() @ self.normal_force_row())

    def uniform_load(self, force) -> np.ndarray:
        """(n_forces,) the block of f in which every point carries the 3D ``force``."""
        return np.tile(np.asarray(force, dtype=float), self.n_points)

    # -- force-row parameters (setting one rebuilds the force rows) -------------------------

    @property
    def mu(self) -> float:
        return self._mu

    @mu.setter
    def mu(self, value) -> None:
        try:
            mu = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"mu must be a positive number, got {value!r}") from None
        if not np.isfinite(mu) or mu <= 0:
            raise ValueError(f"mu must be a positive finite number, got {value!r}")
        self._mu = mu
        self._force_rows = None

    @property
    def normal(self) -> np.ndarray:
        """Unit contact normal, world frame (read-only array; assign to change it)."""
        return self._normal

    @normal.setter
    def normal(self, value) -> None:
        normal = np.array(value, dtype=float)
        if normal.shape != (3,) or not np.isfinite(normal).all():
            raise ValueError(f"normal must be a finite 3-vector, got {value!r}")
        norm = np.linalg.norm(normal)
        if norm < 1e-12:
            raise ValueError("normal must be non-zero")
        normal /= norm
        normal.flags.writeable = False
        self._normal = normal
        self._force_rows = None

    @property
    def f_min(self) -> float:
        return self._f_min

    @f_min.setter
    def f_min(self, value) -> None:
        self._f_min = _nonnegative("f_min", value)
        self._force_rows = None

    @property
    def friction(self) -> bool:
        return self._friction

    @friction.setter
    def friction(self, value) -> None:
        self._friction = bool(value)
        self._force_rows = None

    @property
    def tangents(self) -> np.ndarray:
        """(2, 3) orthonormal tangents of the friction pyramid, orthogonal to the normal."""
        if self._force_rows is None:
            self._build_force_inequality()
        return self._tangents

    # -- robot-dependent quantities --------------------------------------------------------

    def _register(self, robot) -> None:
        if self._registered_on is not robot:
            robot.register_frame(self.frame)
            self._registered_on = robot

    def set_reference(self, robot, placement: pin.SE3 | None = None) -> None:
        """Store the placement the corrector holds: ``placement`` or the current one.

        Call it when the contact is made (the controller does when a contact is added).
        """
        self._register(robot)
        if placement is None:
            placement = robot.placement(self.frame)
        elif not isinstance(placement, pin.SE3):
            raise ValueError(f"placement must be a pin.SE3, got {type(placement).__name__}")
        self.reference = placement.copy()

    def offsets(self, robot) -> np.ndarray:
        """(k, 3) world offsets r_i = R p_i from the frame origin to the points."""
        self._register(robot)
        return self.points @ robot.placement(self.frame).rotation.T

    def point_positions(self, robot) -> np.ndarray:
        """(k, 3) world positions of the contact points."""
        self._register(robot)
        homogeneous = robot.frame_motion(self.frame)[0]
        return homogeneous[:3, 3] + self.points @ homogeneous[:3, :3].T

    def X(self, robot) -> np.ndarray:
        """(3k, 6) map of Sec. III-E: J_points = X J6; point i rows [I₃, −[r_i]×].

        Its transpose sums point forces into the wrench at the frame origin:
        Xᵀ f = (Σ f_i, Σ r_i × f_i).
        """
        offsets = self.offsets(robot)
        k = offsets.shape[0]
        X = np.zeros((k, 3, 6))
        X[:, 0, 0] = X[:, 1, 1] = X[:, 2, 2] = 1.0
        # −[r]× = [[0, r_z, −r_y], [−r_z, 0, r_x], [r_y, −r_x, 0]]
        X[:, 0, 4], X[:, 0, 5] = offsets[:, 2], -offsets[:, 1]
        X[:, 1, 3], X[:, 1, 5] = -offsets[:, 2], offsets[:, 0]
        X[:, 2, 3], X[:, 2, 4] = offsets[:, 1], -offsets[:, 0]
        return X.reshape(3 * k, 6)

    def jacobian(self, robot) -> np.ndarray:
        """(3k, nv) Jacobian of the stacked point positions, X J6 (world axes)."""
        return self.X(robot) @ robot.jacobian(self.frame)

    def error(self, robot) -> np.ndarray:
        """Placement error relative to the reference, (p_ref − p, log3(R_ref Rᵀ)), world axes."""
        self._register(robot)
        if self.reference is None:
            self.set_reference(robot)
        return placement_error(self.reference, robot.placement(self.frame))

    def motion_rows(self, robot) -> tuple[np.ndarray, np.ndarray]:
        """The contact motion constraint J6 q̈ = rhs (eq. (10) with a corrector).

        rhs = −J̇6 q̇ − kd v6 + kp e, with v6 the frame's LWA velocity and e the
        placement error of :meth:`error`. With kp = kd = 0 this is eq. (10).

        Returns:
            (J6 (6, nv), rhs (6,)).
        """
        self._register(robot)
        if self.reference is None and self.kp:
            self.set_reference(robot)
        homogeneous, jacobian, velocity, drift = robot.frame_motion(self.frame)
        rhs = np.empty(6)
        contact_rhs(self.corrector_parameters(), homogeneous, velocity, drift, rhs)
        return jacobian, rhs

    def _build_force_inequality(self) -> None:
        normal = self.normal
        k = self.n_points
        rows_per_point = 5 if self.friction else 1
        C = np.zeros((rows_per_point * k, 3 * k))
        lower = np.zeros(rows_per_point * k)
        helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        tangent_1 = np.cross(normal, helper)
        tangent_1 /= np.linalg.norm(tangent_1)
        tangent_2 = np.cross(normal, tangent_1)
        self._tangents = np.array([tangent_1, tangent_2])
        if self.friction:
            mu_pyramid = self.mu * INNER_PYRAMID_FACTOR
            point_rows = np.array(
                [
                    normal,
                    mu_pyramid * normal - tangent_1,
                    mu_pyramid * normal + tangent_1,
                    mu_pyramid * normal - tangent_2,
                    mu_pyramid * normal + tangent_2,
                ]
            )
        else:
            point_rows = normal[None, :]
        for i in range(k):
            C[rows_per_point * i : rows_per_point * (i + 1), 3 * i : 3 * i + 3] = point_rows
            lower[rows_per_point * i] = self.f_min
        C.flags.writeable = False
        lower.flags.writeable = False
        self._force_rows, self._force_lower = C, lower

    def force_inequality(self, robot=None) -> tuple[np.ndarray, np.ndarray]:
        """Rows C f >= lower on this contact's point forces (eq. (19)).

        Per point i: n · f_i >= f_min, and with ``friction`` four more rows
        μ' n · f_i ∓ t_j · f_i >= 0 (j = 1, 2), μ' = μ/√2 (inner pyramid).
        The world normal is constant, so C does not depend on the robot state.

        Returns:
            (C (m, 3k), lower (m,)), read-only, m = k (5k with friction).
        """
        if self._force_rows is None:
            self._build_force_inequality()
        return self._force_rows, self._force_lower

    def wrench(self, robot, f) -> np.ndarray:
        """(Σ f_i, Σ r_i × f_i): the wrench of the point forces at the frame origin, world axes."""
        forces = self._forces(f)
        offsets = self.offsets(robot)
        return np.concatenate((forces.sum(axis=0), np.cross(offsets, forces).sum(axis=0)))

    def cop(self, robot, f) -> np.ndarray:
        """Centre of pressure: Σ (n·f_i) x_i / Σ (n·f_i) with x_i the world point positions.

        For points on a plane orthogonal to n this is the point of that plane about which
        the moment of the contact wrench is along n. NaN when the contact is unloaded,
        Σ n·f_i <= :func:`unloaded_force`.
        """
        forces = self._forces(f)
        pressures = forces @ self.normal
        total = pressures.sum()
        if total <= unloaded_force(robot):
            return np.full(3, np.nan)
        return pressures @ self.point_positions(robot) / total

    def _forces(self, f) -> np.ndarray:
        forces = np.asarray(f, dtype=float)
        if forces.size != self.n_forces:
            raise ValueError(
                f"f has shape {forces.shape}, expected ({self.n_forces},) or ({self.n_points}, 3) "
                f"for contact {self.name!r}"
            )
        return forces.reshape(self.n_points, 3)

    def __repr__(self) -> str:
        return f"Contact({self.name!r}, frame={self.frame!r}, {self.n_points} points, mu={self.mu})"


def _stacked_forces(contacts: Sequence[Contact], forces) -> list[np.ndarray]:
    if isinstance(forces, Mapping):
        missing = [c.name for c in contacts if c.name not in forces]
        if missing:
            raise ValueError(f"forces has no entry for contact(s) {missing}")
        return [np.asarray(forces[c.name], dtype=float) for c in contacts]
    forces = np.asarray(forces, dtype=float).ravel()
    expected = sum(c.n_forces for c in contacts)
    if forces.shape[0] != expected:
        raise ValueError(
            f"forces has {forces.shape[0]} entries, expected {expected} (the contacts' n_forces)"
        )
    split = np.cumsum([c.n_forces for c in contacts])[:-1]
    return np.split(forces, split)


def zmp(robot, contacts, forces, ground_height: float = 0.0) -> np.ndarray:
    """Global zero-moment point on the horizontal plane z = ground_height.

    With F = Σ f_i and M = Σ x_i × f_i the total contact force and moment at the world
    origin, the ZMP p = (p_x, p_y, h) is the point of the plane where the moment
    M − p × F has no horizontal component::

        p_x = (h F_x − M_y) / F_z,    p_y = (h F_y + M_x) / F_z

    Args:
        robot: the Robot (after ``update``).
        contacts: the contacts, a dict name -> Contact or a sequence of Contacts.
        forces: dict name -> the contact's block of f ((3k,) point forces, or a surface
            contact's (6,) wrench), or all of them stacked in contact order.
        ground_height: h, the height of the ground plane.

    Returns:
        (3,) world ZMP; NaN when F_z <= :func:`unloaded_force` (no vertical support).
    """
    contact_list = list(contacts.values()) if isinstance(contacts, Mapping) else list(contacts)
    if not contact_list:
        raise ValueError("contacts is empty")
    total_force = np.zeros(3)
    total_moment = np.zeros(3)
    for contact, f in zip(contact_list, _stacked_forces(contact_list, forces)):
        wrench = contact.wrench(robot, f)
        origin = robot.placement(contact.frame).translation
        total_force += wrench[:3]
        total_moment += wrench[3:] + np.cross(origin, wrench[:3])
    if total_force[2] <= unloaded_force(robot):
        return np.full(3, np.nan)
    h = float(ground_height)
    return np.array(
        [
            (h * total_force[0] - total_moment[1]) / total_force[2],
            (h * total_force[1] + total_moment[0]) / total_force[2],
            h,
        ]
    )
