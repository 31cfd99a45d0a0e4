"""ZMP preview control of the linear inverted pendulum (Kajita et al., ICRA 2003).

The cart-table model of one horizontal axis, sampled at T with the jerk u as input::

    x_{k+1} = A x_k + B u_k,    x = (c, ċ, c̈),    p_k = C x_k = c_k − (z_c / g) c̈_k

A = [[1, T, T²/2], [0, 1, T], [0, 0, 1]], B = (T³/6, T²/2, T), C = (1, 0, −z_c/g), z_c
the constant COM height above the ground and p the ZMP. The preview servo (Katayama's
augmented system, as in Kajita's paper) adds the integral of the ZMP error e = p − p_ref
to the state, in increments: X_k = (e_k, x_k − x_{k−1}), Ã = [[1, C A], [0, A]],
B̃ = (C B, B), input Δu_k = u_k − u_{k−1}, and minimises Σ q_e e_k² + r Δu_k². With P the solution of the discrete algebraic Riccati equation of
(Ã, B̃, diag(q_e, 0, 0, 0), r)::

    Δu_k = −G_i e_k − G_x (x_k − x_{k−1}) − Σ_{j=1}^{N} G_d(j) (p_ref(k + j) − p_ref(k + j − 1))

    K = (r + B̃ᵀ P B̃)⁻¹ B̃ᵀ P Ã = (G_i, G_x),   A_c = Ã − B̃ K,
    G_d(1) = −G_i,  G_d(j) = (r + B̃ᵀ P B̃)⁻¹ B̃ᵀ X_{j−1},  X_1 = −A_cᵀ P Ĩ,  X_j = A_cᵀ X_{j−1},

Ĩ = (1, 0, 0, 0), u_k = u_{k−1} + Δu_k: the law in increments, from a system at rest
before k = 0 (u_{−1} = 0, x_{−1} = x_0, p_ref(−1) = p_ref(0)). Its sum over k, the
position form of Kajita's paper, needs a constant Σ_j G_d(j) p_ref(j − 1) besides, which
is not 0 when the reference changes within the first horizon (the walk's does).
The references past the end of the given one are held at its last value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

#: Weights of Kajita's paper: ZMP error 1, jerk increment 1e-6 (SI units).
ZMP_ERROR_WEIGHT = 1.0
JERK_WEIGHT = 1e-6
#: Preview horizon (s): the gains G_d(j) have vanished well before it (≈ 2 time constants
#: of the pendulum per 0.4 s for a 0.8 m COM).
PREVIEW_HORIZON = 1.6


def lipm_matrices(dt: float, height: float, gravity: float):
    """(A (3, 3), B (3,), C (3,)) of the cart-table model (module docstring)."""
    for argname, value in (("dt", dt), ("height", height), ("gravity", gravity)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)
                and value > 0):
            raise ValueError(f"{argname} must be a positive number, got {value!r}")
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt ** 3 / 6, dt * dt / 2, dt])
    C = np.array([1.0, 0.0, -height / gravity])
    return A, B, C


@dataclass(frozen=True)
class PreviewGains:
    """The gains of the preview servo (module docstring) and the model they are for.

    ``integral``: G_i; ``state``: G_x (3,); ``preview``: G_d(1..N) (N,); ``riccati``: P (4, 4).
    """

    dt: float
    height: float
    gravity: float
    integral: float
    state: np.ndarray
    preview: np.ndarray
    riccati: np.ndarray

    @property
    def matrices(self):
        return lipm_matrices(self.dt, self.height, self.gravity)


def augmented_system(dt: float, height: float, gravity: float):
    """(Ã (4, 4), B̃ (4, 1)) of the preview servo: the state (Σe, c, ċ, c̈)."""
    A, B, C = lipm_matrices(dt, height, gravity)
    A_aug = np.zeros((4, 4))
    A_aug[0, 0] = 1.0
    A_aug[0, 1:] = C @ A
    A_aug[1:, 1:] = A
    B_aug = np.concatenate(([C @ B], B))[:, None]
    return A_aug, B_aug


def preview_gains(dt: float, height: float, gravity: float = 9.81,
                  horizon: float = PREVIEW_HORIZON, error_weight: float = ZMP_ERROR_WEIGHT,
                  jerk_weight: float = JERK_WEIGHT) -> PreviewGains:
    """The preview gains for sampling period ``dt`` (s), COM height ``height`` (m) and
    ``gravity`` (m/s²), previewing ``horizon`` s (module docstring; P from
    ``scipy.linalg.solve_discrete_are``)."""
    for argname, value in (("horizon", horizon), ("error_weight", error_weight),
                           ("jerk_weight", jerk_weight)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)
                and value > 0):
            raise ValueError(f"{argname} must be a positive number, got {value!r}")
    A_aug, B_aug = augmented_system(dt, height, gravity)
    Q = np.diag([error_weight, 0.0, 0.0, 0.0])
    R = np.array([[jerk_weight]])
    P = solve_discrete_are(A_aug, B_aug, Q, R)
    scale = 1.0 / (jerk_weight + (B_aug.T @ P @ B_aug).item())
    K = scale * (B_aug.T @ P @ A_aug).ravel()
    closed = A_aug - B_aug @ K[None, :]
    n_preview = max(1, round(horizon / dt))
    preview = np.empty(n_preview)
    preview[0] = -K[0]
    X = -closed.T @ P[:, 0]
    for j in range(1, n_preview):
        preview[j] = scale * (B_aug[:, 0] @ X)
        X = closed.T @ X
    return PreviewGains(float(dt), float(height), float(gravity), float(K[0]), K[1:].copy(),
                        preview, P)


def preview_trajectory(zmp_reference, gains: PreviewGains, initial) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    """Run the preview servo along a sampled ZMP reference.

    Args:
        zmp_reference: (n,) or (n, d) reference p_ref at the times k T, k = 0..n−1 (one
            column per horizontal axis).
        gains: :func:`preview_gains`.
        initial: (d,) COM position at k = 0 (at rest) or (3, d) (c, ċ, c̈), the state
            held before k = 0.

    Returns:
        (states (n, 3, d): (c, ċ, c̈) at k T, zmp (n, d): C x_k, the model's ZMP).
    """
    reference = np.asarray(zmp_reference, dtype=float)
    squeeze = reference.ndim == 1
    if squeeze:
        reference = reference[:, None]
    if reference.ndim != 2 or reference.shape[0] < 1 or not np.isfinite(reference).all():
        raise ValueError(f"zmp_reference must be a finite (n,) or (n, d) array, got shape "
                         f"{reference.shape}")
    n, d = reference.shape
    state = np.asarray(initial, dtype=float)
    if state.shape == (d,):
        state = np.vstack([state, np.zeros((2, d))])
    if state.shape != (3, d) or not np.isfinite(state).all():
        raise ValueError(f"initial has shape {np.shape(initial)}, expected ({d},) or (3, {d})")
    A, B, C = gains.matrices
    n_preview = gains.preview.shape[0]
    padded = np.vstack([reference, np.repeat(reference[-1:], n_preview, axis=0)])
    states = np.empty((n, 3, d))
    zmp = np.empty((n, d))
    increments = np.diff(np.vstack([reference[:1], padded]), axis=0)  # Δp_ref(k), k = 0..
    u, previous = np.zeros(d), state.copy()
    for k in range(n):
        states[k] = state
        zmp[k] = C @ state
        u = u - (gains.integral * (zmp[k] - reference[k]) + gains.state @ (state - previous)
                 + gains.preview @ increments[k + 1:k + 1 + n_preview])
        previous = state
        state = A @ state + np.outer(B, u)
    if squeeze:
        return states[:, :, 0], zmp[:, 0]
    return states, zmp
