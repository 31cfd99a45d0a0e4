"""The swing trajectory against finite differences and its closed-form end conditions."""

import numpy as np
import pinocchio as pin
import pytest

from dynstack.walking.swing import SwingTrajectory

START = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3), np.array([0.1, -0.085, 0.0]))
END = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, 0.3 + 0.25), np.array([0.5, -0.05, 0.001]))
LIFT, TOUCHDOWN, HEIGHT = 1.0, 1.8, 0.05


@pytest.fixture
def swing():
    return SwingTrajectory(START, END, LIFT, TOUCHDOWN, HEIGHT)


def test_velocity_and_acceleration_are_the_derivatives(swing):
    h = 1e-5
    for t in np.linspace(LIFT + 0.01, TOUCHDOWN - 0.01, 9):
        before, now, after = (swing.sample(t + d) for d in (-h, 0.0, h))
        np.testing.assert_allclose(now[1][:3], (after[0].translation - before[0].translation)
                                   / (2 * h), atol=1e-7)
        np.testing.assert_allclose(now[2][:3], (after[1][:3] - before[1][:3]) / (2 * h),
                                   atol=1e-5)
        omega = pin.log3(after[0].rotation @ before[0].rotation.T) / (2 * h)
        np.testing.assert_allclose(now[1][3:], omega, atol=1e-7)
        np.testing.assert_allclose(now[2][3:], (after[1][3:] - before[1][3:]) / (2 * h),
                                   atol=1e-5)


def test_ends_apex_and_touchdown_at_rest(swing):
    for t, placement in ((LIFT - 0.1, START), (LIFT, START), (TOUCHDOWN, END),
                         (TOUCHDOWN + 0.1, END)):
        sample, velocity, acceleration = swing.sample(t)
        np.testing.assert_allclose(sample.homogeneous, placement.homogeneous, atol=1e-12)
        np.testing.assert_allclose(velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(acceleration, 0.0, atol=1e-12)
    middle = swing.sample((LIFT + TOUCHDOWN) / 2)[0].translation
    np.testing.assert_allclose(middle[2], HEIGHT + 0.0005, atol=1e-12)
    # the vertical speed vanishes at touchdown (within 1 ms of it: below 1 mm/s)
    assert abs(swing.sample(TOUCHDOWN - 1e-3)[1][2]) < 1e-3


def test_the_sole_stays_level(swing):
    for t in np.linspace(LIFT, TOUCHDOWN, 7):
        rotation = swing.sample(t)[0].rotation
        np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)


def test_bad_input_names_the_culprit():
    tilted = pin.SE3(pin.rpy.rpyToMatrix(0.1, 0.0, 0.0), END.translation)
    with pytest.raises(ValueError, match="world z axis"):
        SwingTrajectory(START, tilted, LIFT, TOUCHDOWN, HEIGHT)
    with pytest.raises(ValueError, match="touchdown"):
        SwingTrajectory(START, END, LIFT, LIFT, HEIGHT)
    with pytest.raises(ValueError, match="height"):
        SwingTrajectory(START, END, LIFT, TOUCHDOWN, -0.01)
    with pytest.raises(ValueError, match="start"):
        SwingTrajectory(np.eye(4), END, LIFT, TOUCHDOWN, HEIGHT)
