"""Regularization of the contact point forces."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dynstack.tasks._common import positive
from dynstack.tasks.base import RowLayout, Task


class ForceRegularization(Task):
    """w f_c = w f_ref,c for every active contact c (E_f = w I per contact).

    The default reference shares the robot's weight equally among all active contact
    points: f_ref,i = −m g / N (g the gravity vector, N the total number of points), the
    forces of a static robot evenly supported (a surface contact's reference is the
    wrench of its corners so loaded, ``Contact.uniform_load``). At the bottom of a stack
    it picks, among the force distributions the levels above leave free, the one
    closest to that.

    Args:
        robot: the Robot (``mass``, ``gravity``).
        weight: positive scale of the rows (relative to other rows of the same level).
        reference: None (weight sharing), ``"zero"``, or a dict contact name -> reference
            block of f (``n_forces``; contacts missing from the dict use the weight sharing).
        name: default ``"force_regularization"``.
    """

    def __init__(self, robot, weight: float = 1.0, reference=None, name="force_regularization"):
        super().__init__(robot, name)
        self.weight = weight
        if reference is not None and reference != "zero" and not isinstance(reference, Mapping):
            raise ValueError(
                f"reference must be None, 'zero' or a dict name -> forces, got {reference!r}"
            )
        self.reference = reference
        self._rows_cache = None
        self._weight_force = -robot.mass * np.asarray(robot.gravity, dtype=float)

    @property
    def weight(self) -> float:
        return self._weight

    @weight.setter
    def weight(self, value) -> None:
        self._weight = positive("weight", value)

    def reference_forces(self, contacts: Mapping) -> dict[str, np.ndarray]:
        """The reference block of f of each active contact, name -> (n_forces,)."""
        n_points = sum(contact.n_points for contact in contacts.values())
        share = self._weight_force / max(n_points, 1)
        forces = {}
        for name, contact in contacts.items():
            if self.reference == "zero":
                forces[name] = np.zeros(contact.n_forces)
            elif isinstance(self.reference, Mapping) and name in self.reference:
                force = np.asarray(self.reference[name], dtype=float).ravel()
                if force.shape != (contact.n_forces,):
                    raise ValueError(
                        f"reference[{name!r}] has shape {force.shape}, "
                        f"expected ({contact.n_forces},)"
                    )
                forces[name] = force
            else:
                forces[name] = contact.uniform_load(share)
        return forces

    def row_layout(self, robot, contacts: Mapping) -> RowLayout:
        if not contacts:
            raise ValueError("ForceRegularization needs at least one active contact")
        return RowLayout(sum(contact.n_forces for contact in contacts.values()),
                         on_forces=True, on_qdd=False)

    def write_rows(self, robot, contacts: Mapping, t: float, block) -> None:
        # the weight sharing and "zero" targets depend on the contact layout alone: built
        # once per layout (a dict reference is read at every call)
        if isinstance(self.reference, Mapping):
            layout = None
        else:
            layout = (tuple((name, contact.n_points, contact.n_forces)
                            for name, contact in contacts.items()),
                      self._weight, self.reference)
        cached = self._rows_cache
        if layout is None or cached is None or cached[0] != layout:
            reference = self.reference_forces(contacts)
            lower = self._weight * np.concatenate([reference[name] for name in contacts])
            cached = self._rows_cache = (layout, lower)
        np.fill_diagonal(block.E_f, self._weight)
        block.lower[:] = cached[1]
        block.upper[:] = cached[1]
