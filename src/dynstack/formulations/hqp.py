"""Explicit hierarchical QP on x = (q̈, τ, f) (paper Sec. II-C, eq. 17-20).

The hard levels, in priority order:

* dynamics (9):      A q̈ + b = Sᵀ τ + Jᵀ f   ->  [A, −Sᵀ, −Jᵀ] x = −b
* contact (10):      J6 q̈ = −J̇6 q̇ (+ corrector)
* unilaterality (19): C f ≥ c_lower   (n·f_i ≥ f_min, friction rows if enabled)

then the user's task levels and a last level τ = 0 (20) that spends the remaining
freedom on the smallest torques. The formulation cost is nil (the maps are
identities on blocks of x): every level is written straight into the stacked array
the solver takes, task rows included (E_qdd, E_tau and E_f are column blocks of x).
The solver works on nv + na + 3K variables.
"""

from __future__ import annotations

import numpy as np

from dynstack.hqp import Level, validate_stacked
from dynstack.formulations.base import Formulation, Problem
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.maps import AffineMap, PhysicalMaps
from dynstack.formulations.stacking import cumulative_ends


class ExplicitHQP(Formulation):
    """Paper Sec. II-C. ``minimize_torque`` adds the last level τ = 0 (eq. 20)."""

    name = "hqp"

    def __init__(self, minimize_torque: bool = True):
        self.minimize_torque = minimize_torque

    def build(self, robot, contact_set: ContactSet, needs_tau: bool, needs_forces: bool) -> Problem:
        """The maps and the hard levels (dynamics, contact, unilaterality)."""
        problem, _ = self.build_levels(robot, contact_set, [], [], needs_tau, needs_forces)
        return problem

    def build_levels(self, robot, contact_set: ContactSet, task_rows, task_names,
                     needs_tau: bool, needs_forces: bool):
        """Hard levels, task levels and τ = 0, written into one array (no projection needed)."""
        nv, na, nf = robot.nv, robot.na, contact_set.n_forces
        n_x = nv + na + nf
        qdd_cols, tau_cols, f_cols = slice(0, nv), slice(nv, nv + na), slice(nv + na, n_x)
        hard = [("dynamics (9)", nv)]
        if contact_set.n_contacts:
            hard += [("contact (10)", contact_set.J6.shape[0]),
                     ("unilateral forces (19)", contact_set.C.shape[0])]
        sizes = [size for _, size in hard] + [rows.lower.shape[0] for rows in task_rows]
        names = [name for name, _ in hard] + list(task_names)
        if self.minimize_torque:
            sizes.append(na)
            names.append("torque (20)")
        ends = cumulative_ends(sizes)
        A = np.zeros((ends[-1], n_x))
        lower = np.empty(ends[-1])
        upper = np.empty(ends[-1])
        # dynamics (9): [A, −Sᵀ, −Jᵀ] x = −b
        A[:nv, qdd_cols] = robot.A
        actuated = np.arange(na)
        A[nv - na + actuated, nv + actuated] = -1.0
        A[:nv, f_cols] = -contact_set.J.T
        lower[:nv] = upper[:nv] = -robot.b
        if contact_set.n_contacts:
            contact, unilateral = slice(ends[1], ends[2]), slice(ends[2], ends[3])
            A[contact, qdd_cols] = contact_set.J6
            lower[contact] = upper[contact] = contact_set.rhs6
            A[unilateral, f_cols] = contact_set.C
            lower[unilateral] = contact_set.c_lower
            upper[unilateral] = np.inf
        for k, rows in enumerate(task_rows, start=len(hard)):
            block = slice(ends[k], ends[k + 1])
            if rows.E_qdd is not None:
                A[block, qdd_cols] = rows.E_qdd
            if rows.E_tau is not None:
                A[block, tau_cols] = rows.E_tau
            for contact_name, E_block in (rows.E_f or {}).items():
                forces = contact_set.force_slices.get(contact_name)
                if forces is None:
                    raise ValueError(
                        f"task rows refer to contact {contact_name!r}, which is not active; "
                        f"active contacts: {sorted(contact_set.force_slices)}"
                    )
                A[block, nv + na + forces.start : nv + na + forces.stop] = E_block
            lower[block] = rows.lower
            upper[block] = rows.upper
        if self.minimize_torque:  # τ = 0 (20)
            A[ends[-2] + actuated, nv + actuated] = 1.0
            lower[ends[-2]:] = upper[ends[-2]:] = 0.0
        maps = PhysicalMaps(
            n_x=n_x,
            qdd=AffineMap(None, np.zeros(nv), qdd_cols),
            tau=AffineMap(None, np.zeros(na), tau_cols),
            forces=AffineMap(None, np.zeros(nf), f_cols),
        )
        hard_levels = [Level.trusted(A[ends[k]:ends[k + 1]], lower[ends[k]:ends[k + 1]],
                                     upper[ends[k]:ends[k + 1]], name=name)
                       for k, (name, _) in enumerate(hard)]
        problem = Problem(maps=maps, hard_levels=hard_levels, contact_set=contact_set)
        return problem, validate_stacked(A, lower, upper, np.array(ends, dtype=np.int64), names)

    def decode(self, problem: Problem, x: np.ndarray):
        maps = problem.maps
        return x[maps.qdd.columns].copy(), x[maps.tau.columns].copy(), x[maps.forces.columns].copy()
