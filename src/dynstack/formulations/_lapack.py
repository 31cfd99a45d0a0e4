"""Thin, checked calls to LAPACK for the small dense matrices of a control cycle.

scipy.linalg's high-level functions validate and convert their arguments on every call
(≈10-40 µs each on 38 × 38 matrices, more than the arithmetic); the formulations call
these few LAPACK routines directly instead.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


class FactorizationError(np.linalg.LinAlgError):
    """A LAPACK factorisation or solve reported a failure (info != 0)."""


def _checked(name: str, info: int) -> None:
    if info != 0:
        raise FactorizationError(f"LAPACK {name} failed (info = {info})")


def cholesky_lower(A: np.ndarray) -> np.ndarray:
    """L lower triangular with A = L Lᵀ (dpotrf). Raises if A is not positive definite."""
    L, info = lapack.dpotrf(A, lower=1, clean=1)
    _checked("dpotrf (is the inertia matrix positive definite?)", info)
    return L


def solve_lower(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """L⁻¹ B for L lower triangular (dtrtrs)."""
    X, info = lapack.dtrtrs(L, B, lower=1)
    _checked("dtrtrs", info)
    return X


def solve_lower_transposed(L: np.ndarray, B: np.ndarray) -> np.ndarray:
    """L⁻ᵀ B for L lower triangular (dtrtrs, transposed)."""
    X, info = lapack.dtrtrs(L, B, lower=1, trans=1)
    _checked("dtrtrs", info)
    return X
