"""`dynstack.robot`: the robot catalogue and the per-cycle cache every task reads.

    robot = load_robot("talos")
    robot.update(q, v)          # once per control cycle
    robot.A, robot.b, robot.J_com, robot.jacobian("left_sole_link"), ...

See ``docs/interfaces.md`` section 2 for the contract.
"""

from dynstack.robot.catalogue import (CATALOGUE, load_robot, package_dirs, robot_names,
                                      robots_folder, stand_on_ground)
from dynstack.robot.model import QUATERNION_NORM_TOLERANCE, ContactSurface, Robot

__all__ = ["CATALOGUE", "QUATERNION_NORM_TOLERANCE", "ContactSurface", "Robot", "load_robot",
           "package_dirs", "robot_names", "robots_folder", "stand_on_ground"]
