"""The stack of the self-collision checks: Talos standing, the right hand driven to the
chest frame's origin (inside the torso), with or without the avoidance level first."""

from __future__ import annotations

import pinocchio as pin

from dynstack import Contact, Controller
from dynstack.tasks import ComTask, PostureTask, SE3Task, SelfCollisionAvoidance


def hand_into_torso(robot, avoid: bool, dt: float, geometry=None):
    """(controller, avoidance): both soles in contact, [self_collision ≺] COM ≺ the right
    hand's position at the chest frame's origin ≺ posture; the avoidance keeps the right
    gripper 4 cm from the torso (influence 25 cm), on ``geometry`` if given."""
    controller = Controller(robot)
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, surface))
    hand, chest = robot.frames["right_hand"], robot.frames["chest"]
    avoidance = SelfCollisionAvoidance(robot, [(hand, chest)], margin=0.04, influence=0.25,
                                       dt=dt, geometry_model=geometry)
    if avoid:
        controller.push_level("self_collision", avoidance)
    controller.push_level("com", ComTask(robot, kp=20.0))
    inside = pin.SE3(robot.placement(hand).rotation, robot.placement(chest).translation)
    controller.push_level("hand", SE3Task(robot, hand, inside, kp=30.0, mask=(1, 1, 1, 0, 0, 0)))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=1.0))
    return controller, avoidance
