"""Cases of the formulation tests: robots at random states, Exp. A's 7-level stack."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from dynstack import Contact, Controller
from dynstack.tasks import ComTask, DampingTask, JointLimits, SE3Task

FEET = ("left_sole", "right_sole")


def random_state(robot, rng, joint_noise=0.05, velocity_noise=0.1):
    """A state near the reference posture: joints perturbed within their limits."""
    q = robot.q_ref.copy()
    nq_base = robot.nq - robot.na
    joints = q[nq_base:] + joint_noise * rng.standard_normal(robot.na)
    margin = 1e-3
    q[nq_base:] = np.clip(joints, robot.lower_position_limit + margin, robot.upper_position_limit - margin)
    v = velocity_noise * rng.standard_normal(robot.nv)
    return q, v


def offset_placement(placement: pin.SE3, rng, distance=0.05, angle=0.1) -> pin.SE3:
    """A reference a few centimetres and degrees away from ``placement``."""
    delta = pin.SE3(pin.exp3(angle * rng.standard_normal(3)), distance * rng.standard_normal(3))
    return pin.SE3(placement.rotation @ delta.rotation, placement.translation + delta.translation)


def seven_level_controller(robot, q, v, rng, feet=FEET, formulation="red", solver="active_set", **options):
    """Exp. A's stack: (40) ≺ joint limits ≺ right hand ≺ left hand ≺ COM ≺ waist ≺ damping."""
    robot.update(q, v)
    controller = Controller(robot, formulation=formulation, solver=solver, **options)
    for surface in feet:
        controller.add_contact(Contact.from_surface(robot, surface))
    frames = robot.frames
    hands = []
    for side in ("right_hand", "left_hand"):
        reference = offset_placement(robot.placement(frames[side]), rng)
        hands.append(SE3Task(robot, frames[side], reference=reference, kp=20.0, name=side))
    com = ComTask(robot, reference=robot.com + 0.02 * rng.standard_normal(3), kp=10.0)
    waist_reference = offset_placement(robot.placement(frames["waist"]), rng, distance=0.03)
    waist = SE3Task(robot, frames["waist"], reference=waist_reference, kp=10.0, name="waist")
    controller.push_level("joint_limits", JointLimits(robot, dt=0.001))
    controller.push_level("right_hand", hands[0])
    controller.push_level("left_hand", hands[1])
    controller.push_level("com", com)
    controller.push_level("waist", waist)
    controller.push_level("damping", DampingTask(robot, kd=2.0))
    return controller
