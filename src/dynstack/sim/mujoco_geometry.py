"""Pinocchio geometry objects as MuJoCo geoms: the visual geoms of the MuJoCo model and
the collision geoms of the body pairs whose self-collision MuJoCo checks.

A mesh MuJoCo reads (:data:`MUJOCO_MESH_FORMATS`) is given as the file Pinocchio resolved,
any other (.dae, ...) as the vertices and triangles coal read; boxes, spheres, cylinders
and capsules as MuJoCo's own. MuJoCo collides a mesh as its convex hull, which is what
:class:`dynstack.tasks.SelfCollisionAvoidance` keeps apart.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from dynstack.sim.visuals import geometry_dirs

#: Mesh files MuJoCo reads itself; other formats go through coal's vertices and triangles.
MUJOCO_MESH_FORMATS = (".stl", ".obj")

#: MuJoCo geom group of the self-collision geoms (hidden by the viewer by default).
SELF_COLLISION_GROUP = 3


def add_geometry_object(mujoco, spec, body, obj, name: str, robot_name: str, **options):
    """Add ``obj`` (a ``pin.GeometryObject``, placed in its parent joint's frame) to the
    MuJoCo ``body`` (that joint's body) as a massless geom called ``name``, with the
    geom ``options``; returns the geom. ValueError for a shape MuJoCo has no geom of."""
    import coal

    shape = obj.geometry
    options = dict(name=name, mass=0.0, density=0.0, **options, **pose(obj.placement))
    if isinstance(shape, coal.BVHModelBase):
        mesh = spec.add_mesh(name=f"mesh_{name}",
                             inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL)
        if Path(obj.meshPath).suffix.lower() in MUJOCO_MESH_FORMATS:
            mesh.file = obj.meshPath
            mesh.scale = [float(x) for x in obj.meshScale]
        else:  # coal's vertices are already scaled
            mesh.uservert = np.asarray(shape.vertices(), dtype=np.float32).ravel().tolist()
            mesh.userface = [int(i) for t in range(shape.num_tris)
                             for i in _triangle(shape.tri_indices(t))]
        options.update(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mesh.name)
    elif isinstance(shape, coal.Box):
        options.update(type=mujoco.mjtGeom.mjGEOM_BOX, size=list(shape.halfSide))
    elif isinstance(shape, coal.Sphere):
        options.update(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[shape.radius, 0, 0])
    elif isinstance(shape, coal.Cylinder):
        options.update(type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                       size=[shape.radius, shape.halfLength, 0])
    elif isinstance(shape, coal.Capsule):
        options.update(type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                       size=[shape.radius, shape.halfLength, 0])
    else:
        raise ValueError(f"geometry {obj.name!r} of {robot_name} is a "
                         f"{type(shape).__name__}, which MuJoCo has no geom for")
    return body.add_geom(**options)


def add_self_collision(mujoco, spec, robot, pairs, joint_body, contact: dict,
                       geometry_model: pin.GeometryModel | None = None) -> dict:
    """The collision geometry of the bodies of ``pairs`` ((frame a, frame b) names: the
    geometries moved by each frame's joint) as geoms that collide with nothing by
    contype/conaffinity, and a MuJoCo contact pair for each of their geometry pairs
    (``contact``: condim, friction, solref, solimp).

    ``geometry_model``: where the geometries come from (default: the URDF's collision
    geometry); ``joint_body(joint_id)``: the MuJoCo body of a Pinocchio joint.
    Returns {(a, b): [(geom name of a, geom name of b), ...]}.
    """
    geometry = geometry_model if geometry_model is not None else collision_model(robot)
    names: dict[str, list[str]] = {}
    for body in dict.fromkeys(body for pair in pairs for body in pair):
        joint = robot.model.frames[robot.model.getFrameId(body)].parentJoint
        objects = [obj for obj in geometry.geometryObjects if obj.parentJoint == joint]
        if not objects:
            raise ValueError(f"body {body!r} of {robot.name} has no collision geometry for "
                             "MuJoCo's self-collision check")
        names[body] = []
        for k, obj in enumerate(objects):
            name = f"self_{body}_{k}"
            add_geometry_object(mujoco, spec, joint_body(joint), obj, name, robot.name,
                                contype=0, conaffinity=0, group=SELF_COLLISION_GROUP)
            names[body].append(name)
    friction = list(contact["friction"])
    pair_friction = [friction[0], friction[0], friction[1], friction[2], friction[2]]
    geom_pairs = {}
    for a, b in pairs:
        geom_pairs[(a, b)] = [(ga, gb) for ga in names[a] for gb in names[b]]
        for ga, gb in geom_pairs[(a, b)]:
            spec.add_pair(name=f"pair_{ga}_{gb}", geomname1=ga, geomname2=gb,
                          condim=contact["condim"], friction=pair_friction,
                          solref=list(contact["solref"]), solimp=list(contact["solimp"]))
    return geom_pairs


def pair_contacts(model, data, geom_pairs: dict) -> dict:
    """{(a, b): the largest penetration (m, ≥ 0) of MuJoCo's active contacts between the
    geoms of that pair, or None when they do not touch} (``geom_pairs`` of
    :func:`add_self_collision`, by name)."""
    ids = {pair: {frozenset((model.geom(ga).id, model.geom(gb).id)) for ga, gb in geoms}
           for pair, geoms in geom_pairs.items()}
    found = dict.fromkeys(geom_pairs)
    for i in range(data.ncon):
        contact = data.contact[i]
        key = frozenset((int(contact.geom1), int(contact.geom2)))
        for pair, keys in ids.items():
            if key in keys:
                penetration = max(-float(contact.dist), 0.0)
                found[pair] = max(found[pair] or 0.0, penetration)
    return found


def collision_model(robot) -> pin.GeometryModel:
    """The COLLISION geometry model of ``robot`` (its URDF, its mesh dirs)."""
    try:
        return pin.buildGeomFromUrdf(robot.model, str(robot.urdf_path),
                                     pin.GeometryType.COLLISION, package_dirs=geometry_dirs(robot))
    except (RuntimeError, ValueError) as error:
        raise ValueError(f"the collision geometry of {robot.name} ({robot.urdf_path}) could "
                         f"not be built: {error}") from None


def pose(placement: pin.SE3) -> dict:
    """MuJoCo's pos and quat (w, x, y, z) of a placement."""
    quaternion = pin.Quaternion(placement.rotation)
    return {"pos": placement.translation.tolist(),
            "quat": [quaternion.w, quaternion.x, quaternion.y, quaternion.z]}


def _triangle(triangle) -> tuple[int, int, int]:
    return triangle[0], triangle[1], triangle[2]
