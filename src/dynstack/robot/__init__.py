"""`dynstack.robot`: loading a robot, the catalogue, and the per-cycle cache every task reads.

    robot = load_robot("talos")                      # a catalogue name
    robot = load_robot("my_robot.urdf", frames={"left_foot": "l_sole",
                                                "right_foot": "r_sole"})
    robot = load_robot("my_robot.toml")              # the same keywords in a file
    robot.update(q, v)          # once per control cycle
    robot.A, robot.b, robot.J_com, robot.jacobian("left_sole_link"), ...

See ``docs/robots.md`` for descriptions and ``docs/interfaces.md`` section 2 for the
contract.
"""

from dynstack.robot.building import stand_on_ground
from dynstack.robot.catalogue import CATALOGUE, package_dirs, robot_names, robots_folder
from dynstack.robot.loader import KEYWORDS, load_robot
from dynstack.robot.model import QUATERNION_NORM_TOLERANCE, ContactSurface, Robot

__all__ = ["CATALOGUE", "KEYWORDS", "QUATERNION_NORM_TOLERANCE", "ContactSurface", "Robot",
           "load_robot", "package_dirs", "robot_names", "robots_folder", "stand_on_ground"]
