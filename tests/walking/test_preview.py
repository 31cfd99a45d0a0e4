"""ZMP preview control against independent computations: the Riccati equation iterated,
the preview gains as the LQ gains of the system augmented with the previewed
reference, and the ZMP of the resulting COM computed by finite differences."""

import numpy as np
import pytest

from dynstack.walking.preview import (
    augmented_system,
    lipm_matrices,
    preview_gains,
    preview_trajectory,
)

HEIGHT, G = 0.85, 9.81


def iterated_riccati(A, B, Q, R, iterations=20000, tolerance=1e-13):
    """P of the DARE by the Riccati recursion from P = Q, and the LQ gain K."""
    P = Q.copy()
    for _ in range(iterations):
        gain = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
        nxt = Q + A.T @ P @ A - A.T @ P @ B @ gain
        if np.abs(nxt - P).max() <= tolerance * max(1.0, np.abs(P).max()):
            P = nxt
            break
        P = nxt
    return P, np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)


def test_gains_match_the_iterated_riccati_recursion():
    dt = 0.01
    gains = preview_gains(dt, HEIGHT, G)
    A, B = augmented_system(dt, HEIGHT, G)
    P, K = iterated_riccati(A, B, np.diag([1.0, 0, 0, 0]), np.array([[1e-6]]))
    np.testing.assert_allclose(gains.riccati, P, rtol=1e-6, atol=1e-9 * np.abs(P).max())
    np.testing.assert_allclose(gains.integral, K[0, 0], rtol=1e-6)
    np.testing.assert_allclose(gains.state, K[0, 1:], rtol=1e-6)


def test_preview_gains_are_the_lq_gains_of_the_system_with_the_previewed_reference():
    """With the N previewed increments d_{k+j} = −Δp_ref(k+j) as a shift register in the
    state, the LQ gain on the register is −G_d(1..N)."""
    dt, horizon = 0.02, 0.6
    gains = preview_gains(dt, HEIGHT, G, horizon=horizon)
    n = gains.preview.shape[0]
    A, B = augmented_system(dt, HEIGHT, G)
    big_A = np.zeros((4 + n, 4 + n))
    big_A[:4, :4] = A
    big_A[0, 4] = 1.0  # d_{k+1} enters the error integral
    big_A[4:-1, 5:] = np.eye(n - 1)  # the register shifts
    big_B = np.vstack([B, np.zeros((n, 1))])
    Q = np.zeros((4 + n, 4 + n))
    Q[0, 0] = 1.0
    _, K = iterated_riccati(big_A, big_B, Q, np.array([[1e-6]]))
    np.testing.assert_allclose(gains.preview, -K[0, 4:], rtol=1e-5,
                               atol=1e-7 * np.abs(gains.preview).max())


def test_com_converges_to_a_constant_zmp_and_the_zmp_follows_the_reference():
    dt = 0.005
    gains = preview_gains(dt, HEIGHT, G)
    t = np.arange(0.0, 8.0, dt)
    # rest, a ramp of 0.1 m over 0.2 s at t = 2 s, then constant
    reference = np.interp(t, [0.0, 2.0, 2.2, 8.0], [0.0, 0.0, 0.1, 0.1])
    states, zmp = preview_trajectory(reference, gains, np.array([0.0]))
    com = states[:, 0]
    assert abs(com[-1] - 0.1) < 1e-4 and abs(states[-1, 1]) < 1e-4
    # the ZMP of the COM trajectory, c − z_c/g c̈ with c̈ by central differences (their
    # error is O(dt · jerk steps): 0.1 mm here)
    acceleration = (com[2:] - 2 * com[1:-1] + com[:-2]) / dt ** 2
    measured = com[1:-1] - HEIGHT / G * acceleration
    np.testing.assert_allclose(measured, zmp[1:-1], atol=3e-4)
    assert np.abs(measured - reference[1:-1]).max() < 0.01
    # before the ramp the COM anticipates it, and the ZMP stays near its reference
    assert com[int(1.9 / dt)] > 0.005 and abs(zmp[int(1.0 / dt)]) < 1e-3


def test_a_reference_that_moves_within_the_first_horizon_is_tracked_from_the_start():
    """The walk's case: the COM at rest on a non-zero ZMP reference that changes 0.5 s
    later (a position-form servo without its constant jumps there)."""
    dt = 0.005
    gains = preview_gains(dt, HEIGHT, G)
    t = np.arange(0.0, 5.0, dt)
    reference = np.interp(t, [0.0, 0.5, 0.7, 5.0], [0.05, 0.05, 0.15, 0.15])
    states, zmp = preview_trajectory(reference, gains, np.array([0.05]))
    # the ZMP steps back to push the COM ahead of the ramp it sees 0.5 s away (2.7 cm);
    # the position-form law without its constant sent it 27 cm away (c̈ ≈ 3 m/s²)
    assert np.abs(zmp - reference).max() < 0.03
    assert np.abs(states[:, 2]).max() < 1.0  # m/s²
    assert abs(states[-1, 0] - 0.15) < 1e-4


def test_model_matrices_integrate_constant_jerk_exactly():
    dt = 0.01
    A, B, C = lipm_matrices(dt, HEIGHT, G)
    x = np.array([0.1, 0.2, 0.3])
    jerk = 1.5
    expected = [0.1 + 0.2 * dt + 0.3 * dt ** 2 / 2 + jerk * dt ** 3 / 6,
                0.2 + 0.3 * dt + jerk * dt ** 2 / 2, 0.3 + jerk * dt]
    np.testing.assert_allclose(A @ x + B * jerk, expected, rtol=1e-12)
    assert C @ x == pytest.approx(0.1 - HEIGHT / G * 0.3)


@pytest.mark.parametrize("kwargs, culprit", [
    ({"dt": 0.0, "height": HEIGHT}, "dt"), ({"dt": 0.01, "height": -1.0}, "height"),
    ({"dt": 0.01, "height": HEIGHT, "horizon": 0.0}, "horizon"),
])
def test_bad_input_names_the_culprit(kwargs, culprit):
    with pytest.raises(ValueError, match=culprit):
        preview_gains(**kwargs)


def test_bad_reference_and_initial_state():
    gains = preview_gains(0.01, HEIGHT, G)
    with pytest.raises(ValueError, match="zmp_reference"):
        preview_trajectory(np.array([0.0, np.nan]), gains, np.zeros(1))
    with pytest.raises(ValueError, match="initial"):
        preview_trajectory(np.zeros((5, 2)), gains, np.zeros(3))
