"""Reduced HQP on x = (u, ψ) (paper Sec. III, eq. 21-40).

Motion and actuation are separated before the solver sees the problem:

The numerical core (Cholesky, QR, triangular solves, the full-rank force map) is one
compiled pass, :mod:`dynstack.formulations._red_kernels`.

* A = Lᵀ L, the tree-sparse factorisation of the inertia (L lower triangular with the
  sparsity of the kinematic tree, :func:`_red_kernels.tree_cholesky`); the paper's B
  with A⁻¹ = B Bᵀ (21) is B = L⁻¹, lower triangular, never formed: products with B and
  Bᵀ are sparse triangular solves.
* G = J6 B, i.e. Gᵀ = L⁻ᵀ J6ᵀ. A rank-revealing QR of Gᵀ, with the named relative
  ``rank_threshold`` (the paper's "explicit and arbitrary condition threshold"),
  gives V, an orthonormal basis of ker G, and δc = G⁺ rhs6 (= −G⁺ J̇ q̇ with no
  corrector, eq. 28).
* Reduced motion dynamics (29): B⁻¹ q̈ = V u + δc, so q̈ = B V u + B δc.
* Forces (36-37): the 6 free-flyer rows of the dynamics fix the contact wrench,
  S̄ Jᵀ f = S̄ B⁻ᵀ (V u + δc) + S̄ b with S̄ B⁻ᵀ = L[:, :6]ᵀ (B lower triangular: its
  base rows are full, so eq. (37) rather than its shortcut (38)): D f = W u + w0 with
  D = S̄ Jᵀ (6 × 3K); then f = D⁺ (W u + w0) + K ψ with K an orthonormal basis of
  ker D (the internal forces). Our f is the force ON the robot, hence the sign opposite
  to (37).
* Torques (32): τ = S (Lᵀ (V u + δc) + b − Jᵀ f).

The only hard level is the force inequality (40), C f ≥ c_lower, written on (u, ψ):
dynamics and contact hold by construction. If the contacts cannot balance the base
(no contact, or D of rank < 6), the unbalanced directions become a first equality
level ("underactuation") on u.

The solver's last freedom is spent on min ‖(u, ψ)‖. Without contact u = B⁻¹ q̈ and
‖u‖² = q̈ᵀ A q̈, so on a fixed base RED gives the least q̈ᵀ A q̈: one task gives
q̈ = A⁻¹ Jᵀ Λ (ë* − J̇ q̇), τ = Jᵀ Λ (ë* − J̇ q̇) + b with Λ = (J A⁻¹ Jᵀ)⁻¹. That is not
eq. (8), τ = Jᵀ Λ (ë* − J̇ q̇ + J A⁻¹ b), the least τᵀ A⁻¹ τ; a last level C⁻¹ τ = 0
(A = C Cᵀ) turns it into eq. (8) (docs/formulations.md, "Fixed-base laws").
"""

from __future__ import annotations

import numpy as np

from dynstack.hqp import Level, StackedProblem, validate_stacked
from dynstack.hqp._hcod_kernels import make_workspace
from dynstack.hqp.active_set import DEFAULT_SETTINGS, NO_WARM_START, ActiveSet, warm_start_key
from dynstack.formulations import _cycle_kernels, _red_kernels as kernels
from dynstack.formulations._lapack import FactorizationError
from dynstack.formulations.base import Formulation, Problem
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.maps import AffineMap, PhysicalMaps
from dynstack.formulations.stacking import stack_task_rows, stack_torque_and_force_rows

DEFAULT_RANK_THRESHOLD = 1e-8
"""Relative threshold on the diagonal of the QR of Gᵀ (and the singular values of D)
below which a direction counts as null: the paper's explicit condition threshold."""


_NO_FORCES = (np.zeros((0, 0)), np.zeros(0))
"""(F, f0) of an empty contact set, for decoding."""

FORCE_LEVEL_NAME = "force inequality (40)"
"""The name of RED's hard level, the force inequality (40)."""

NOT_POSITIVE_DEFINITE_MESSAGE = "Cholesky of the inertia matrix failed: is A positive definite?"


def _info(robot, L, V, delta_c, rank_G, n_u, n_psi) -> dict:
    """Problem.info of RED: the factors of Sec. III and what decoding reads."""
    return {
        "L": L, "V": V, "delta_c": delta_c, "A": robot.A, "b": robot.b, "na": robot.na,
        "rank_G": rank_G, "n_u": n_u, "n_psi": n_psi,
    }


