"""JointLimits and TorqueLimits bounds."""

from __future__ import annotations

import numpy as np
import pytest
from shared_references import assert_close, random_state

from dynstack.tasks import JointLimits, TorqueLimits
from dynstack.tasks.joint_limits import DEFAULT_HORIZON_STEPS


def test_bounds_far_from_the_limits_are_the_horizon_prediction(robot):
    dt = 0.002
    limits = JointLimits(robot, dt)
    assert limits.horizon == DEFAULT_HORIZON_STEPS * dt
    middle = 0.5 * (limits.lower_position + limits.upper_position)
    v = np.full(len(limits.joints), 0.01)
    lower, upper = limits.bounds(middle, v)
    h = limits.horizon
    expected_lower = np.maximum(
        2 * (limits.lower_position - middle - v * h) / h**2, (-limits.velocity_limit - v) / dt
    )
    expected_upper = np.minimum(
        2 * (limits.upper_position - middle - v * h) / h**2, (limits.velocity_limit - v) / dt
    )
    assert_close(lower, expected_lower)
    assert_close(upper, expected_upper)


def test_rows_select_the_actuated_accelerations(robot):
    q, v = random_state(robot, np.random.default_rng(20))
    robot.update(q, v)
    limits = JointLimits(robot, 0.001, horizon=0.02)
    rows = limits.compute(robot, {}, 0.0)
    assert rows.E_qdd.shape == (robot.na, robot.nv)
    assert_close(rows.E_qdd[:, robot.nv - robot.na :], np.eye(robot.na))
    lower, upper = limits.bounds(q[robot.nq - robot.na :], v[robot.nv - robot.na :])
    assert_close(rows.lower, lower)
    assert_close(rows.upper, upper)
    assert (rows.lower < rows.upper).all()


def test_outside_or_too_fast_gives_a_consistent_interval(robot):
    limits = JointLimits(robot, 0.001)
    n = len(limits.joints)
    rng = np.random.default_rng(21)
    span = limits.upper_position - limits.lower_position
    q = limits.lower_position + span * rng.uniform(-0.5, 1.5, (200, n))
    v = limits.velocity_limit * rng.uniform(-3.0, 3.0, (200, n))
    for q_row, v_row in zip(q, v):
        lower, upper = limits.bounds(q_row, v_row)
        assert (lower <= upper).all()
    beyond = limits.upper_position + 0.1
    lower, upper = limits.bounds(beyond, np.zeros(n))
    assert (upper < 0).all(), "beyond the upper limit the joint must be sent back"


def test_the_most_aggressive_admissible_motion_respects_the_limits(robot):
    """Pushing every joint at full speed into its limit: no overshoot, |v| <= v_max."""
    dt = 0.001
    limits = JointLimits(robot, dt)
    for towards_upper in (True, False):
        limit = limits.upper_position if towards_upper else limits.lower_position
        sign = 1.0 if towards_upper else -1.0
        q = limit - sign * 0.3
        v = sign * limits.velocity_limit
        worst = -np.inf
        for _ in range(1000):
            lower, upper = limits.bounds(q, v)
            v = v + dt * (upper if towards_upper else lower)
            q = q + dt * v
            worst = max(worst, np.max(sign * (q - limit)))
            assert (np.abs(v) <= limits.velocity_limit * (1 + 1e-9)).all()
        assert worst <= 1e-9, f"overshoot of {worst:.3g} rad"


def test_joint_limits_bad_inputs(robot):
    with pytest.raises(ValueError, match="dt"):
        JointLimits(robot, 0.0)
    with pytest.raises(ValueError, match="horizon"):
        JointLimits(robot, 0.01, horizon=0.001)
    with pytest.raises(ValueError, match="joints"):
        JointLimits(robot, 0.01, joints=["not_a_joint"])


def test_torque_limits_are_the_effort_limits(robot):
    rows = TorqueLimits(robot).compute(robot, {}, 0.0)
    assert rows.E_qdd is None and rows.E_f is None
    assert_close(rows.E_tau, np.eye(robot.na))
    effort = np.where(robot.effort_limit > 0, robot.effort_limit, np.inf)
    np.testing.assert_array_equal(rows.upper, effort)
    np.testing.assert_array_equal(rows.lower, -effort)
    np.testing.assert_array_equal(
        TorqueLimits(robot, scale=0.5).compute(robot, {}, 0.0).upper, 0.5 * effort
    )
    with pytest.raises(ValueError, match="scale"):
        TorqueLimits(robot, scale=-1.0)


def test_a_joint_resting_on_its_limit_is_stopped_not_thrown_back(robot):
    """Almost at a limit (d → 0) with a small velocity towards it, −v² / (2 d) would ask
    an unbounded deceleration; the bound stops the joint within one step (|q̈| <= |v|/dt)
    and no closer than that, so that v + q̈ dt is 0, not a reversal."""
    dt = 0.001
    limits = JointLimits(robot, dt)
    n = len(limits.joints)
    finite = np.isfinite(limits.upper_position) & np.isfinite(limits.lower_position)
    for distance in (1e-12, 1e-9, 1e-7):
        speed = 1e-3 * np.ones(n)
        lower, upper = limits.bounds(limits.upper_position - distance, speed)
        stop = -speed / dt
        np.testing.assert_allclose(upper[finite], stop[finite], rtol=1e-9)
        assert (lower[finite] <= upper[finite]).all()
        lower, upper = limits.bounds(limits.lower_position + distance, -speed)
        np.testing.assert_allclose(lower[finite], -stop[finite], rtol=1e-9)
    # farther from the limit the braking bound −v² / (2 d) is unchanged
    distance, speed = 0.01, np.full(n, 2.0)
    _, upper = limits.bounds(limits.upper_position - distance, speed)
    braking = -speed**2 / (2 * distance)
    velocity_floor = (-limits.velocity_limit - speed) / dt
    velocity_ceiling = (limits.velocity_limit - speed) / dt
    expected = np.minimum(np.maximum(braking, velocity_floor), velocity_ceiling)
    np.testing.assert_allclose(upper[finite], expected[finite], rtol=1e-12)
