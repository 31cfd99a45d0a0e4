"""Integration of the commanded accelerations with the contacts enforced (paper Sec. IV).

The paper compared its solvers in simulation by integrating the commanded q̈ with the
foot contacts held rigid. :class:`RigidContactIntegrator` does the same on the
configuration manifold:

    v⁺ = v + dt q̈,      q⁺ = q ⊕ dt (v + ½ dt q̈)      (pinocchio ``integrate``),

then enforces the contacts on the velocity: v⁺ is replaced by its projection, in the
metric of the inertia A, on the velocities that do not move the active contact frames
(J6 v = 0). This is the inelastic impact law: it leaves v⁺ untouched when the command
already satisfies the contact, and it absorbs the impact when a contact is made. The
projection is one numba call (:mod:`dynstack.sim._projection_kernels`): through LAPACK it
slowed the controller's next cycle.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.sim._projection_kernels import RANK_THRESHOLD, contact_consistent_velocity

DIVERGED_SPEED = 1e4
"""A joint or base velocity above this (rad/s or m/s) is no robot's: an inertia that is
not positive definite with such a velocity is reported as a diverged run (its
configuration has drifted to where Pinocchio's inertia overflows)."""


class RigidContactIntegrator:
    """Semi-implicit Euler on the manifold, with rigid contacts enforced on the velocity."""

    def __init__(self, robot, dt: float):
        if not dt > 0:
            raise ValueError(f"dt must be > 0, got {dt!r}")
        self.robot = robot
        self.dt = float(dt)

    def step(self, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, contacts) -> tuple[np.ndarray, np.ndarray]:
        """(q⁺, v⁺) after one step of the commanded ``qdd`` with ``contacts`` held.

        Raises:
            ValueError: a state that is not finite after the step (the run diverged), or
                an inertia that is not positive definite at q⁺."""
        dt = self.dt
        v_next = v + dt * qdd
        q_next = pin.integrate(self.robot.model, q, dt * (v + 0.5 * dt * qdd))
        if not (np.isfinite(q_next).all() and np.isfinite(v_next).all()):
            raise ValueError(f"the state of {self.robot.name} is not finite after the step: the "
                             f"run diverged (largest commanded |q̈| {np.abs(qdd).max():.3g})")
        contacts = list(contacts)
        if contacts:
            v_next = self.project_on_contacts(q_next, v_next, contacts)
        return q_next, v_next

    def project_on_contacts(self, q, v, contacts) -> np.ndarray:
        """The A-metric projection of v on {v : J6 v = 0} (inelastic impact)."""
        robot = self.robot
        robot.update(q, v)
        J6 = np.vstack([robot.jacobian(c.frame) for c in contacts])
        projected = np.empty(robot.nv)
        if not contact_consistent_velocity(robot.A, J6, v, RANK_THRESHOLD, projected):
            speed = np.abs(v).max()
            if speed > DIVERGED_SPEED:
                raise ValueError(f"the run of {robot.name} diverged: the largest velocity is "
                                 f"{speed:.3g}, the inertia at q no longer positive definite")
            raise ValueError(f"the inertia of {robot.name} is not positive definite at q "
                             "(check the model's inertias)")
        return projected
