"""Regularization of the contact point forces."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from dynstack.tasks._common import positive
from dynstack.tasks.base import Task, TaskRows
from dynstack.tasks.compiled import CompiledRows, constant_force_rows


class ForceRegularization(Task):
    """w f_c = w f_ref,c for every active contact c (E_f = w I per contact).

    The default reference shares the robot's weight equally among all active contact
    points: f_ref,i = −m g / N (g the gravity vector, N the total number of points), the
    forces of a static robot evenly supported. At the bottom of a stack it picks, among
    the force distributions the levels above leave free, the one closest to that.

    Args:
        robot: the Robot (``mass``, ``gravity``).
        weight: positive scale of the rows (relative to other rows of the same level).
        reference: None (weight sharing), ``"zero"``, or a dict contact name -> (3k,)
            reference forces (contacts missing from the dict use the weight sharing).
        name: default ``"force_regularization"``.
    """

    def __init__(self, robot, weight: float = 1.0, reference=None, name="force_regularization"):
        super().__init__(robot, name)
        self._layout, self._blocks, self._targets = None, None, {}
        self.weight = weight
        if reference is not None and reference != "zero" and not isinstance(reference, Mapping):
            raise ValueError(
                f"reference must be None, 'zero' or a dict name -> forces, got {reference!r}"
            )
        self.reference = reference
        self._weight_force = -robot.mass * np.asarray(robot.gravity, dtype=float)

    @property
    def weight(self) -> float:
        return self._weight

    @weight.setter
    def weight(self, value) -> None:
        self._weight = positive("weight", value)
        self._layout = None

    def reference_forces(self, contacts: Mapping) -> dict[str, np.ndarray]:
        """The reference point forces of each active contact, name -> (3k,)."""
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
                forces[name] = np.tile(share, contact.n_points)
        return forces

    def compute(self, robot, contacts: Mapping, t: float) -> TaskRows:
        if not contacts:
            raise ValueError("ForceRegularization needs at least one active contact")
        layout = tuple((name, contact.n_forces) for name, contact in contacts.items())
        if layout != self._layout:
            self._layout, self._blocks, self._targets = layout, self._identity_blocks(layout), {}
        # The weight-sharing and zero targets depend on the layout and the weight only:
        # built once per layout (read-only); a dict reference is read at every call.
        cached = self.reference is None or (isinstance(self.reference, str)
                                            and self.reference == "zero")
        target = self._targets.get(self.reference) if cached else None
        if target is None:
            reference = self.reference_forces(contacts)
            target = self.weight * np.concatenate([reference[name] for name in contacts])
            if cached:
                target.flags.writeable = False
                self._targets[self.reference] = target
        return TaskRows.unchecked(E_f=self._blocks, lower=target, upper=target)

    def compiled_key(self) -> tuple:
        return (self._weight, self.reference)

    def compiled_rows(self, robot, contacts) -> CompiledRows | None:
        """Constant rows for these contacts, unless the reference is a dict (read at every
        cycle, it may change in place): then None."""
        if isinstance(self.reference, Mapping) or not contacts:
            return None
        return constant_force_rows(self.compute(robot, contacts, 0.0), contacts)

    def _identity_blocks(self, layout) -> dict[str, np.ndarray]:
        """E_f = w I split by contact: the block of contact c holds its columns of w I."""
        n_rows = sum(n_forces for _, n_forces in layout)
        blocks, start = {}, 0
        for name, n_forces in layout:
            block = np.zeros((n_rows, n_forces))
            block[start : start + n_forces] = self.weight * np.eye(n_forces)
            block.flags.writeable = False
            blocks[name] = block
            start += n_forces
        return blocks
