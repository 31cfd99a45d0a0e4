"""Property-based tests of Controller.step (issue 8): random states within the joint
limits and random feasible references never raise, never return NaN, and keep the
priority invariant (removing the lowest level changes none of the levels above)."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynstack
from dynstack import Contact, Controller
from dynstack.tasks import ComTask, DampingTask, JointLimits, SE3Task

ROBOT = dynstack.load_robot("talos")


def build(seed: int, n_feet: int, formulation: str, with_damping: bool = True):
    rng = np.random.default_rng(seed)
    robot = ROBOT
    q = robot.q_ref.copy()
    base = robot.nq - robot.na
    span = robot.upper_position_limit - robot.lower_position_limit
    q[base:] = np.clip(q[base:] + 0.1 * span * rng.uniform(-1, 1, robot.na),
                       robot.lower_position_limit, robot.upper_position_limit)
    v = 0.3 * rng.standard_normal(robot.nv)
    robot.update(q, v)
    controller = Controller(robot, formulation=formulation)
    for surface in ("left_sole", "right_sole")[:n_feet]:
        controller.add_contact(Contact.from_surface(robot, surface))
    controller.push_level("joint_limits", JointLimits(robot, dt=0.001))
    for side in ("right_hand", "left_hand"):
        frame = robot.frames[side]
        placement = robot.placement(frame).copy()
        placement.translation = placement.translation + 0.1 * rng.uniform(-1, 1, 3)
        controller.push_level(side, SE3Task(robot, frame, reference=placement, kp=rng.uniform(1, 100)))
    controller.push_level("com", ComTask(robot, reference=robot.com + 0.03 * rng.uniform(-1, 1, 3)))
    if with_damping:
        controller.push_level("damping", DampingTask(robot, kd=rng.uniform(0.1, 10)))
    return controller, q, v


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), n_feet=st.integers(0, 2), formulation=st.sampled_from(["red", "hqp"]))
def test_random_states_give_finite_commands_and_keep_priorities(seed, n_feet, formulation):
    full, q, v = build(seed, n_feet, formulation)
    command = full.step(q, v, 0.0)
    assert np.isfinite(command.qdd).all() and np.isfinite(command.tau).all()
    assert all(np.isfinite(f).all() for f in command.forces.values())
    truncated, _, _ = build(seed, n_feet, formulation, with_damping=False)
    reference = truncated.step(q, v, 0.0)
    for kept, other in zip(reference.levels, command.levels):
        assert kept.name == other.name
        assert abs(other.norm - kept.norm) <= 1e-6 * (1 + kept.norm)