class ReducedHQP(Formulation):
    """Paper Sec. III (RED)."""

    name = "red"

    def __init__(self, rank_threshold: float = DEFAULT_RANK_THRESHOLD):
        if not rank_threshold > 0:
            raise ValueError(f"rank_threshold must be > 0, got {rank_threshold!r}")
        self.rank_threshold = rank_threshold

    def build_levels(self, robot, contact_set: ContactSet, task_rows, task_names,
                     needs_tau: bool, needs_forces: bool):
        """:meth:`build` and the stacked levels in one compiled pass when it applies.

        The fused kernel (:func:`_red_kernels.reduced_levels`) covers the common case: a
        free-floating robot whose contacts can balance its base (D of rank 6), task rows
        on q̈, τ and f. It gives the levels of the generic path (build, then
        :func:`stack_levels`); anything else takes that path. Its problem has no τ map:
        decoding takes τ from eq. (32) (:meth:`decode`).
        """
        if not robot.has_free_flyer or contact_set.n_forces < 6:
            return super().build_levels(robot, contact_set, task_rows, task_names, needs_tau, needs_forces)
        ends, E, task_lower, task_upper = stack_task_rows(task_rows, robot.nv)
        E_tau, E_f = stack_torque_and_force_rows(task_rows, ends, robot.na,
                                                 contact_set.force_slices, contact_set.n_forces)
        n_ineq = contact_set.C.shape[0]
        level_ends = np.array([0] + [n_ineq + end for end in ends], dtype=np.int64)
        (status, L, V, delta_c, BV, B_delta_c, rank_G, F, f0, A_x, lower, upper) = kernels.reduced_levels(
            robot.A, robot.parent_dof, robot.b, contact_set.J6, contact_set.rhs6, contact_set.J, contact_set.C,
            contact_set.c_lower, E, E_tau, E_f, task_lower, task_upper, self.rank_threshold,
            level_ends,
        )
        if status == kernels.NOT_POSITIVE_DEFINITE:
            raise FactorizationError(NOT_POSITIVE_DEFINITE_MESSAGE)
        if status == kernels.FORCE_RANK_DEFICIENT:
            return super().build_levels(robot, contact_set, task_rows, task_names, needs_tau, needs_forces)
        n_u, n_x = V.shape[1], F.shape[1]
        maps = PhysicalMaps(n_x=n_x, qdd=AffineMap(BV, B_delta_c, slice(0, n_u)), tau=None,
                            forces=AffineMap(F, f0, slice(0, n_x)))
        force_level = Level.trusted(A_x[:n_ineq], lower[:n_ineq], upper[:n_ineq],
                                    name=FORCE_LEVEL_NAME)
        info = _info(robot, L, V, delta_c, rank_G, n_u, n_x - n_u)
        problem = Problem(maps=maps, hard_levels=[force_level], contact_set=contact_set, info=info)
        names = (force_level.name, *task_names)
        if status == kernels.INVALID_LEVELS:  # raises, naming the level and row
            return problem, validate_stacked(A_x, lower, upper, level_ends, names)
        return problem, StackedProblem(A_x, lower, upper, level_ends, names)

    def fused_cycle(self, robot, plan, solver: str):
        """A :class:`SolvedCycle` when the ``active_set`` backend solves a free-floating
        robot whose contacts can carry its base (3K ≥ 6 point forces), else None."""
        if solver != "active_set" or not robot.has_free_flyer or plan.contact_set.n_forces < 6:
            return None
        return SolvedCycle(robot, plan, self)

    def build(self, robot, contact_set: ContactSet, needs_tau: bool, needs_forces: bool) -> Problem:
        status, L, V, delta_c, BV, B_delta_c, rank_G = kernels.reduce_motion(
            robot.A, robot.parent_dof, contact_set.J6, contact_set.rhs6, self.rank_threshold
        )
        if status != kernels.OK:
            raise FactorizationError(NOT_POSITIVE_DEFINITE_MESSAGE)
        n_u = V.shape[1]
        force_matrix, force_offset, underactuation = self._force_map(robot, L, V, delta_c, contact_set)
        n_psi = force_matrix.shape[1] - n_u if contact_set.n_forces else 0
        n_x = n_u + n_psi
        all_cols = slice(0, n_x)
        forces = None
        if contact_set.n_forces:
            forces = AffineMap(force_matrix, force_offset, all_cols)
        tau = None
        if needs_tau:
            tau = self._torque_map(robot, L, V, delta_c, contact_set, forces, n_x)
        maps = PhysicalMaps(n_x=n_x, qdd=AffineMap(BV, B_delta_c, slice(0, n_u)), tau=tau, forces=forces)

        levels = []
        if underactuation is not None:
            rows_u, rhs = underactuation
            A_x = np.zeros((rows_u.shape[0], n_x))
            A_x[:, :n_u] = rows_u
            levels.append(Level(A_x, rhs, rhs, name="underactuation"))
        if contact_set.n_forces:
            C_x, lower, upper = kernels.force_inequality_rows(
                contact_set.C, force_matrix, force_offset, contact_set.c_lower
            )
            levels.append(Level(C_x, lower, upper, name=FORCE_LEVEL_NAME))
        info = _info(robot, L, V, delta_c, rank_G, n_u, n_psi)
        return Problem(maps=maps, hard_levels=levels, contact_set=contact_set, info=info)

    def _force_map(self, robot, L, V, delta_c, contact_set: ContactSet):
        """f = D⁺ (W u + w0) + K ψ (eq. 36-37) and the unbalanced base rows, if any.

        D = S̄ Jᵀ (6 × 3K), (W, w0) of :func:`_red_kernels.base_rows`. With D of full
        row rank (the usual case: the contacts
        can balance any base wrench) the compiled QR path gives D⁺ and K; otherwise an
        SVD gives them and the left null space of D, whose directions the contact
        forces cannot produce, becomes the "underactuation" equality level on u.
        """
        n_u = V.shape[1]
        nf = contact_set.n_forces
        if not robot.has_free_flyer:
            # Full actuation: any force is compatible with the dynamics; f = ψ.
            return np.hstack([np.zeros((nf, n_u)), np.eye(nf)]), np.zeros(nf), None
        if nf >= 6:
            full_rank, force_matrix, force_offset = kernels.full_rank_force_map(
                L, contact_set.J, V, delta_c, robot.b, self.rank_threshold
            )
            if full_rank:
                return force_matrix, force_offset, None
        W, w0 = kernels.base_rows(L, V, delta_c, robot.b)
        if nf == 0:
            return np.zeros((0, n_u)), np.zeros(0), (W, -w0)
        D = contact_set.J[:, :6].T
        U, s, Wt = np.linalg.svd(D)
        rank = int(np.count_nonzero(s > self.rank_threshold * s[0]))
        D_pinv = (Wt[:rank].T / s[:rank]) @ U[:, :rank].T
        K = Wt[rank:].T
        force_matrix = np.hstack([D_pinv @ W, K])
        force_offset = D_pinv @ w0
        underactuation = None
        if rank < 6:
            Uc = U[:, rank:].T
            underactuation = (Uc @ W, -(Uc @ w0))
        return force_matrix, force_offset, underactuation

    @staticmethod
    def _torque_map(robot, L, V, delta_c, contact_set: ContactSet, forces, n_x):
        """τ = S (Lᵀ (V u + δc) + b − Jᵀ f) (eq. 32, B⁻ᵀ = Lᵀ) as an affine map of x."""
        na, n_u = robot.na, V.shape[1]
        actuated = slice(robot.nv - na, robot.nv)
        Lt_act = L[:, actuated].T
        matrix = np.zeros((na, n_x))
        matrix[:, :n_u] = Lt_act @ V
        offset = Lt_act @ delta_c + robot.b[actuated]
        if forces is not None:
            Jt_act = contact_set.J[:, actuated].T
            matrix -= Jt_act @ forces.matrix
            offset -= Jt_act @ forces.offset
        return AffineMap(matrix, offset, slice(0, n_x))

    def decode(self, problem: Problem, x: np.ndarray):
        """q̈ = B V u + B δc, f = D⁺ (V[:6] u + w0) + K ψ and τ by eq. (32), in one
        compiled pass (:func:`_red_kernels.decode_command`).

        With B⁻¹ q̈ = V u + δc and B⁻ᵀ B⁻¹ = A, eq. (32) τ = S (B⁻ᵀ (V u + δc) + b − Jᵀ f)
        is τ = S (A q̈ + b − Jᵀ f): one product with the actuated rows of A.
        """
        maps = problem.maps
        if maps.tau is not None:
            f = maps.forces.apply(x) if maps.forces is not None else np.zeros(0)
            return maps.qdd.apply(x), maps.tau.apply(x), f
        F, f0 = (maps.forces.matrix, maps.forces.offset) if maps.forces is not None else _NO_FORCES
        info = problem.info
        return kernels.decode_command(maps.qdd.matrix, maps.qdd.offset, info["A"], info["b"],
                                      problem.contact_set.J, F, f0, x, info["na"])


