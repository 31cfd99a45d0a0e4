"""Helpers shared by the test packages: random robot states, a scaled comparison and the
sole contacts of a standing robot."""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def random_state(robot, rng, joint_noise=0.3, velocity_noise=0.7):
    """q near the reference posture (joints within limits, random base), random v."""
    q = robot.q_ref.copy()
    nq_base = robot.nq - robot.na
    joints = q[nq_base:] + joint_noise * rng.standard_normal(robot.na)
    q[nq_base:] = np.clip(
        joints, robot.lower_position_limit + 1e-3, robot.upper_position_limit - 1e-3
    )
    if robot.has_free_flyer:
        base = pin.SE3(pin.exp3(0.3 * rng.standard_normal(3)), q[:3] + 0.1 * rng.standard_normal(3))
        q[:7] = pin.SE3ToXYZQUAT(base)
    v = velocity_noise * rng.standard_normal(robot.nv)
    return q, v


def assert_close(actual, expected, rtol=1e-4, atol=1e-6, what=""):
    actual, expected = np.asarray(actual), np.asarray(expected)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    scale = max(np.abs(expected).max(initial=0.0), 1.0)
    error = np.abs(actual - expected).max(initial=0.0)
    assert error <= atol + rtol * scale, f"{what}: max error {error:.3g} (scale {scale:.3g})"


def standing_soles(robot):
    """The robot updated at its reference posture, at rest, and a contact on each sole
    (name -> Contact, made there)."""
    from dynstack.contacts import Contact

    robot.update(robot.q_ref, np.zeros(robot.nv))
    return {name: Contact.from_surface(robot, name) for name in ("left_sole", "right_sole")}
