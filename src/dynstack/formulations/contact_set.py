"""The active contacts of one control cycle, stacked.

With m contacts of k_j points each (K = Σ k_j points): the 6D contact Jacobians J6
(6m × nv, LOCAL_WORLD_ALIGNED), their motion right-hand sides (J6 q̈ = rhs), the
block-diagonal point map X (3K × 6m, paper III-E, J_points = X J6), the point
Jacobian J = X J6 and the unilateral/friction rows C f ≥ c_lower (eq. 19 / 40).

A contact in transition (being released or being made, see ``Controller``) also gets
an upper bound on its total normal force, −Σ_i n·f_i ≥ −F_max, one more row of C.

Sign convention: f is the force applied BY the environment ON the robot, so the
dynamics read A q̈ + b = Sᵀ τ + Jᵀ f (the paper's eq. 9 with the sign of f flipped).
"""

from __future__ import annotations

import numpy as np

from dynstack.contacts import unloaded_force
from dynstack.formulations._contact_kernels import force_diagnostics, write_contact_rows


class _Layout:
    """What a contact set keeps while its contacts and their force rows do not change:
    the force slices, point ranges, normals and the assembled C, c_lower."""

    __slots__ = ("sources", "bound_names", "force_slices", "point_starts", "normals", "C",
                 "c_lower", "bound_rows")

    def __init__(self, contacts, bound_names):
        # the objects themselves, not their ids: holding them keeps an id from being reused
        self.sources = []
        self.bound_names = bound_names
        n_forces = sum(c.n_forces for c in contacts)
        self.force_slices: dict[str, slice] = {}
        self.point_starts = np.zeros(len(contacts), dtype=int)
        self.normals = np.zeros((n_forces // 3, 3))
        blocks = []
        self.bound_rows: dict[str, int] = {}
        offset = 0
        n_rows = 0
        for j, contact in enumerate(contacts):
            block = slice(offset, offset + contact.n_forces)
            self.force_slices[contact.name] = block
            self.point_starts[j] = offset // 3
            self.normals[offset // 3 : (offset + contact.n_forces) // 3] = contact.normal
            C, lower = contact.force_inequality()
            self.sources.append((contact, C))
            blocks.append((block, C, lower))
            n_rows += C.shape[0]
            if contact.name in bound_names:
                total_normal = -np.tile(contact.normal, contact.n_points)[None, :]
                self.bound_rows[contact.name] = n_rows
                blocks.append((block, total_normal, np.zeros(1)))
                n_rows += 1
            offset += contact.n_forces
        self.C = np.zeros((n_rows, n_forces))
        self.c_lower = np.zeros(n_rows)
        row = 0
        for block, C, lower in blocks:
            self.C[row : row + C.shape[0], block] = C
            self.c_lower[row : row + C.shape[0]] = lower
            row += C.shape[0]
        self.C.flags.writeable = False

    def lower_bounds(self, bounds: dict[str, float]):
        """c_lower with the total-normal-force rows of the contacts in transition at
        −bounds[name] (a new array; c_lower itself when there is none)."""
        if not self.bound_rows:
            return self.c_lower
        c_lower = self.c_lower.copy()
        for name, row in self.bound_rows.items():
            c_lower[row] = -bounds[name]
        return c_lower

    def split(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """Per-contact point forces, each (k_j, 3), from the stacked vector f."""
        return {name: f[block].reshape(-1, 3) for name, block in self.force_slices.items()}

    def fits(self, contacts, bound_names) -> bool:
        """True for the same contacts, in the same order, with the same force rows (a
        contact rebuilds them when mu, the normal, f_min or friction change) and bounds."""
        if bound_names != self.bound_names or len(contacts) != len(self.sources):
            return False
        return all(c is source and c.force_inequality()[0] is rows
                   for c, (source, rows) in zip(contacts, self.sources))


class ContactSet:
    """Stacked quantities of the ordered active contacts, evaluated on ``robot``.

    ``previous``, the contact set of the last cycle, lets the new one reuse the parts
    that depend only on the contacts (force slices, C): the Controller passes it.
    """

    def __init__(self, robot, contacts, normal_force_bounds: dict[str, float] | None = None,
                 previous: "ContactSet | None" = None):
        self.contacts = list(contacts)
        self.unloaded = unloaded_force(robot)
        bounds = normal_force_bounds or {}
        bound_names = sorted(name for name in bounds if any(c.name == name for c in self.contacts))
        layout = previous._layout if previous is not None else None
        if layout is None or not layout.fits(self.contacts, bound_names):
            layout = _Layout(self.contacts, bound_names)
        self._layout = layout
        self.force_slices = layout.force_slices
        self.point_starts = layout.point_starts
        self.normals = layout.normals
        self.C = layout.C
        self.c_lower = layout.lower_bounds(bounds)
        nv = robot.nv
        self.n_contacts = len(self.contacts)
        self.n_forces = layout.normals.shape[0] * 3
        self.J6 = np.empty((6 * self.n_contacts, nv))
        self.rhs6 = np.empty(6 * self.n_contacts)
        self.X = np.zeros((self.n_forces, 6 * self.n_contacts))
        self.J = np.empty((self.n_forces, nv))
        self.positions = np.empty((self.n_forces // 3, 3))
        self.origins = np.empty((self.n_contacts, 3))
        for j, contact in enumerate(self.contacts):
            J6, rhs = contact.motion_rows(robot)
            placement = robot.placement(contact.frame)
            write_contact_rows(contact.points, placement.rotation, placement.translation, J6, rhs,
                               j, layout.point_starts[j], self.J6, self.rhs6, self.origins,
                               self.X, self.J, self.positions)

    def diagnostics(self, f: np.ndarray, ground_height: float = 0.0):
        """(wrenches (m, 6), cops (m, 3), zmp (3,)) of f: see the three methods below."""
        return force_diagnostics(np.ascontiguousarray(f, dtype=float), self.positions, self.normals,
                                 self.point_starts, self.origins, float(ground_height),
                                 self.unloaded)

    def wrenches(self, f: np.ndarray) -> np.ndarray:
        """(m, 6) wrench (Σ f_i, Σ r_i × f_i) of each contact at its frame origin: Xᵀ f."""
        return self.diagnostics(f)[0]

    def cops(self, f: np.ndarray) -> np.ndarray:
        """(m, 3) centre of pressure of each contact, Σ (n·f_i) x_i / Σ n·f_i (NaN when the
        contact is unloaded: :func:`dynstack.contacts.unloaded_force`)."""
        return self.diagnostics(f)[1]

    def zmp(self, f: np.ndarray, ground_height: float = 0.0) -> np.ndarray:
        """The global ZMP on z = h (as :func:`dynstack.contacts.zmp`), NaN when F_z is at
        most :func:`dynstack.contacts.unloaded_force`."""
        return self.diagnostics(f, ground_height)[2]

    def split(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """Per-contact point forces, each (k_j, 3), from the stacked vector f."""
        return self._layout.split(f)