class SolvedCycle:
    """RED's contact rows, levels, the ``active_set`` solve and the decoding of one stack's
    cycles in one compiled call (:func:`_cycle_kernels.red_cycle_solved`), with the workspace of the
    largest problem of the plan: m rows, n = n_u + n_ψ ≤ nv + 3K − 6 columns.

    :meth:`run` returns None when the levels or the solve need the backend's Python
    entry (a rank-deficient force map, a solve not optimal at once): the cycle then
    builds the same levels by :meth:`ReducedHQP.build_levels` and solves them with the
    backend's retries and the Controller's fallbacks.
    """

    def __init__(self, robot, plan, formulation: ReducedHQP):
        contact_set = plan.contact_set
        n_ineq = contact_set.C.shape[0]
        self.level_ends = np.concatenate(([0], n_ineq + plan.level_ends)).astype(np.int64)
        self.names = (FORCE_LEVEL_NAME, *plan.names)
        ends = [int(end) for end in self.level_ends]
        self.level_slices = [(name, slice(a, b)) for name, a, b in zip(self.names, ends,
                                                                       ends[1:])]
        m = int(self.level_ends[-1])
        self.n_max = robot.nv + contact_set.n_forces - 6
        self.workspace = make_workspace(m, self.n_max)
        self.level_norms = np.empty(len(self.level_ends) - 1)
        self.damping = np.concatenate(([0.0], plan.damping))  # the force level is strict
        self.warm_key = warm_start_key(self.level_ends)
        self.ends_bytes = self.level_ends.tobytes()
        self.activity_shape = (len(self.level_ends), m)
        self.formulation = formulation
        self.unloaded = contact_set.unloaded
        nv, na, n_c = robot.nv, robot.na, contact_set.n_contacts
        sizes = (nv, na, contact_set.n_forces, 6 * n_c, 3 * n_c)
        starts = np.cumsum((0, *sizes))
        self.parts = tuple(slice(int(a), int(b)) for a, b in zip(starts, starts[1:]))
        self.zmp_start = int(starts[-1])
        self.decoded_size = self.zmp_start + 3  # then the ZMP

    def run(self, robot, plan, warm, warm_n: int):
        """(x, violations, iterations, n, decoded, clock after the levels, clock after the
        solve, the new warm start) of the cycle, or None (class docstring; the contact
        set's rows are written either way). ``warm``: an ActiveSet of a problem with
        ``warm_n`` columns, or None."""
        contact_set = plan.contact_set
        warm_activity = NO_WARM_START
        if isinstance(warm, ActiveSet) and warm.key == self.warm_key:
            warm_activity = warm.activity
        else:
            warm_n = -1
        x = np.empty(self.n_max)
        violations = np.empty(self.activity_shape[1])
        activity = np.empty(self.activity_shape, dtype=np.int8)
        decoded = np.empty(self.decoded_size)  # new every cycle: the Command keeps views
        floats, ints, sides, flags = self.workspace
        (status, solve_status, iterations, n, built, solved,
         finished) = _cycle_kernels.red_cycle_solved(
            contact_set.table, contact_set.floats, *robot.frame_batch(), robot.A,
            robot.parent_dof, robot.b, contact_set.J6, contact_set.rhs6, contact_set.J,
            contact_set.C, contact_set.c_lower, plan.E, plan.E_tau, plan.E_f, plan.lower,
            plan.upper, self.formulation.rank_threshold, self.level_ends, contact_set.positions,
            contact_set.normals, contact_set.origins, contact_set.X,
            robot.na,
            self.unloaded, DEFAULT_SETTINGS, self.damping, warm_activity, warm_n, x,
            violations, activity, floats, ints, sides, flags, self.level_norms, decoded)
        if status == kernels.NOT_POSITIVE_DEFINITE:
            raise FactorizationError(NOT_POSITIVE_DEFINITE_MESSAGE)
        if not finished:
            return None
        return (x[:n], violations, iterations, n, decoded, built, solved,
                ActiveSet(self.warm_key, activity))
