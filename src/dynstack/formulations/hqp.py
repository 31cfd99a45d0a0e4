"""Explicit hierarchical QP on x = (q̈, τ, f) (paper Sec. II-C, eq. 17-20).

The hard levels, in priority order:

* dynamics (9):      A q̈ + b = Sᵀ τ + Jᵀ f   ->  [A, −Sᵀ, −Jᵀ] x = −b
* contact (10):      J6 q̈ = −J̇6 q̇ (+ corrector)
* unilaterality (19): C f ≥ c_lower   (n·f_i ≥ f_min, friction rows if enabled)

then the user's task levels and a last level τ = 0 (20) that spends the remaining
freedom on the smallest torques. The formulation cost is nil (the maps are
identities on blocks of x); the solver works on nv + na + 3K variables.
"""

from __future__ import annotations

import numpy as np

from dynstack.hqp import Level
from dynstack.formulations.base import Formulation, Problem
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.maps import AffineMap, PhysicalMaps


class ExplicitHQP(Formulation):
    """Paper Sec. II-C. ``minimize_torque`` adds the last level τ = 0 (eq. 20)."""

    name = "hqp"

    def __init__(self, minimize_torque: bool = True):
        self.minimize_torque = minimize_torque

    def build(self, robot, contact_set: ContactSet, needs_tau: bool, needs_forces: bool) -> Problem:
        nv, na, nf = robot.nv, robot.na, contact_set.n_forces
        n_x = nv + na + nf
        qdd_cols, tau_cols, f_cols = slice(0, nv), slice(nv, nv + na), slice(nv + na, n_x)
        maps = PhysicalMaps(
            n_x=n_x,
            qdd=AffineMap(None, np.zeros(nv), qdd_cols),
            tau=AffineMap(None, np.zeros(na), tau_cols),
            forces=AffineMap(None, np.zeros(nf), f_cols),
        )
        dynamics = np.zeros((nv, n_x))
        dynamics[:, qdd_cols] = robot.A
        dynamics[nv - na :, tau_cols] = -np.eye(na)
        dynamics[:, f_cols] = -contact_set.J.T
        levels = [Level(dynamics, -robot.b, -robot.b, name="dynamics (9)")]
        if contact_set.n_contacts:
            contact_rows = np.zeros((contact_set.J6.shape[0], n_x))
            contact_rows[:, qdd_cols] = contact_set.J6
            levels.append(Level(contact_rows, contact_set.rhs6, contact_set.rhs6, name="contact (10)"))
            unilateral = np.zeros((contact_set.C.shape[0], n_x))
            unilateral[:, f_cols] = contact_set.C
            levels.append(
                Level(
                    unilateral,
                    contact_set.c_lower,
                    np.full(contact_set.C.shape[0], np.inf),
                    name="unilateral forces (19)",
                )
            )
        return Problem(maps=maps, hard_levels=levels, contact_set=contact_set)

    def decode(self, problem: Problem, x: np.ndarray):
        maps = problem.maps
        return x[maps.qdd.columns].copy(), x[maps.tau.columns].copy(), x[maps.forces.columns].copy()

    def trailing_levels(self, problem: Problem) -> list[Level]:
        """The last level τ = 0 (20), when enabled."""
        if not self.minimize_torque:
            return []
        n_x = problem.maps.n_x
        tau_cols = problem.maps.tau.columns
        rows = np.zeros((tau_cols.stop - tau_cols.start, n_x))
        rows[:, tau_cols] = np.eye(tau_cols.stop - tau_cols.start)
        zeros = np.zeros(rows.shape[0])
        return [Level(rows, zeros, zeros, name="torque (20)")]
