"""Random robot states shared by the robot tests."""

import numpy as np


def random_state(robot, rng, position_spread=0.5, velocity_spread=1.0):
    """A random (q, v): joints uniform within their limits, base within a box around the
    origin with a random unit quaternion, v normal."""
    lower = np.array(robot.model.lowerPositionLimit)
    upper = np.array(robot.model.upperPositionLimit)
    q = rng.uniform(np.maximum(lower, -np.pi), np.minimum(upper, np.pi))
    if robot.has_free_flyer:
        q[:3] = rng.uniform(-position_spread, position_spread, 3)
        quaternion = rng.normal(size=4)
        q[3:7] = quaternion / np.linalg.norm(quaternion)
    v = velocity_spread * rng.normal(size=robot.nv)
    return q, v
