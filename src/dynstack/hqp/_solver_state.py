"""The named structures of the level driver (:func:`dynstack.hqp._hcod_kernels.solve_hierarchy`).

Every structure is a ``collections.namedtuple``; the stages of
:mod:`dynstack.hqp._stage_kernels` are inlined into the driver (``inline='always'``), so
a structure is a set of SSA values in one compiled function: passing it costs nothing and
its fields are read like locals. The structures never cross the Python boundary: the
driver takes the caller's plain arrays and builds them.

* :class:`Problem`, :class:`Settings`: read only during a solve.
* :class:`Workspace`: named views of the four workspace arrays of :func:`make_workspace`
  and of the caller's x (their *contents* are the search's state: x, the row values Ax,
  the rows' roles and sides, the anti-cycling flags; the rest is scratch).
* :class:`Basis`, :class:`HardRows`, :class:`SoftFactor`, :class:`Counters`: the scalar
  state and the views whose extent changes; a stage that changes one returns a new one.
* :class:`Level`, :class:`WorkingSet`, :class:`Step`: what one level, one pass and one
  step computed for the next stages.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from dynstack._linalg_kernels import workspace_matrix

STATUS_OPTIMAL = 0
STATUS_ITERATION_LIMIT = 1
STATUS_NUMERICAL_FAILURE = 2
STATUS_DEGRADED = 3
"""A level's final violation is worse than its optimum
(:data:`dynstack.hqp._hcod_kernels.DEGRADATION_TOLERANCE`)."""

Problem = namedtuple("Problem", ["A", "lower", "upper", "ends", "row_norm", "tolerance",
                                 "n_real", "n_levels"])
"""The stacked rows (unmanaged views), the levels' ends, ||a_i||, the feasibility tolerance
of each row (``feasibility_tolerance`` × max(||a_i||, 1)), the number of levels of ``ends``
and of levels solved (one more with ``min_norm``)."""

Settings = namedtuple("Settings", ["rank_threshold", "dual_tolerance", "max_iterations",
                                   "min_norm", "update_min_hard_rows", "damping"])
"""The solve's options (:func:`dynstack.hqp._hcod_kernels.solve_hierarchy`); ``damping``
the λ_k of each level of ``ends``."""

M_VECTORS = ("row_norm", "tolerance", "Ax", "hard_lower", "hard_upper", "target", "t",
             "Ap", "zero_Ap", "ls_scratch_0", "ls_scratch_1", "ls_scratch_2", "ls_scratch_3")
"""Float vectors of m entries in the workspace, in carving order; the last four are the
scratch of :func:`dynstack.hqp._factor_kernels.min_norm_least_squares`, one (4, m) block."""

N_VECTORS = ("p", "offset", "zero_p", "y", "z", "scratch", "from_x", "shifted", "gradient",
             "mu", "gap", "soft_beta", "fix_beta", "hard_beta", "pending_beta")
"""Float vectors of n entries."""

MN_MATRICES = ("rows", "projected", "T", "kept_projection")
"""Flat matrices of m n entries: rows of A (A_S, hard or fixed rows), their projection, the
transposed block of the least squares, the soft rows' projection on Z_eff kept for the
level's fix."""

NN_MATRICES = ("Z_0", "Z_1", "soft_V", "fix_V", "hard_W", "hard_V", "pending_V",
               "wy_0", "wy_1", "wy_2")
"""Flat matrices of n² entries: Z and the next Z, the reflectors of the soft, fixed and hard
rows, W of the hard rows, the pending reflectors, the 3 scratch blocks of
:func:`dynstack.hqp._factor_kernels.basis_times_null`."""

UPDATE_FLOATS_N = 3
"""The updated factor's workspace (:func:`dynstack.hqp._update_kernels.updated_factor_views`),
after the others: two n² matrices (the basis C, the triangle L), an m n one (the soft rows
projected on C) and this many n-vectors."""

INT_VECTORS = ("candidates", "soft", "perm", "kept_rows", "update_order", "update_projected",
               "previous_candidates")
"""int64 vectors of m entries; rows 4 and 5 belong to the updated factor
(:mod:`dynstack.hqp._update_kernels`)."""

