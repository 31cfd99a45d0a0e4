"""Default sole rectangles, measured on the foot's geometry.

The foot frame's z axis is the sole's normal (pointing up, out of the ground) and its x
axis points forward. The foot's geometry is every geometry object of the rigid body the
foot frame is fixed on (its parent joint), from the URDF's collision elements, else from
its visual ones. Its vertices (a mesh's own; a primitive's bounding-box corners) are
expressed in the foot frame; those within :data:`SOLE_BAND` above the lowest one are the
sole; the sole rectangle is their x-y bounding box at the lowest height, corners
front-left, front-right, back-right, back-left.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

SOLE_BAND = 0.01
"""Height [m] above the lowest vertex of a foot within which vertices belong to the sole."""

MIN_SOLE_SIZE = 0.02
"""Smallest length and width [m] of a usable sole rectangle."""


def rectangle_corners(forward: float, backward: float, left: float, right: float,
                      height: float = 0.0) -> np.ndarray:
    """(4, 3) corners of the rectangle spanning x in [−backward, forward] and y in
    [−right, left] at z = height: front-left, front-right, back-right, back-left."""
    return np.array([[forward, left, height], [forward, -right, height],
                     [-backward, -right, height], [-backward, left, height]])


def soles_from_geometry(model: pin.Model, urdf_path, package_dirs: list[str],
                        feet: dict[str, str]) -> dict[str, np.ndarray]:
    """Role -> (4, 3) sole rectangle in its foot frame, for each role -> foot frame of
    ``feet``, from the foot's geometry (module docstring). Each kind of geometry is loaded
    once, the visual one only for a foot without collision geometry.

    Raises ValueError naming the role and the frame when the foot's body has no geometry,
    or when the rectangle is shorter or narrower than :data:`MIN_SOLE_SIZE`.
    """
    loaded: dict = {}

    def vertices(kind, joint):
        if kind not in loaded:
            loaded[kind] = _load_geometry(model, urdf_path, package_dirs, kind)
        return _body_vertices(loaded[kind], joint)

    soles = {}
    for role, foot_frame in feet.items():
        frame = model.frames[model.getFrameId(foot_frame)]
        hint = (f"; give surfaces={{'{role.replace('foot', 'sole')}': (frame, points, "
                "normal)}} or another foot frame")
        points = vertices(pin.GeometryType.COLLISION, frame.parentJoint)
        if not points.size:
            points = vertices(pin.GeometryType.VISUAL, frame.parentJoint)
        if not points.size:
            raise ValueError(f"{role} (frame {foot_frame!r}): no usable sole, its body has no "
                             f"collision or visual geometry{hint}")
        in_frame = (points - frame.placement.translation) @ frame.placement.rotation
        lowest = in_frame[:, 2].min()
        sole = in_frame[in_frame[:, 2] <= lowest + SOLE_BAND]
        low, high = sole[:, :2].min(axis=0), sole[:, :2].max(axis=0)
        if (high - low).min() < MIN_SOLE_SIZE:
            raise ValueError(f"{role} (frame {foot_frame!r}): no usable sole, the lowest "
                             f"{SOLE_BAND} m of its geometry spans {high - low} m in x, y, "
                             f"expected at least {MIN_SOLE_SIZE} m each{hint}")
        soles[role] = rectangle_corners(high[0], -low[0], high[1], -low[1], lowest)
    return soles


def _load_geometry(model, urdf_path, package_dirs, kind) -> pin.GeometryModel:
    try:
        return pin.buildGeomFromUrdf(model, str(urdf_path), kind, package_dirs=package_dirs)
    except (RuntimeError, ValueError, OSError) as error:
        raise ValueError(f"{urdf_path}: its {str(kind).rsplit('.', 1)[-1].lower()} geometry "
                         f"does not load with package_dirs={package_dirs} ({error})") from None


def _body_vertices(geometry: pin.GeometryModel, joint: int) -> np.ndarray:
    """(n, 3) vertices of the geometry objects on joint ``joint``, in the joint's frame."""
    points = [np.empty((0, 3))]
    for item in geometry.geometryObjects:
        if item.parentJoint != joint:
            continue
        local = _shape_vertices(item.geometry)
        points.append(local @ item.placement.rotation.T + item.placement.translation)
    return np.concatenate(points)


def _shape_vertices(shape) -> np.ndarray:
    """A mesh's vertices, or the corners of a primitive's local bounding box."""
    if hasattr(shape, "vertices") and getattr(shape, "num_vertices", 0) > 0:
        return np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
    shape.computeLocalAABB()
    low, high = np.asarray(shape.aabb_local.min_), np.asarray(shape.aabb_local.max_)
    return np.array([[(low, high)[i][0], (low, high)[j][1], (low, high)[k][2]]
                     for i in (0, 1) for j in (0, 1) for k in (0, 1)])
