"""Centre of pressure of one contact (TSID's ``TaskCopEquality``)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dynstack.tasks._common import VectorReference, positive
from dynstack import contacts as contact_kinds  # its WRENCH, read at call time
from dynstack.tasks._cop_kernels import cop_rows
from dynstack.tasks.base import RowLayout, Task


class CoPTask(Task):
    """Put the centre of pressure of contact ``contact`` at a reference point.

    With the contact's points x_i (world), normal n and friction tangents t_1, t_2
    (``Contact.tangents``), the CoP Σ (n·f_i) x_i / Σ n·f_i lies at p_ref along both
    tangents when (two rows on the point forces f, nothing on q̈ or τ)::

        w Σ_i ((x_i − p_ref)·t_k) (n·f_i) = 0,   k = 1, 2

    linear in f, and met by any distribution of the same shape whatever the load (an
    unloaded contact meets it trivially). On a surface contact's wrench (F, M) at the
    centre c (:class:`~dynstack.surface_contact.SurfaceContact`, CoP c + n × M / n·F)
    the same quantity is w ((c − p_ref)·t_k) (n·F) + w (t_k × n)·M. The reference's
    component along n plays no part. In a level above the force distribution's own
    freedom it moves the pressure under a foot (walking heel to toe, centring the load)
    without asking for a wrench.

    Args:
        robot: the Robot.
        contact: the name of the contact (it must be active when the stack is planned).
        reference: (3,) world point, or a trajectory ``sample(t) -> (p, ṗ, p̈)``; None
            (default): the centre of the contact's points at each cycle.
        weight: positive scale of the two rows.
        name: default ``"cop_<contact>"``.
    """

    reference = VectorReference(3)

    def __init__(self, robot, contact: str, reference=None, weight: float = 1.0, name=None):
        super().__init__(robot, name or f"cop_{contact}")
        if not isinstance(contact, str):
            raise ValueError(f"contact must be a contact's name, got {contact!r}")
        self.contact = contact
        self.weight = positive("weight", weight)
        self.centred = reference is None
        self.reference = np.zeros(3) if reference is None else reference

    def _active(self, contacts: Mapping):
        contact = contacts.get(self.contact)
        if contact is None:
            raise ValueError(f"contact {self.contact!r} is not active (active: "
                             f"{', '.join(contacts) or 'none'}); remove the CoP task with "
                             "its contact")
        return contact

    def row_layout(self, robot, contacts: Mapping) -> RowLayout:
        self._active(contacts)
        return RowLayout(2, on_forces=True, on_qdd=False)

    def write_rows(self, robot, contacts: Mapping, t: float, block) -> None:
        contact = self._active(contacts)
        reference = self._reference_sample(t)[0]
        if contact.kernel_kind == contact_kinds.WRENCH:
            self._write_wrench_rows(robot, contact, reference, block)
            return
        cop_rows(robot.frame_batch()[0], robot.frame_slot(contact.frame), contact.points,
                 contact.normal, contact.tangents, reference, self.centred, self.weight,
                 block.force_columns[self.contact].start, block.E_f, block.lower, block.upper)

    def _write_wrench_rows(self, robot, contact, reference, block) -> None:
        """The two rows on a surface contact's wrench (class docstring)."""
        centre = contact.centre(robot)
        target = centre if self.centred else reference
        normal, tangents = contact.normal, contact.tangents
        first = block.force_columns[self.contact].start
        for k in range(2):
            lever = (centre - target) @ tangents[k]
            block.E_f[k, first : first + 3] = self.weight * lever * normal
            block.E_f[k, first + 3 : first + 6] = self.weight * np.cross(tangents[k], normal)
        block.lower[:2] = 0.0
        block.upper[:2] = 0.0