SIDE_VECTORS = ("role", "side", "update_state")
"""int8 vectors of m entries; row 2 belongs to the updated factor."""

FLAG_VECTORS = ("passive", "late", "kept", "listed")
"""bool vectors of m entries: the anti-cycling flags, the scratch flags of
:func:`dynstack.hqp._working_set_kernels.hard_candidates`."""


def make_workspace(m, n):
    """The working arrays of ``solve_hierarchy`` for an (m, n) problem: allocated once and
    reused by every call of that shape (the kernel allocates nothing). Returns
    (floats, ints, sides, flags)."""
    floats = np.empty(len(M_VECTORS) * m + len(N_VECTORS) * n + len(MN_MATRICES) * m * n
                      + len(NN_MATRICES) * n * n + UPDATE_FLOATS_N * n + m * n + 2 * n * n)
    return (floats, np.empty((len(INT_VECTORS), m), dtype=np.int64),
            np.empty((len(SIDE_VECTORS), m), dtype=np.int8),
            np.empty((len(FLAG_VECTORS), m), dtype=np.bool_))


_M, _N, _MN, _NN = len(M_VECTORS), len(N_VECTORS), len(MN_MATRICES), len(NN_MATRICES)


@njit(cache=True)
def carve_floats(floats, m, n):
    """Views (m vectors, n vectors, m n matrices, n² matrices, and the flat workspace of the
    updated factor) of the flat float workspace, in the orders of :data:`M_VECTORS`,
    :data:`N_VECTORS`, :data:`MN_MATRICES`, :data:`NN_MATRICES`."""
    start = 0
    vectors_m = floats[: _M * m].reshape((_M, m))
    start += _M * m
    vectors_n = floats[start : start + _N * n].reshape((_N, n))
    start += _N * n
    matrices_mn = floats[start : start + _MN * m * n].reshape((_MN, m * n))
    start += _MN * m * n
    matrices_nn = floats[start : start + _NN * n * n].reshape((_NN, n * n))
    start += _NN * n * n
    update_floats = floats[start:]
    return vectors_m, vectors_n, matrices_mn, matrices_nn, update_floats


Workspace = namedtuple("Workspace", [
    "x", "Ax", "hard_lower", "hard_upper", "target", "t", "Ap", "zero_Ap", "ls_scratch",
    "p", "offset", "zero_p", "y", "z", "scratch", "from_x", "shifted", "gradient", "mu", "gap",
    "soft_beta", "fix_beta", "hard_beta", "pending_beta",
    "rows", "projected", "T", "kept_projection",
    "Z_buffers", "soft_V", "fix_V", "hard_W", "hard_V", "pending_V", "wy_scratch",
    "candidates", "soft", "perm", "kept_rows", "previous_candidates",
    "role", "side", "passive", "late", "kept", "listed",
    "ints", "sides", "update_floats",
])
"""Named views of the workspace (:func:`carve`): the buffers are flat (a matrix view of a
buffer is cut where it is used, by :func:`dynstack._linalg_kernels.workspace_matrix`).
``ints``, ``sides`` and ``update_floats`` are handed whole to the updated factor's kernels.
Invariants between stages: ``Ax[i]`` = a_i x for the rows of the levels solved and of the
current one; ``role`` (PENDING, HARD, FIXED) and ``side`` (the working-set side) of each
row; ``hard_lower``/``hard_upper`` the relaxed interval of a hard row."""


@njit(inline="always")
def carve(x, floats, ints, sides, flags, m, n):
    """The :class:`Workspace` of the caller's (unmanaged) arrays."""
    vectors_m, vectors_n, matrices_mn, matrices_nn, update_floats = carve_floats(floats, m, n)
    return Workspace(
        x, vectors_m[2], vectors_m[3], vectors_m[4], vectors_m[5], vectors_m[6],
        vectors_m[7], vectors_m[8], vectors_m[9:13],
        vectors_n[0], vectors_n[1], vectors_n[2], vectors_n[3], vectors_n[4], vectors_n[5],
        vectors_n[6], vectors_n[7], vectors_n[8], vectors_n[9], vectors_n[10],
        vectors_n[11], vectors_n[12], vectors_n[13], vectors_n[14],
        matrices_mn[0], matrices_mn[1], matrices_mn[2], matrices_mn[3],
        (matrices_nn[0], matrices_nn[1]), matrices_nn[2], matrices_nn[3], matrices_nn[4],
        matrices_nn[5], matrices_nn[6], matrices_nn[7:10],
        ints[0], ints[1], ints[2], ints[3], ints[6],
        sides[0], sides[1], flags[0], flags[1], flags[2], flags[3],
        ints, sides, update_floats,
    )


