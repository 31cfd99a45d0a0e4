"""Ill-conditioned and singular contact configurations (paper Sec. II-C.3 and IV-C).

The paper reports that with three contacts and nearly parallel feet, the explicit HQP
(whose solver threshold is fixed by its precision) returned impossible forces (1e7 N)
while RED, which cuts the ill-conditioned directions with its explicit
``rank_threshold`` before the solver, stayed consistent. Both cases are built on Talos:

* triple contact: both feet flat and parallel plus the left hand pressing on a table;
* singular: knees fully stretched (at their limit) and the left arm fully extended.

RED's forces must stay below 3 × the robot's weight. The explicit HQP's figures are
recorded (printed); a blow-up there is the documented behaviour of that formulation.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynstack import Contact
from dynstack.robot.catalogue import stand_on_ground

from formulation_cases import seven_level_controller

SOLES = ("left_sole_link", "right_sole_link")


def stretched_posture(robot):
    """Knees, hip and ankle pitch at 0 (straight legs), left elbow at 0 (straight arm)."""
    q = robot.q_ref.copy()
    nq_base = robot.nq - robot.na
    for i, name in enumerate(robot.actuated_joint_names):
        if name in ("leg_left_3_joint", "leg_left_4_joint", "leg_left_5_joint",
                    "leg_right_3_joint", "leg_right_4_joint", "leg_right_5_joint",
                    "arm_left_4_joint"):
            q[nq_base + i] = np.clip(0.0, robot.lower_position_limit[i], robot.upper_position_limit[i])
    return stand_on_ground(robot.model, q, SOLES)


def figures(robot, q, with_hand, formulation):
    v = np.zeros(robot.nv)
    controller = seven_level_controller(robot, q, v, np.random.default_rng(4), formulation=formulation)
    if with_hand:
        controller.add_contact(Contact.from_surface(robot, "left_hand", normal=(0.0, 0.0, 1.0)))
    command = controller.step(q, v, 0.0)
    assert np.isfinite(command.tau).all() and np.isfinite(command.qdd).all()
    max_force = max(np.linalg.norm(f, axis=1).max() for f in command.forces.values())
    return max_force, np.abs(command.qdd).max()


@pytest.mark.parametrize("case", ["triple_contact", "stretched"])
def test_red_forces_stay_consistent_where_the_explicit_hqp_may_not(robots, case):
    robot = robots("talos")
    q = robot.q_ref.copy() if case == "triple_contact" else stretched_posture(robot)
    with_hand = case == "triple_contact"
    weight = robot.mass * 9.81
    red_force, red_qdd = figures(robot, q, with_hand, "red")
    hqp_force, hqp_qdd = figures(robot, q, with_hand, "hqp")
    print(f"\n{case}: max point force RED {red_force:.1f} N, HQP {hqp_force:.3g} N "
          f"(weight {weight:.0f} N); max |qdd| RED {red_qdd:.2f}, HQP {hqp_qdd:.3g}")
    assert red_force <= 3 * weight
