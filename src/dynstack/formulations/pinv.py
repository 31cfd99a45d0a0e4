"""Projected inverse dynamics with recursive pseudo-inverses (paper Sec. II-B, eq. 11-16).

The decision variable is x = τ (or a change of variable of τ, below). The contact
forces are eliminated first (11):

    (J6 A⁻¹ J6ᵀ) f6 = rhs6 − J6 A⁻¹ (Sᵀ τ − b),

which projects the dynamics in the null space of the contact (12):

    q̈ = N A⁻¹ (Sᵀ τ − b) + J̄ rhs6,   N A⁻¹ = (I − J̄ J6) A⁻¹,   J̄ = A⁻¹ J6ᵀ Λc,

with Λc = (J6 A⁻¹ J6ᵀ)⁺ and rhs6 = −J̇6 q̇ (+ corrector). So q̈ and the contact wrench
are affine in τ; the point forces are the minimum-norm split f = (Xᵀ)⁺ f6. Each
equality level k is then solved in the freedom the levels above left (15-16):

    τ ← τ + Z (A_k Z)⁺ (b_k − A_k τ),   Z ← Z · basis of ker(A_k Z),

starting from τ = 0 and Z = I, so the last freedom is spent on the smallest ‖τ‖
(``weighting="identity"``, the default: the pseudo-inverse, W = I in eq. 14; eq. 7 for
a fixed-base robot without contact).

``weighting="paper"`` weights every inverse by eq. (14)'s W = S A⁻¹ N Sᵀ, the choice of
the paper's reference [15]: each level is then solved in the metric τᵀ W τ, so the
solution is "the minimal W-norm solution" that Sec. II-B-2 says (14) is, and the
projectors of eq. (15-16) are taken along W. W is symmetric positive semi-definite
(A⁻¹ N = B P Bᵀ with the paper's B and P, eq. 21-26); its kernel holds the torques
that only change the internal contact forces (no q̈), on which the metric is completed
by ‖W‖ times the Euclidean norm, so a stack of motion tasks leaves them at zero (the
generalized inverse W⁺ Xᵀ (X W⁺ Xᵀ)⁺ of X = J A⁻¹ N Sᵀ). For a fixed-base robot
without contact, W = A⁻¹ and one task gives eq. (8), τ = Jᵀ Λ (ë* − J̇ q̇ + J A⁻¹ b).
It is computed as a change of variable: x = y with τ = T y and ‖y‖² = τᵀ M τ
(M the completed metric), so the same recursion runs on y.

The method cannot take inequalities (no unilaterality, no ZMP, no joint limits):
they raise unless ``drop_inequalities=True``, in which case the inequality rows are
skipped and listed in the Command, as the paper did to compare the costs.
"""

from __future__ import annotations

import numpy as np

from dynstack.formulations._lapack import cholesky_lower, solve_lower, solve_lower_transposed
from dynstack.formulations.base import Formulation, Problem, Solution
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.maps import AffineMap, PhysicalMaps

DEFAULT_RANK_THRESHOLD = 1e-8
"""Relative singular-value threshold of every pseudo-inverse of this formulation (and
the relative eigenvalue threshold of the kernel of W with ``weighting="paper"``)."""

WEIGHTINGS = ("identity", "paper")
"""The metrics of the torque: ``identity`` (W = I, eq. 7 on a fixed base) and ``paper``
(eq. 14's W = S A⁻¹ N Sᵀ, eq. 8 on a fixed base)."""


def torque_metric_basis(W: np.ndarray, threshold: float) -> np.ndarray:
    """T with Tᵀ M T = I, M = W + ‖W‖ Π the completed metric of ``weighting="paper"``.

    W (na × na) symmetric positive semi-definite; Π the projector on its kernel (the
    eigenvalues ≤ ``threshold`` × the largest). With τ = T y, ‖y‖² = τᵀ M τ, which is
    τᵀ W τ on the range of W. An all-zero W gives T = I.
    """
    eigenvalues, U = np.linalg.eigh(0.5 * (W + W.T))
    largest = eigenvalues[-1] if eigenvalues.size else 0.0
    if not largest > 0:
        return np.eye(W.shape[0])
    metric = np.where(eigenvalues > threshold * largest, eigenvalues, largest)
    return U / np.sqrt(metric)


def _pinv(M: np.ndarray, threshold: float) -> np.ndarray:
    """Moore-Penrose pseudo-inverse with a relative singular-value threshold."""
    U, s, Wt = np.linalg.svd(M, full_matrices=False)
    if s.size == 0 or s[0] == 0.0:
        return np.zeros(M.T.shape)
    rank = int(np.count_nonzero(s > threshold * s[0]))
    return (Wt[:rank].T / s[:rank]) @ U[:, :rank].T


