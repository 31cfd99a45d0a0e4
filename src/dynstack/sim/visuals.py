"""The visual geometry of a Robot, from the Robot itself (what the MuJoCo model's visual
geoms and the 3D replay draw).

Pinocchio's geometry model of the Robot's model (so locked joints and added frames are
those of the controller), read from ``robot.urdf_path`` with coal's mesh loader (every
format it reads: .dae, .stl, .obj, ...). Mesh URIs resolve as Pinocchio resolves them:
``package://NAME/...`` as ``<dir>/NAME/...`` for a dir of ``robot.package_dirs``, and a
relative path against those dirs and then the URDF's own folder.
"""

from __future__ import annotations

import pinocchio as pin


def geometry_dirs(robot) -> list[str]:
    """Where the Robot's mesh URIs resolve: its package dirs, then its URDF's folder."""
    return [*map(str, getattr(robot, "package_dirs", None) or []), str(robot.urdf_path.parent)]


def visual_model(robot) -> pin.GeometryModel:
    """The VISUAL geometry model of ``robot`` (ValueError naming the URDF when a mesh
    cannot be found or read)."""
    urdf_path = getattr(robot, "urdf_path", None)
    if urdf_path is None:
        raise ValueError(f"robot {robot.name!r} has no urdf_path to read its visual meshes from")
    try:
        return pin.buildGeomFromUrdf(robot.model, str(urdf_path), pin.GeometryType.VISUAL,
                                     package_dirs=geometry_dirs(robot))
    except (RuntimeError, ValueError) as error:
        raise ValueError(f"the visual geometry of {robot.name} ({urdf_path}) could not be "
                         f"built with package dirs {geometry_dirs(robot)}: {error}") from None
