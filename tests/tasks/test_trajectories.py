"""Trajectory helpers: boundary conditions, continuity, derivatives."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack.tasks.trajectories import Constant, MinJerk, MinJerkSE3, Sampled, SampledSE3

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


# -- sampled references -------------------------------------------------------------------

SAMPLE_TIMES = np.linspace(0.0, 2.0, 41)


def _spinning(t):
    """A placement whose rotation turns 4 rad about a moving axis (beyond π: unwrapping)."""
    rotation = pin.exp3(np.array([0.3 * np.sin(t), 2.0 * t, 0.5 * t]))
    return pin.SE3(rotation, np.array([t, t * t, np.cos(t)]))


def test_sampled_is_exact_on_cubic_data():
    """Not-a-knot cubic splines reproduce a cubic, and its derivatives, exactly."""
    values = np.c_[SAMPLE_TIMES**3 - SAMPLE_TIMES, 2.0 * SAMPLE_TIMES**2]
    trajectory = Sampled(SAMPLE_TIMES, values)
    for t in (0.013, 0.73, 1.999):
        value, velocity, acceleration = trajectory.sample(t)
        np.testing.assert_allclose(value, [t**3 - t, 2.0 * t * t], atol=1e-12)
        np.testing.assert_allclose(velocity, [3.0 * t * t - 1.0, 4.0 * t], atol=1e-10)
        np.testing.assert_allclose(acceleration, [6.0 * t, 4.0], atol=1e-9)
    scalar = Sampled(SAMPLE_TIMES, SAMPLE_TIMES**2).sample(0.5)
    assert isinstance(scalar[0], float) and scalar == pytest.approx((0.25, 1.0, 2.0))


def test_sampled_holds_its_ends_and_is_c2():
    trajectory = Sampled(SAMPLE_TIMES, np.c_[np.sin(3 * SAMPLE_TIMES), np.cos(SAMPLE_TIMES)])
    first, last = trajectory.sample(-1.0), trajectory.sample(5.0)
    np.testing.assert_array_equal(first[0], trajectory.values[0])
    np.testing.assert_array_equal(last[0], trajectory.values[-1])
    assert not first[1].any() and not last[2].any()
    for t in SAMPLE_TIMES[1:-1]:
        left, right = trajectory.sample(t - 1e-10), trajectory.sample(t + 1e-10)
        for a, b in zip(left, right):
            np.testing.assert_allclose(a, b, atol=1e-7)
    step = 1e-6
    for t in np.linspace(0.01, 1.99, 23):
        _, velocity, acceleration = trajectory.sample(t)
        after, before = trajectory.sample(t + step), trajectory.sample(t - step)
        np.testing.assert_allclose((after[0] - before[0]) / (2 * step), velocity, atol=1e-7)
        np.testing.assert_allclose((after[1] - before[1]) / (2 * step), acceleration, atol=1e-6)


def test_sampled_se3_passes_through_samples_with_consistent_derivatives():
    placements = [_spinning(t) for t in SAMPLE_TIMES]
    trajectory = SampledSE3(SAMPLE_TIMES, placements)
    for t, placement in zip(SAMPLE_TIMES, placements):
        assert trajectory.sample(t)[0].isApprox(placement, 1e-10)
    step = 1e-6
    for t in np.linspace(0.01, 1.99, 23):
        placement, velocity, acceleration = trajectory.sample(t)
        np.testing.assert_allclose(placement.rotation @ placement.rotation.T, np.eye(3),
                                   atol=1e-12)
        after, before = trajectory.sample(t + step), trajectory.sample(t - step)
        linear = (after[0].translation - before[0].translation) / (2 * step)
        angular = pin.log3(after[0].rotation @ before[0].rotation.T) / (2 * step)
        np.testing.assert_allclose(np.concatenate((linear, angular)), velocity, atol=1e-7)
        np.testing.assert_allclose((after[1] - before[1]) / (2 * step), acceleration, atol=1e-6)
        homogeneous, motion = trajectory.sample_homogeneous(t)
        np.testing.assert_array_equal(homogeneous, placement.homogeneous)
        np.testing.assert_array_equal(motion, [velocity, acceleration])
    for t in SAMPLE_TIMES[1:-1]:  # C2: the angular acceleration is continuous at the samples
        left, right = trajectory.sample(t - 1e-10), trajectory.sample(t + 1e-10)
        np.testing.assert_allclose(left[2], right[2], atol=1e-6)


def test_sampled_se3_constant_twist_closed_form():
    """R(t) = exp3(ω t) R0, p(t) = p0 + u t: the spline gives ω, 0, u, 0 exactly (from a
    start far from the identity, through 3.6 rad)."""
    omega, u = np.array([0.4, -1.2, 1.0]), np.array([0.1, 0.0, -0.3])
    start = pin.SE3(pin.exp3(np.array([2.0, 1.0, -0.5])), np.array([0.2, 0.3, 0.4]))
    placements = [pin.SE3(pin.exp3(omega * t) @ start.rotation, start.translation + u * t)
                  for t in SAMPLE_TIMES]
    trajectory = SampledSE3(SAMPLE_TIMES, placements)
    for t in (0.111, 1.0, 1.77):
        placement, velocity, acceleration = trajectory.sample(t)
        np.testing.assert_allclose(placement.rotation, pin.exp3(omega * t) @ start.rotation,
                                   atol=1e-10)
        np.testing.assert_allclose(velocity, np.concatenate((u, omega)), atol=1e-9)
        np.testing.assert_allclose(acceleration, 0.0, atol=1e-8)


def test_sampled_files_csv_and_npz(tmp_path):
    placements = [_spinning(t) for t in SAMPLE_TIMES]
    xyzquat = np.array([pin.SE3ToXYZQUAT(p) for p in placements])
    csv = tmp_path / "hand.csv"
    header = "t,x,y,z,qx,qy,qz,qw,extra"
    np.savetxt(csv, np.c_[SAMPLE_TIMES, xyzquat, SAMPLE_TIMES], delimiter=",", header=header,
               comments="")
    npz = tmp_path / "hand.npz"
    np.savez(npz, t=SAMPLE_TIMES, pose=xyzquat, H=np.array([p.homogeneous for p in placements]))
    reference = SampledSE3(SAMPLE_TIMES, placements)
    for loaded in (SampledSE3.load(csv), SampledSE3.load(npz, key="pose"),
                   SampledSE3.load(npz, key="H")):
        for t in (0.3, 1.234):
            expected, got = reference.sample(t), loaded.sample(t)
            assert got[0].isApprox(expected[0], 1e-9)
            np.testing.assert_allclose(got[1], expected[1], atol=1e-8)
    vector = Sampled.load(csv, columns=["x", "extra"])
    np.testing.assert_allclose(vector.sample(0.7)[0], [0.7, 0.7], atol=1e-12)
    assert Sampled.load(npz, key="pose", columns=slice(0, 3)).sample(0.5)[0] == pytest.approx(
        placements[10].translation)
    with pytest.raises(ValueError, match="no column"):
        Sampled.load(csv, columns=["nope"])
    with pytest.raises(ValueError, match="key="):
        Sampled.load(npz)


@pytest.mark.parametrize("times, message", [
    ([0.0, 1.0, 1.0], "strictly increasing"),
    ([0.0], "n >= 2"),
    ([0.0, np.nan, 2.0], "NaN"),
])
def test_sampled_rejects_bad_times(times, message):
    with pytest.raises(ValueError, match=message):
        Sampled(times, np.zeros((len(times), 2)))
    with pytest.raises(ValueError, match=message):
        SampledSE3(times, [pin.SE3.Identity()] * len(times))


def test_sampled_rejects_bad_values():
    with pytest.raises(ValueError, match="one row per time"):
        Sampled([0.0, 1.0, 2.0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="NaN"):
        Sampled([0.0, 1.0], [[0.0], [np.nan]])
    with pytest.raises(ValueError, match="pin.SE3"):
        SampledSE3([0.0, 1.0], [pin.SE3.Identity(), np.eye(4)])