class ProjectedPseudoInverse(Formulation):
    """Paper Sec. II-B (PINV).

    Args:
        drop_inequalities: skip the inequality rows (listed in ``Command.skipped``)
            instead of raising.
        rank_threshold: relative singular-value threshold of the pseudo-inverses.
        weighting: the torque metric of eq. (14): ``"identity"`` (W = I, the default)
            or ``"paper"`` (W = S A⁻¹ N Sᵀ, the paper's [15]).
    """

    name = "pinv"
    accepts_inequalities = False

    def __init__(self, drop_inequalities: bool = False, rank_threshold: float = DEFAULT_RANK_THRESHOLD,
                 weighting: str = "identity"):
        if not rank_threshold > 0:
            raise ValueError(f"rank_threshold must be > 0, got {rank_threshold!r}")
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting must be one of {WEIGHTINGS}, got {weighting!r}")
        self.drop_inequalities = drop_inequalities
        self.rank_threshold = rank_threshold
        self.weighting = weighting

    def build(self, robot, contact_set: ContactSet, needs_tau: bool, needs_forces: bool) -> Problem:
        nv, na = robot.nv, robot.na
        L = cholesky_lower(robot.A)

        def A_inverse_times(B):
            return solve_lower_transposed(L, solve_lower(L, B))

        actuated = slice(nv - na, nv)
        Ainv_St = A_inverse_times(np.eye(nv)[:, actuated])
        Ainv_b = A_inverse_times(robot.b)
        forces = None
        if contact_set.n_contacts:
            J6 = contact_set.J6
            Ainv_J6t = A_inverse_times(J6.T)
            Lambda_c = _pinv(J6 @ Ainv_J6t, self.rank_threshold)  # eq. (11)
            J6_Ainv_St = J6 @ Ainv_St
            J6_Ainv_b = J6 @ Ainv_b
            J_bar = Ainv_J6t @ Lambda_c
            qdd_matrix = Ainv_St - J_bar @ J6_Ainv_St  # N A⁻¹ Sᵀ, eq. (12)
            qdd_offset = J_bar @ contact_set.rhs6 - (Ainv_b - J_bar @ J6_Ainv_b)
            wrench_matrix = -Lambda_c @ J6_Ainv_St
            wrench_offset = Lambda_c @ (contact_set.rhs6 + J6_Ainv_b)
            split = _pinv(contact_set.X.T, self.rank_threshold)
            force_matrix, force_offset = split @ wrench_matrix, split @ wrench_offset
        else:
            qdd_matrix, qdd_offset = Ainv_St, -Ainv_b
        T = None  # τ = x
        if self.weighting == "paper":
            T = torque_metric_basis(qdd_matrix[actuated], self.rank_threshold)  # W = S A⁻¹ N Sᵀ
            qdd_matrix = qdd_matrix @ T
        if contact_set.n_contacts:
            if T is not None:
                force_matrix = force_matrix @ T
            forces = AffineMap(force_matrix, force_offset, slice(0, na))
        maps = PhysicalMaps(
            n_x=na,
            qdd=AffineMap(qdd_matrix, qdd_offset, slice(0, na)),
            tau=AffineMap(T, np.zeros(na), slice(0, na)),
            forces=forces,
        )
        return Problem(maps=maps, hard_levels=[], contact_set=contact_set)

    def _equality_rows(self, levels, k):
        """The equality rows of level k; inequality rows raise, or are dropped and counted."""
        rows = levels.level_rows(k)
        A, lower, upper = levels.A[rows], levels.lower[rows], levels.upper[rows]
        equal = lower == upper
        n_dropped = int(equal.size - np.count_nonzero(equal))
        if n_dropped and not self.drop_inequalities:
            raise ValueError(
                f"the pinv formulation cannot take inequalities: level {levels.names[k]!r} has "
                f"{n_dropped} inequality rows (pass drop_inequalities=True to skip them)"
            )
        if n_dropped == 0:
            return A, lower, 0
        return A[equal], lower[equal], n_dropped

    def solve(self, levels, solver: str = "pinv", warm_start=None) -> Solution:
        """Recursive pseudo-inverses (15-16) over the equality rows of the stacked ``levels``.

        Starting from x = 0, the result is the hierarchical least-squares solution of
        smallest ‖x‖: ‖τ‖, or τᵀ M τ with ``weighting="paper"`` (x = y, τ = T y). A damped
        level (λ_k > 0) minimises ‖w_k‖² + λ_k² ‖x‖² (damped pseudo-inverse).
        ``solver`` and ``warm_start`` are ignored: the pseudo-inverse recursion is the solver.
        """
        n = levels.n
        x = np.zeros(n)
        Z = np.eye(n)
        skipped = []
        damping = levels.damping_or_zeros()
        for k, name in enumerate(levels.names):
            A_k, b_k, n_dropped = self._equality_rows(levels, k)
            if n_dropped:
                skipped.append(f"{name}: {n_dropped} inequality rows")
            if Z.shape[1] == 0 or A_k.shape[0] == 0:
                continue
            AZ = A_k @ Z
            U, s, Wt = np.linalg.svd(AZ, full_matrices=True)
            rank = int(np.count_nonzero(s > self.rank_threshold * s[0])) if s.size and s[0] > 0 else 0
            if rank:  # a damped level: s / (s² + λ²) for 1 / s (x stays orthogonal to Z)
                gains = s[:rank] / (s[:rank] ** 2 + damping[k] ** 2)
                z = Wt[:rank].T @ ((U[:, :rank].T @ (b_k - A_k @ x)) * gains)
                x = x + Z @ z
            Z = Z @ Wt[rank:].T
        return Solution(
            x=x, status="OPTIMAL", iterations=len(levels.names), active_set=None, ok=True,
            skipped=skipped,
        )

    def decode(self, problem: Problem, x: np.ndarray):
        maps = problem.maps
        f = maps.forces.apply(x) if maps.forces is not None else np.zeros(0)
        return maps.qdd.apply(x), maps.tau.apply(x), f
