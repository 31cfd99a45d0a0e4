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


class _Layout:
    """What a contact set keeps while its contacts and their force rows do not change:
    the force slices, point ranges, normals and the assembled C, c_lower."""

    __slots__ = ("key", "force_slices", "point_starts", "normals", "C", "c_lower", "bound_rows")

    def __init__(self, key, contacts, bound_names):
        self.key = key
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


def _layout_key(contacts, bound_names) -> tuple:
    """Identity of the contacts and of their (cached, rebuilt-on-change) force rows."""
    return tuple((id(c), id(c.force_inequality()[0])) for c in contacts) + (tuple(bound_names),)


class ContactSet:
    """Stacked quantities of the ordered active contacts, evaluated on ``robot``.

    ``previous``, the contact set of the last cycle, lets the new one reuse the parts
    that depend only on the contacts (force slices, C): the Controller passes it.
    """

    def __init__(self, robot, contacts, normal_force_bounds: dict[str, float] | None = None,
                 previous: "ContactSet | None" = None):
        self.contacts = list(contacts)
        bounds = normal_force_bounds or {}
        bound_names = sorted(name for name in bounds if any(c.name == name for c in self.contacts))
        key = _layout_key(self.contacts, bound_names)
        layout = previous._layout if previous is not None and previous._layout.key == key else None
        if layout is None:
            layout = _Layout(key, self.contacts, bound_names)
        self._layout = layout
        self.force_slices = layout.force_slices
        self.point_starts = layout.point_starts
        self.normals = layout.normals
        self.C = layout.C
        if layout.bound_rows:
            self.c_lower = layout.c_lower.copy()
            for name, row in layout.bound_rows.items():
                self.c_lower[row] = -bounds[name]
        else:
            self.c_lower = layout.c_lower
        nv = robot.nv
        self.n_contacts = len(self.contacts)
        self.n_forces = layout.normals.shape[0] * 3
        self.J6 = np.empty((6 * self.n_contacts, nv))
        self.rhs6 = np.empty(6 * self.n_contacts)
        self.X = np.zeros((self.n_forces, 6 * self.n_contacts))
        self.positions = np.empty((self.n_forces // 3, 3))
        for j, contact in enumerate(self.contacts):
            rows6 = slice(6 * j, 6 * j + 6)
            J6, rhs = contact.motion_rows(robot)
            self.J6[rows6] = J6
            self.rhs6[rows6] = rhs
            placement = robot.placement(contact.frame)
            offsets = contact.points @ placement.rotation.T
            first = layout.point_starts[j]
            self.positions[first : first + offsets.shape[0]] = placement.translation + offsets
            _write_point_map(self.X[3 * first : 3 * first + 3 * offsets.shape[0], 6 * j : 6 * j + 6], offsets)
        self.J = self.X @ self.J6

    def wrenches(self, f: np.ndarray) -> np.ndarray:
        """(m, 6) wrench (Σ f_i, Σ r_i × f_i) of each contact at its frame origin: Xᵀ f."""
        return (self.X.T @ f).reshape(self.n_contacts, 6)

    def cops(self, f: np.ndarray) -> np.ndarray:
        """(m, 3) centre of pressure of each contact, Σ (n·f_i) x_i / Σ n·f_i (NaN if ≤ 0)."""
        pressures = (f.reshape(-1, 3) * self.normals).sum(axis=1)
        totals = np.add.reduceat(pressures, self.point_starts)
        weighted = np.add.reduceat(pressures[:, None] * self.positions, self.point_starts, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(totals[:, None] > 0, weighted / totals[:, None], np.nan)

    def zmp(self, f: np.ndarray, ground_height: float = 0.0) -> np.ndarray:
        """The global ZMP on z = h (as :func:`dynstack.contacts.zmp`), NaN if F_z ≤ 0."""
        forces = f.reshape(-1, 3)
        P = self.positions
        F = forces.sum(axis=0)
        M_x = (P[:, 1] * forces[:, 2] - P[:, 2] * forces[:, 1]).sum()
        M_y = (P[:, 2] * forces[:, 0] - P[:, 0] * forces[:, 2]).sum()
        if F[2] <= 0:
            return np.full(3, np.nan)
        h = ground_height
        return np.array([(h * F[0] - M_y) / F[2], (h * F[1] + M_x) / F[2], h])

    def split(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """Per-contact point forces, each (k_j, 3), from the stacked vector f."""
        return {c.name: f[self.force_slices[c.name]].reshape(-1, 3) for c in self.contacts}


def _write_point_map(block: np.ndarray, offsets: np.ndarray) -> None:
    """Fill the (3k, 6) zero block (a view) with X of Sec. III-E, point i rows [I₃, −[r_i]×]."""
    x_rows, y_rows, z_rows = block[0::3], block[1::3], block[2::3]
    x_rows[:, 0] = y_rows[:, 1] = z_rows[:, 2] = 1.0
    # −[r]× = [[0, r_z, −r_y], [−r_z, 0, r_x], [r_y, −r_x, 0]]
    x_rows[:, 4], x_rows[:, 5] = offsets[:, 2], -offsets[:, 1]
    y_rows[:, 3], y_rows[:, 5] = -offsets[:, 2], offsets[:, 0]
    z_rows[:, 3], z_rows[:, 4] = offsets[:, 1], -offsets[:, 0]
