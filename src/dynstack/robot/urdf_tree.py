"""What load_robot reads of a URDF before Pinocchio does: its tree, checked.

Pinocchio builds a kinematic tree: each link is the child of at most one joint and one
link, the root, is the child of none. A URDF that says otherwise (a link with two
parent joints: a closed kinematic loop; several root links) or that uses a joint type
outside the URDF specification is refused here with a ValueError naming the culprits.
"""

from __future__ import annotations

import re
from xml.etree import ElementTree
from dataclasses import dataclass
from pathlib import Path

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
"""The joint types of the URDF specification (all of which Pinocchio parses)."""

FIXED_ROOT_LINK = "world"
"""A URDF whose root link has this name is fixed in the world (the ROS convention:
a fixed joint from ``world`` to the base); any other root floats."""


@dataclass(frozen=True)
class UrdfTree:
    """The checked tree of a URDF.

    Attributes:
        robot_name: the ``<robot name=...>`` attribute ("" when absent).
        root_link: the one link that is no joint's child.
        packages: the package names of its ``package://NAME/...`` URIs, in order of
            first appearance.
    """

    robot_name: str
    root_link: str
    packages: tuple[str, ...]

    @property
    def floats(self) -> bool:
        """Whether the root is not fixed: its link is not :data:`FIXED_ROOT_LINK`."""
        return self.root_link != FIXED_ROOT_LINK


def read_urdf_tree(path: Path) -> UrdfTree:
    """The :class:`UrdfTree` of the URDF file ``path``.

    Raises:
        ValueError: the file is not XML with a ``<robot>`` root, a joint has a type
            outside :data:`URDF_JOINT_TYPES` or lacks its parent or child, a link is the
            child of several joints (a closed kinematic loop), or there is not exactly
            one root link.
    """
    text = Path(path).read_text(encoding="utf-8")
    try:
        robot = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ValueError(f"{path}: not a readable URDF ({error})") from None
    if robot.tag != "robot":
        raise ValueError(f"{path}: the root element is <{robot.tag}>, expected <robot>")
    links = [link.get("name", "") for link in robot.findall("link")]
    parents: dict[str, list[str]] = {}
    for joint in robot.findall("joint"):
        name, kind = joint.get("name", ""), joint.get("type", "")
        if kind not in URDF_JOINT_TYPES:
            raise ValueError(f"{path}: joint {name!r} has the unsupported type {kind!r}; "
                             f"expected one of {', '.join(URDF_JOINT_TYPES)}")
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None:
            raise ValueError(f"{path}: joint {name!r} needs a <parent> and a <child> link")
        parents.setdefault(child.get("link", ""), []).append(name)
    loops = {link: joints for link, joints in parents.items() if len(joints) > 1}
    if loops:
        described = "; ".join(f"link {link!r} is the child of joints {', '.join(joints)}"
                              for link, joints in loops.items())
        raise ValueError(f"{path}: closed kinematic loop ({described}); expected a tree")
    roots = [link for link in links if link not in parents]
    if len(roots) != 1:
        raise ValueError(f"{path}: {len(roots)} root links ({', '.join(roots) or 'none'}); "
                         "expected one tree with one root link")
    packages = tuple(dict.fromkeys(re.findall(r"package://([^/\"']+)/", text)))
    return UrdfTree(robot.get("name", ""), roots[0], packages)
