"""Trajectory helpers: boundary conditions, continuity, derivatives."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack.tasks.trajectories import Constant, MinJerk, MinJerkSE3

TIMES = [0.0, 1.0, 2.5]
KEYFRAMES = np.array([[0.0, 1.0], [1.0, -1.0], [3.0, 0.5]])


def test_constant():
    value, velocity, acceleration = Constant([1.0, 2.0]).sample(3.0)
    np.testing.assert_array_equal(value, [1.0, 2.0])
    assert not velocity.any() and not acceleration.any()
    placement, velocity, _ = Constant(pin.SE3.Identity()).sample(0.0)
    assert isinstance(placement, pin.SE3) and velocity.shape == (6,)
    with pytest.raises(ValueError, match="value"):
        Constant([np.nan])


def test_min_jerk_boundary_conditions_and_hold():
    trajectory = MinJerk(TIMES, KEYFRAMES)
    for time, keyframe in zip(TIMES, KEYFRAMES):
        value, velocity, acceleration = trajectory.sample(time)
        np.testing.assert_allclose(value, keyframe, atol=1e-12)
        np.testing.assert_allclose(velocity, 0.0, atol=1e-12)
        np.testing.assert_allclose(acceleration, 0.0, atol=1e-12)
    np.testing.assert_array_equal(trajectory.sample(-1.0)[0], KEYFRAMES[0])
    np.testing.assert_array_equal(trajectory.sample(10.0)[0], KEYFRAMES[-1])
    midpoint = trajectory.sample(0.5)[0]
    np.testing.assert_allclose(midpoint, KEYFRAMES[:2].mean(axis=0), atol=1e-12)


def test_min_jerk_derivatives_and_continuity():
    trajectory = MinJerk(TIMES, KEYFRAMES)
    step = 1e-6
    for time in np.linspace(0.01, 2.49, 37):
        value, velocity, acceleration = trajectory.sample(time)
        after, before = trajectory.sample(time + step), trajectory.sample(time - step)
        np.testing.assert_allclose((after[0] - before[0]) / (2 * step), velocity, atol=1e-6)
        np.testing.assert_allclose((after[1] - before[1]) / (2 * step), acceleration, atol=1e-5)
    for time in TIMES[1:-1]:
        left, right = trajectory.sample(time - 1e-9), trajectory.sample(time + 1e-9)
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-6)


def test_min_jerk_se3_geodesic_and_derivatives():
    start = pin.SE3(pin.exp3(np.array([0.1, 0.2, 0.3])), np.array([0.0, 0.1, 0.2]))
    middle = pin.SE3(pin.exp3(np.array([-0.5, 0.4, 1.2])), np.array([0.3, -0.1, 0.5]))
    end = pin.SE3(pin.exp3(np.array([0.0, 0.0, -1.0])), np.array([0.1, 0.1, 0.1]))
    trajectory = MinJerkSE3(TIMES, [start, middle, end])
    for time, placement in zip(TIMES, (start, middle, end)):
        sampled, velocity, acceleration = trajectory.sample(time)
        assert sampled.isApprox(placement, 1e-10)
        np.testing.assert_allclose(velocity, 0.0, atol=1e-12)
    halfway = trajectory.sample(0.5)[0]
    geodesic = pin.exp3(0.5 * pin.log3(middle.rotation @ start.rotation.T)) @ start.rotation
    np.testing.assert_allclose(halfway.rotation, geodesic, atol=1e-12)
    step = 1e-6
    for time in np.linspace(0.05, 2.45, 17):
        placement, velocity, acceleration = trajectory.sample(time)
        after, before = trajectory.sample(time + step), trajectory.sample(time - step)
        linear = (after[0].translation - before[0].translation) / (2 * step)
        angular = pin.log3(after[0].rotation @ before[0].rotation.T) / (2 * step)
        np.testing.assert_allclose(np.concatenate((linear, angular)), velocity, atol=1e-6)
        np.testing.assert_allclose((after[1] - before[1]) / (2 * step), acceleration, atol=1e-5)


@pytest.mark.parametrize(
    "times, message",
    [
        ([0.0, 0.0, 1.0], "strictly increasing"),
        ([0.0, 2.0, 1.0], "strictly increasing"),
        ([0.0, 1.0], "times"),
        ([0.0, np.nan, 1.0], "times"),
    ],
)
def test_bad_times(times, message):
    with pytest.raises(ValueError, match=message):
        MinJerk(times, KEYFRAMES)


def test_bad_keyframes():
    with pytest.raises(ValueError, match="keyframes"):
        MinJerk(TIMES, [[0.0], [np.nan], [1.0]])
    with pytest.raises(ValueError, match="placements"):
        MinJerkSE3([0.0, 1.0], [pin.SE3.Identity(), np.eye(4)])