Basis = namedtuple("Basis", ["Z", "identity", "z_current", "pending_V", "pending_beta",
                             "pending_rank"])
"""The null space of the fixed rows, Z_eff = Z Q_p[:, pending_rank:]: Z (n, r) formed in
``Z_buffers[z_current]`` (not read while ``identity``: Z = I, never stored), and the
reflectors of every fix since Z was formed (``pending_V`` rows, ``pending_beta``)."""


@njit(inline="always")
def initial_basis(ws, n):
    """Z = I, nothing pending."""
    return Basis(workspace_matrix(ws.Z_buffers[0], n, n), True, 0,
                 workspace_matrix(ws.pending_V, 0, n), ws.pending_beta[:0], 0)


HardRows = namedtuple("HardRows", ["hard", "W", "V", "beta", "updating", "n_factored",
                                   "n_projected", "n_previous", "n_previous_kept"])
"""The hard rows' factor of the last step: the factored rows ``hard`` with
(A_H Z_eff) Q = W, W[:, :n_hard] lower triangular, Q as reflectors (V, beta); with
``updating``, the level's updated factor instead (``n_factored`` rows, ``n_projected`` soft
rows projected on it, :mod:`dynstack.hqp._update_kernels`). ``n_previous`` candidates of
the last refactorisation on the current basis, of which ``n_previous_kept`` were kept (its
leading rows are reused by the next one; 0: none)."""


@njit(inline="always")
def no_hard_rows(ws, n):
    """No hard row factored yet."""
    return HardRows(ws.candidates[:0], workspace_matrix(ws.hard_W, 0, n),
                    workspace_matrix(ws.hard_V, 0, n), ws.hard_beta[:0], False, 0, 0, 0, 0)


@njit(inline="always")
def with_previous(h, n_previous, updating):
    """``h`` with ``n_previous`` and ``updating`` replaced."""
    return HardRows(h.hard, h.W, h.V, h.beta, updating, h.n_factored, h.n_projected,
                    n_previous, h.n_previous_kept)


SoftFactor = namedtuple("SoftFactor", ["V", "beta", "rank", "reusable", "kept_projection"])
"""The last refactored soft block G = A_S B (reflectors V, beta of its LQ, its rank);
``reusable``: this pass had no hard row, so G = A_S Z_eff and the factor is the fix's if
the level's pinned rows are S; ``kept_projection``: rows of A_S Z_eff this pass saved in
``ws.kept_projection`` for the fix (0: none)."""


@njit(inline="always")
def no_soft_factor(ws, n):
    """No soft block factored yet."""
    return SoftFactor(workspace_matrix(ws.soft_V, 0, n), ws.soft_beta[:0], 0, False, 0)


Counters = namedtuple("Counters", ["iterations", "trial_failures", "status", "released"])
"""Active-set changes so far, failed warm guesses, the status, the hard row the last dual
check released (-1: none; anti-cycling)."""

Level = namedtuple("Level", ["k", "first", "last", "norm_level", "start", "damping"])
"""Level k: rows first..last-1 (none for the min-norm level, ``norm_level``), ``start`` the
iteration count when it began, ``damping`` λ_k² (0: an undamped level, and the min-norm
one)."""

WorkingSet = namedtuple("WorkingSet", ["S", "soft_scale", "count"])
"""A pass's soft rows S (targets in ``ws.target``), max(1, max ||a_i||) over them, and the
number of hard candidates listed in ``ws.candidates``."""

Step = namedtuple("Step", ["p", "Ap", "p_norm"])
"""The step p, the products a_i p of the rows 0..last-1 that move, ||p||."""
