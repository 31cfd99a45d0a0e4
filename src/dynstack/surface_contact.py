"""A rectangular surface contact whose force variable is one 6D wrench.

The block of f of a :class:`SurfaceContact` is the wrench w = (F, M) the environment
applies on the robot, at the centre c of the surface's rectangle, in world axes
(6 entries instead of 3 per corner). The dynamics read A q̈ + b = Sᵀ τ + J_wᵀ w with
J_w = X J6 and X = [[I₃, −[r_c]×], [0, I₃]], r_c the world offset from the frame
origin to c (velocity of c = v + ω × r_c), so Xᵀ w = (F, M + r_c × F) is the wrench at
the frame origin. The motion constraint is the frame's six rows J6 q̈ + J̇6 q̇ = a_ref,
as for a point contact.

Its force inequality C w ≥ c_lower is the contact wrench cone (CWC) of the rectangle:
the wrenches that four corner forces, each in its friction pyramid, can make, the
Minkowski sum of the four corner pyramids (Caron, Pham, Nakamura, RSS 2015). In the
surface frame (axes t_x, t_y along the edges, n the normal; half-lengths X along t_x,
Y along t_y) with the pyramid |f_x|, |f_y| ≤ μ' f_z of each corner, write
(F_x, F_y, F_z, τ_x, τ_y, τ_z) for the wrench at c. Corner i at (a_i, b_i) = (±X, ±Y)
gives τ_x = Σ b_i f_zi, τ_y = −Σ a_i f_zi, τ_z = Σ (a_i f_yi − b_i f_xi). Then:

* friction: |F_x| ≤ μ' F_z, |F_y| ≤ μ' F_z (sums of the corners' bounds);
* centre of pressure in the rectangle: |τ_x| ≤ Y F_z, |τ_y| ≤ X F_z (the normal
  forces are non-negative weights of the corners);
* yaw torque, τ_min ≤ τ_z ≤ τ_max. The corners with b_i = +Y carry Λ₊ = (F_z + τ_x/Y)/2
  of the normal force and those with b_i = −Y carry Λ₋ = (F_z − τ_x/Y)/2; the largest
  −Σ b_i f_xi with Σ f_xi = F_x, |f_xi| ≤ μ' f_zi puts the tangential force at its
  bound on one side: Y min(F_x + 2μ'Λ₊, 2μ'Λ₋ − F_x) = μ'Y F_z − |Y F_x + μ'τ_x|, and
  the same for the a_i-split and F_y. Hence
  τ_max = μ'(X + Y) F_z − |Y F_x + μ'τ_x| − |X F_y + μ'τ_y| and, by symmetry,
  τ_min = −μ'(X + Y) F_z + |Y F_x − μ'τ_x| + |X F_y − μ'τ_y|: eight rows, one per choice
  of the signs of the absolute values.

These sixteen rows and n · F ≥ f_min are written in world axes with the surface frame of
the reference placement (the placement the contact holds), so they are constant while the
contact is held, as the point contacts' rows are. μ' = μ/√2, the pyramid inscribed in the
cone, as the corners of :class:`dynstack.contacts.Contact` have: with ``friction`` the
cone of this contact is exactly the set of wrenches the four-point contact can exert
(``friction=False``: the four CoP rows and n · F ≥ f_min alone, what the four points'
unilateral rows allow when their tangential forces are free).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.contacts import INNER_PYRAMID_FACTOR, WRENCH, Contact, _skew, unloaded_force

RECTANGLE_TOLERANCE = 1e-6
"""Relative tolerance (to the rectangle's diagonal) of the checks that the four points are
the corners of a rectangle on a plane orthogonal to the normal."""


def contact_wrench_cone(half_length: float, half_width: float, mu: float,
                        friction: bool = True) -> np.ndarray:
    """Rows C with C w ≥ 0 of the CWC in the surface frame (module docstring).

    Args:
        half_length: X, the half-length along the surface's first axis t_x.
        half_width: Y, the half-length along t_y.
        mu: μ, the friction coefficient of each corner's pyramid |f_x|, |f_y| ≤ μ f_z.
        friction: False keeps the four centre-of-pressure rows alone.

    Returns:
        (16, 6) rows on (F_x, F_y, F_z, τ_x, τ_y, τ_z) (4 without friction): the friction
        rows, the CoP rows, then the eight yaw-torque rows.
    """
    X, Y = float(half_length), float(half_width)
    cop = [[0, 0, Y, -1, 0, 0], [0, 0, Y, 1, 0, 0], [0, 0, X, 0, -1, 0], [0, 0, X, 0, 1, 0]]
    if not friction:
        return np.array(cop, dtype=float)
    rows = [[-1, 0, mu, 0, 0, 0], [1, 0, mu, 0, 0, 0], [0, -1, mu, 0, 0, 0],
            [0, 1, mu, 0, 0, 0], *cop]
    reach = mu * (X + Y)
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            # τ_z − τ_min ≥ 0 and τ_max − τ_z ≥ 0 for this choice of signs
            rows.append([-s1 * Y, -s2 * X, reach, s1 * mu, s2 * mu, 1.0])
            rows.append([-s1 * Y, -s2 * X, reach, -s1 * mu, -s2 * mu, -1.0])
    return np.array(rows, dtype=float)


def rectangle_frame(points: np.ndarray, normal: np.ndarray):
    """(centre (3,), axes (3, 3) with columns t_x, t_y, n, half-lengths (X, Y)) of the
    rectangle whose corners, in order around it, are ``points`` (4, 3) on a plane
    orthogonal to the unit ``normal`` (all in one frame). t_x is the edge direction
    closest to that frame's x axis (pointing along it), t_y = n × t_x.

    Raises ValueError when the points are not such a rectangle.
    """
    if points.shape != (4, 3):
        raise ValueError(f"a surface contact needs the 4 corners of a rectangle, got points "
                         f"of shape {points.shape}")
    centre = points.mean(axis=0)
    edge_1, edge_2 = points[1] - points[0], points[3] - points[0]
    size = float(np.linalg.norm(edge_1 + edge_2))
    tolerance = RECTANGLE_TOLERANCE * max(size, 1e-12)
    checks = {
        "the corners are not on a plane orthogonal to the normal":
            np.abs((points - centre) @ normal).max(),
        "the corners are not in order around a parallelogram":
            np.linalg.norm(points[0] + edge_1 + edge_2 - points[2]),
        "the edges are not orthogonal": abs(edge_1 @ edge_2) / max(size, 1e-12),
    }
    for message, value in checks.items():
        if not value <= tolerance:
            raise ValueError(f"points {points.tolist()} are not a rectangle's corners: "
                             f"{message} (off by {value:.3g})")
    lengths = np.array([np.linalg.norm(edge_1), np.linalg.norm(edge_2)])
    if lengths.min() <= tolerance:
        raise ValueError(f"points {points.tolist()} make a degenerate rectangle "
                         f"(edges {lengths.tolist()})")
    edges = (edge_1 / lengths[0], edge_2 / lengths[1])
    first = 0 if abs(edges[0][0]) >= abs(edges[1][0]) else 1
    t_x = edges[first] if edges[first][0] >= 0 else -edges[first]
    t_y = np.cross(normal, t_x)
    return centre, np.column_stack((t_x, t_y, normal)), (lengths[first] / 2, lengths[1 - first] / 2)


class SurfaceContact(Contact):
    """A rigid rectangular contact of the body carrying ``frame``, with one 6D wrench.

    Args:
        name: the contact's name.
        frame: the frame of the body in contact.
        points: (4, 3) the rectangle's corners in that frame, in order around it.
        mu: friction coefficient (> 0); the CWC is that of corner pyramids μ/√2.
        normal_in_frame: the surface's unit normal in the frame (into the robot).
        f_min: lower bound of the total normal force n · F (>= 0).
        kp, kd, reference: the placement-drift corrector, as for :class:`Contact`.
        friction: the CWC (the default); False: n · F ≥ f_min and the CoP rows alone.

    ``normal`` and ``tangents`` (world) are the surface frame's axes at the reference
    placement; the force rows follow the reference (set when the contact is made: by
    :meth:`from_surface`, ``Controller.add_contact``, :meth:`set_reference`).
    ``n_points`` counts the corners (the support polygon); ``n_forces`` is 6.
    """

    kernel_kind = WRENCH
    """The contact kernel writes the point rows of the centre, then the rows [0, I₃]."""

    def __init__(self, name: str, frame: str, points, mu: float = 0.7,
                 normal_in_frame=(0.0, 0.0, 1.0), f_min: float = 0.0, kp: float = 0.0,
                 kd: float = 0.0, friction: bool = True, reference: pin.SE3 | None = None):
        normal = np.array(normal_in_frame, dtype=float)
        if normal.shape != (3,) or not np.isfinite(normal).all() or np.linalg.norm(normal) < 1e-12:
            raise ValueError(f"normal_in_frame must be a finite non-zero 3-vector, got "
                             f"{normal_in_frame!r}")
        if not isinstance(frame, str) or not frame:
            raise ValueError(f"frame must be a frame name, got {frame!r}")
        self.name, self.frame = str(name), frame
        self._normal_in_frame = normal / np.linalg.norm(normal)
        self._parameters = self._force_rows = self._registered_on = None
        self.points = points
        self.mu, self.f_min, self.kp, self.kd = mu, f_min, kp, kd
        self.friction = friction
        self.reference = reference

    # -- geometry ---------------------------------------------------------------------

    @property
    def points(self) -> np.ndarray:
        """(4, 3) corners of the rectangle in the frame (read-only; set by assignment)."""
        return self._points

    @points.setter
    def points(self, value) -> None:
        Contact.points.fset(self, value)
        centre, axes, half_lengths = rectangle_frame(self._points, self._normal_in_frame)
        self._centre, self._axes_in_frame, self._half_lengths = centre, axes, half_lengths

    @property
    def half_lengths(self) -> tuple[float, float]:
        """(X, Y): the rectangle's half-lengths along t_x and t_y."""
        return self._half_lengths

    @property
    def centre_in_frame(self) -> np.ndarray:
        """(3,) the rectangle's centre c in the frame: the wrench's point."""
        return self._centre

    @property
    def kernel_points(self) -> np.ndarray:
        return self._centre[None, :]

    @property
    def normal(self) -> np.ndarray:
        """Unit normal of the surface in the world, at the reference placement."""
        return self.surface_axes()[:, 2]

    @property
    def tangents(self) -> np.ndarray:
        """(2, 3) t_x, t_y in the world, at the reference placement."""
        return self.surface_axes()[:, :2].T

    @property
    def reference(self) -> pin.SE3 | None:
        return self._reference

    @reference.setter
    def reference(self, value) -> None:
        Contact.reference.fset(self, value)
        self._force_rows = None

    def surface_axes(self) -> np.ndarray:
        """(3, 3) world axes (columns t_x, t_y, n) of the surface at the reference."""
        if self._reference is None:
            raise ValueError(f"contact {self.name!r} has no reference placement yet "
                             "(set_reference, or add it to a Controller and step)")
        return self._reference.rotation @ self._axes_in_frame

    # -- sizes and the force block ----------------------------------------------------

    @property
    def n_forces(self) -> int:
        """Size of this contact's block of f: the wrench (F, M), 6."""
        return 6

    @property
    def force_shape(self) -> tuple[int, ...]:
        return (6,)

    def normal_force_row(self) -> np.ndarray:
        return np.concatenate((self.normal, np.zeros(3)))

    def uniform_load(self, force) -> np.ndarray:
        """The wrench at c of the four corners each carrying ``force``: (4 force, 0)."""
        return np.concatenate((self.n_points * np.asarray(force, dtype=float), np.zeros(3)))

    # -- robot-dependent quantities ---------------------------------------------------

    def centre(self, robot) -> np.ndarray:
        """(3,) world position of the rectangle's centre c."""
        self._register(robot)
        return robot.placement(self.frame).act(self._centre)

    def X(self, robot) -> np.ndarray:
        """(6, 6) [[I₃, −[r_c]×], [0, I₃]]: J_w = X J6, Xᵀ w the wrench at the frame origin."""
        self._register(robot)
        X = np.eye(6)
        X[:3, 3:] = -_skew(robot.placement(self.frame).rotation @ self._centre)
        return X

    def _build_force_inequality(self) -> None:
        axes = self.surface_axes()
        rows = contact_wrench_cone(*self._half_lengths, self.mu * INNER_PYRAMID_FACTOR,
                                   self.friction)
        unilateral = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]])
        local = np.vstack((unilateral, rows))
        C = np.hstack((local[:, :3] @ axes.T, local[:, 3:] @ axes.T))
        lower = np.zeros(C.shape[0])
        lower[0] = self.f_min
        C.flags.writeable = False
        lower.flags.writeable = False
        self._force_rows, self._force_lower = C, lower

    def force_inequality(self, robot=None) -> tuple[np.ndarray, np.ndarray]:
        """Rows C w ≥ lower of the CWC in world axes (module docstring): n · F ≥ f_min,
        then the rows of :func:`contact_wrench_cone` (17, or 5 without friction).

        ``robot``: sets the reference from its placement when the contact has none.
        """
        if self._force_rows is None:
            if self._reference is None and robot is not None:
                self.set_reference(robot)
            self._build_force_inequality()
        return self._force_rows, self._force_lower

    def wrench(self, robot, f) -> np.ndarray:
        """(F, M + r_c × F): the wrench w at the frame origin, world axes."""
        w = self._forces(f)
        return self.X(robot).T @ w

    def cop(self, robot, f) -> np.ndarray:
        """The point p = c + n × M / (n · F) of the surface's plane about which the moment
        of w is along n; NaN when n · F <= :func:`dynstack.contacts.unloaded_force`."""
        w = self._forces(f)
        normal = self.normal
        pressure = w[:3] @ normal
        if pressure <= unloaded_force(robot):
            return np.full(3, np.nan)
        return self.centre(robot) + np.cross(normal, w[3:]) / pressure

    def _forces(self, f) -> np.ndarray:
        w = np.asarray(f, dtype=float).ravel()
        if w.size != 6:
            raise ValueError(f"f has shape {np.shape(f)}, expected (6,) (the wrench (F, M)) "
                             f"for surface contact {self.name!r}")
        return w

    @classmethod
    def from_surface(cls, robot, surface_name: str, name: str | None = None,
                     **kwargs) -> SurfaceContact:
        """The wrench contact on one of ``robot.surfaces`` (its frame, corners, normal);
        the reference is the current placement unless ``reference`` is passed."""
        if "normal" in kwargs:
            raise ValueError("the wrench model takes the surface's normal_in_frame, not normal")
        surfaces = robot.surfaces
        if surface_name not in surfaces:
            raise ValueError(f"surface_name {surface_name!r} is not a surface of {robot.name}; "
                             f"known: {sorted(surfaces)}")
        surface = surfaces[surface_name]
        contact = cls(surface_name if name is None else name, surface.frame, surface.points,
                      normal_in_frame=surface.normal_in_frame, **kwargs)
        if contact.reference is None:
            contact.set_reference(robot)
        else:
            contact._register(robot)
        return contact

    def __repr__(self) -> str:
        X, Y = self._half_lengths
        return (f"SurfaceContact({self.name!r}, frame={self.frame!r}, "
                f"{2 * X:.3g} x {2 * Y:.3g} m, mu={self.mu})")
