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


class ContactSet:
    """Stacked quantities of the ordered active contacts, evaluated on ``robot``."""

    def __init__(self, robot, contacts, normal_force_bounds: dict[str, float] | None = None):
        self.contacts = list(contacts)
        bounds = normal_force_bounds or {}
        nv = robot.nv
        self.n_contacts = len(self.contacts)
        self.n_forces = sum(c.n_forces for c in self.contacts)
        self.force_slices: dict[str, slice] = {}
        self.J6 = np.zeros((6 * self.n_contacts, nv))
        self.rhs6 = np.zeros(6 * self.n_contacts)
        self.X = np.zeros((self.n_forces, 6 * self.n_contacts))
        self.positions = np.zeros((self.n_forces // 3, 3))
        self.normals = np.zeros((self.n_forces // 3, 3))
        self.point_starts = np.zeros(self.n_contacts, dtype=int)
        inequality_blocks = []
        offset = 0
        for j, contact in enumerate(self.contacts):
            rows6 = slice(6 * j, 6 * j + 6)
            block = slice(offset, offset + contact.n_forces)
            self.force_slices[contact.name] = block
            J6, rhs = contact.motion_rows(robot)
            self.J6[rows6] = J6
            self.rhs6[rows6] = rhs
            self.X[block, rows6] = contact.X(robot)
            points = slice(offset // 3, (offset + contact.n_forces) // 3)
            self.point_starts[j] = points.start
            self.positions[points] = contact.point_positions(robot)
            self.normals[points] = contact.normal
            C, lower = contact.force_inequality(robot)
            inequality_blocks.append((block, C, lower))
            if contact.name in bounds:
                total_normal = -np.tile(contact.normal, contact.n_points)[None, :]
                inequality_blocks.append((block, total_normal, np.array([-bounds[contact.name]])))
            offset += contact.n_forces
        self.J = self.X @ self.J6
        n_rows = sum(C.shape[0] for _, C, _ in inequality_blocks)
        self.C = np.zeros((n_rows, self.n_forces))
        self.c_lower = np.zeros(n_rows)
        row = 0
        for block, C, lower in inequality_blocks:
            self.C[row : row + C.shape[0], block] = C
            self.c_lower[row : row + C.shape[0]] = lower
            row += C.shape[0]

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
