"""The active contacts of one control cycle, stacked.

With m contacts whose blocks of f have n_j entries (3 k_j for k_j point forces, 6 for a
surface contact's wrench; N = Σ n_j): the 6D contact Jacobians J6 (6m × nv,
LOCAL_WORLD_ALIGNED), their motion right-hand sides (J6 q̈ = rhs), the block-diagonal
map X (N × 6m, paper III-E, J = X J6), the Jacobian J of f and the unilateral/friction
rows C f ≥ c_lower (eq. 19 / 40; a surface contact's contact wrench cone).

A contact in transition (being released or being made, see ``Controller``) also gets
an upper bound on its total normal force, −Σ_i n·f_i ≥ −F_max (``normal_force_row``), one
more row of C.

Sign convention: f is the force applied BY the environment ON the robot, so the
dynamics read A q̈ + b = Sᵀ τ + Jᵀ f (the paper's eq. 9 with the sign of f flipped).
"""

from __future__ import annotations

import numpy as np

from dynstack.contacts import unloaded_force
from dynstack.formulations._contact_kernels import force_diagnostics, write_contact_motion


class ContactSet:
    """Stacked quantities of the ordered active contacts, evaluated on ``robot``.

    Made once for a set of contacts and the names of those in transition (the rows of
    their normal-force bounds), then evaluated at every cycle by :meth:`update` into the
    same arrays. The constructor evaluates it at the robot's last update.

    Attributes: ``force_slices`` (name -> columns of f), ``C`` and ``c_lower``
    (C f ≥ c_lower), ``J6``, ``rhs6``, ``X``, ``J``, ``origins`` (m, 3), f's 3-vector
    slots' ``positions`` and ``normals`` (N/3, 3), and the kernel's ``table`` (per
    contact: frame slot, first slot, number of kernel points, offset in ``floats``, kind:
    :mod:`dynstack.formulations._contact_kernels`) and ``floats``.
    """

    def __init__(self, robot, contacts, normal_force_bounds: dict[str, float] | None = None,
                 bound_names=None):
        self.contacts = list(contacts)
        self.unloaded = unloaded_force(robot)
        bounds = normal_force_bounds or {}
        if bound_names is None:
            bound_names = sorted(name for name in bounds
                                 if any(c.name == name for c in self.contacts))
        self.bound_names = tuple(bound_names)
        self._force_rows(robot, self.contacts)
        self.n_contacts = len(self.contacts)
        self.n_forces = self.normals.shape[0] * 3
        nv = robot.nv
        self.J6 = np.empty((6 * self.n_contacts, nv))
        self.rhs6 = np.empty(6 * self.n_contacts)
        self.X = np.zeros((self.n_forces, 6 * self.n_contacts))
        self.J = np.empty((self.n_forces, nv))
        self.positions = np.empty((self.n_forces // 3, 3))
        self.origins = np.empty((self.n_contacts, 3))
        self.table = np.zeros((self.n_contacts, 5), dtype=np.int64)
        offset = 0
        self._parameter_slots = []
        for j, contact in enumerate(self.contacts):
            k = contact.kernel_points.shape[0]
            first_slot = self.force_slices[contact.name].start // 3
            self.table[j] = (robot.frame_slot(contact.frame), first_slot, k, offset,
                             contact.kernel_kind)
            self._parameter_slots.append((contact, slice(offset, offset + 18 + 3 * k)))
            offset += 18 + 3 * k
        self.floats = np.empty(offset)
        self.update(robot, bounds)

    def _force_rows(self, robot, contacts) -> None:
        """The force slices, slot normals and C, c_lower of ``contacts``, with a
        total-normal-force row for each contact of ``bound_names``."""
        n_forces = sum(c.n_forces for c in contacts)
        self.force_slices: dict[str, slice] = {}
        self._shapes: list[tuple[str, slice, tuple]] = []  # name, block, Command shape
        self.normals = np.zeros((n_forces // 3, 3))
        blocks = []
        self._sources = []  # (contact, its force rows): what fits() compares
        self._bound_rows: dict[str, int] = {}
        offset = n_rows = 0
        for contact in contacts:
            block = slice(offset, offset + contact.n_forces)
            self.force_slices[contact.name] = block
            self._shapes.append((contact.name, block, contact.force_shape))
            C, lower = contact.force_inequality(robot)
            self.normals[offset // 3 : (offset + contact.n_forces) // 3] = contact.normal
            self._sources.append((contact, C))
            blocks.append((block, C, lower))
            n_rows += C.shape[0]
            if contact.name in self.bound_names:
                total_normal = -contact.normal_force_row()[None, :]
                self._bound_rows[contact.name] = n_rows
                blocks.append((block, total_normal, np.zeros(1)))
                n_rows += 1
            offset += contact.n_forces
        self.C = np.zeros((n_rows, n_forces))
        self._c_lower = np.zeros(n_rows)
        row = 0
        for block, C, lower in blocks:
            self.C[row : row + C.shape[0], block] = C
            self._c_lower[row : row + C.shape[0]] = lower
            row += C.shape[0]
        self.C.flags.writeable = False
        self.c_lower = self._c_lower

    def update(self, robot, normal_force_bounds: dict[str, float] | None = None,
               write_rows: bool = True) -> None:
        """Evaluate the contact set at the robot's last update: the contacts' corrector
        parameters, the bounds of the contacts in transition (name -> largest total normal
        force, for each of ``bound_names``) and, with ``write_rows``, the rows
        (:func:`write_contact_motion`; a fused kernel may write them itself)."""
        floats = self.floats
        for contact, part in self._parameter_slots:
            if contact.reference is None and contact.kp:
                contact.set_reference(robot)
            floats[part] = contact.corrector_parameters()
        self.c_lower = self._c_lower
        if self._bound_rows:
            self.c_lower = self._c_lower.copy()
            for name, row in self._bound_rows.items():
                self.c_lower[row] = -normal_force_bounds[name]
        if write_rows:
            write_contact_motion(self.table, floats, *robot.frame_batch(), self.J6, self.rhs6,
                                 self.origins, self.X, self.J, self.positions)

    def fits(self, contacts, bound_names) -> bool:
        """True for the same contacts (a list, or a dict of them), in the same order, with
        the same force rows (a contact rebuilds them when mu, the normal, f_min, friction
        or its points change) and the same contacts in transition."""
        if bound_names != self.bound_names or len(contacts) != len(self._sources):
            return False
        for contact, (source, rows) in zip(contacts.values() if isinstance(contacts, dict)
                                           else contacts, self._sources):
            if contact is not source or contact.force_inequality()[0] is not rows:
                return False
        return True

    def diagnostics(self, f: np.ndarray, ground_height: float = 0.0):
        """(wrenches (m, 6), cops (m, 3), zmp (3,)) of f: see the three methods below."""
        return force_diagnostics(np.ascontiguousarray(f, dtype=float), self.positions, self.normals,
                                 self.table, self.origins, float(ground_height), self.unloaded)

    def wrenches(self, f: np.ndarray) -> np.ndarray:
        """(m, 6) wrench (Σ f_i, Σ r_i × f_i) of each contact at its frame origin: Xᵀ f
        (a surface contact's (F, M + r_c × F))."""
        return self.diagnostics(f)[0]

    def cops(self, f: np.ndarray) -> np.ndarray:
        """(m, 3) centre of pressure of each contact, Σ (n·f_i) x_i / Σ n·f_i (a surface
        contact's c + n × M / n·F; NaN when the contact is unloaded:
        :func:`dynstack.contacts.unloaded_force`)."""
        return self.diagnostics(f)[1]

    def zmp(self, f: np.ndarray, ground_height: float = 0.0) -> np.ndarray:
        """The global ZMP on z = h (as :func:`dynstack.contacts.zmp`), NaN when F_z is at
        most :func:`dynstack.contacts.unloaded_force`."""
        return self.diagnostics(f, ground_height)[2]

    def split(self, f: np.ndarray) -> dict[str, np.ndarray]:
        """Per-contact blocks of the stacked vector f, each of its contact's
        ``force_shape`` ((k_j, 3) point forces, a surface contact's (6,) wrench): views."""
        return {name: f[block].reshape(shape) for name, block, shape in self._shapes}

