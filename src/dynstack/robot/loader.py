"""`load_robot`: a Robot from a description, i.e. a URDF and a few keywords.

A description is a URDF (``urdf``: a path, relative to the description's folder, or a
``package://`` URI) and the keywords of :data:`KEYWORDS`. It comes from the catalogue
(:mod:`dynstack.robot.catalogue`, by name), from a URDF path (the keywords in Python),
or from a TOML file holding the same keys (``urdf = ...`` or ``robot = <catalogue
name>``, then the keywords; its relative paths are relative to the file's folder).
Keywords given to :func:`load_robot` replace the description's.
"""

from __future__ import annotations

import copy
import difflib
import tomllib
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynstack.robot import building
from dynstack.robot.model import ContactSurface, Robot
from dynstack.robot.soles import soles_from_geometry
from dynstack.robot.urdf_tree import read_urdf_tree

KEYWORDS = ("name", "package_dirs", "srdf", "q_ref", "free_flyer", "frames", "surfaces",
            "posture", "added_frames", "position_limits", "locked_joints", "camera_on",
            "notes")
"""The keywords of :func:`load_robot` (see its docstring)."""

FEET = {"left_foot": "left_sole", "right_foot": "right_sole"}
"""Foot role -> name of its sole surface."""

DESCRIPTION_SUFFIXES = (".urdf", ".toml", ".xml")
"""A string ending with one of these (or holding a folder separator) is a path."""


def load_robot(name_or_path, **keywords) -> Robot:
    """The Robot of a catalogue name, a URDF path or a TOML file.

    Keywords (each replaces the description's):
        name: the robot's name (default: the catalogue name, else the URDF's robot name).
        package_dirs: folders where the URDF's ``package://NAME/...`` URIs resolve
            (default: for each NAME, the parent of the nearest folder named NAME above
            the URDF).
        srdf: the SRDF file (path or ``package://`` URI), read for its reference
            configurations.
        q_ref: the reference posture: an SRDF configuration name, an (nq,) array, or
            None (default): the neutral configuration clipped into the position limits.
            For a free-flyer robot the base is then moved so that both soles lie flat on
            z = 0 (:func:`~dynstack.robot.building.stand_on_ground`), whatever q_ref was.
        free_flyer: whether a free-flyer root joint is added (default: when the URDF's
            root link is not ``world``, :data:`~dynstack.robot.urdf_tree.FIXED_ROOT_LINK`).
        frames: role -> frame name (roles left_foot, right_foot, left_hand, right_hand,
            waist, chest, head, camera, tool, or others); left_foot and right_foot are
            required for a free-flyer robot. A foot frame's z axis is its sole's normal,
            its x axis points forward.
        surfaces: name -> (frame, points (k, 3) in the frame, unit normal in the frame),
            as a tuple, a dict with those keys or a ContactSurface. ``left_sole`` and
            ``right_sole`` default, for each foot role, to a rectangle measured on the
            foot's collision geometry, else its visual one (:mod:`dynstack.robot.soles`).
        posture: joint name -> value (or its nq coordinates) written over q_ref before
            the robot is put on the ground.
        added_frames: name -> (parent frame, translation (3,)[, rotation (3, 3)]) or a dict
            with those keys: frames the URDF lacks, fixed on a parent frame.
        position_limits: joint name -> (lower, upper), replacing the URDF's.
        locked_joints: joints removed from the model (``pin.buildReducedModel``), fixed at
            their q_ref value.
        camera_on: a frame on which the optical frame ``camera`` is added, looking along
            world +x at q_ref (z forward, x right, y down).
        notes: what the description adjusted and why.

    Returns a Robot whose ``urdf_path``, ``package_dirs`` and ``source`` are set:
    ``load_robot(source.pop("robot"), **source)`` rebuilds it.

    Raises ValueError naming the culprit, before any Robot exists: an unknown keyword,
    name or file, a frame or joint not in the model (with close matches), a foot
    without a usable sole, a closed kinematic loop or an unsupported joint.
    """
    unknown = sorted(set(keywords) - set(KEYWORDS))
    if unknown:
        raise ValueError(f"unknown load_robot keyword(s) {', '.join(unknown)}; expected "
                         f"{', '.join(KEYWORDS)}")
    keywords = _absolute_paths(keywords, Path.cwd())
    label, description, folder = _description(name_or_path)
    description.update(copy.deepcopy(keywords))
    robot = build_robot(description, folder)
    robot.source = {"robot": label, **jsonable(keywords)}
    return robot


def jsonable(value):
    """``value`` with arrays, tuples, paths and ContactSurfaces as JSON-able lists, strings
    and dicts (what :attr:`Robot.source` holds)."""
    if isinstance(value, ContactSurface):
        return {"frame": value.frame, "points": value.points.tolist(),
                "normal": value.normal_in_frame.tolist()}
    if isinstance(value, dict):
        return {str(key): jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def _description(name_or_path) -> tuple[str, dict, Path]:
    """(source label, description dict (a copy), folder its relative paths start from)."""
    from dynstack.robot.catalogue import CATALOGUE, robots_folder
    text = str(name_or_path)
    if isinstance(name_or_path, str) and name_or_path in CATALOGUE:
        return name_or_path, catalogue_description(name_or_path), robots_folder()
    if not isinstance(name_or_path, Path) and not (
            text.endswith(DESCRIPTION_SUFFIXES) or "/" in text or "\\" in text):
        raise ValueError(f"unknown robot {text!r}; known robots: {', '.join(CATALOGUE)}; "
                         "or a path to a .urdf or .toml file")
    path = Path(text).expanduser().absolute()
    if not path.is_file():
        raise ValueError(f"robot file not found: {path}")
    if path.suffix == ".toml":
        return str(path), _toml_description(path), path.parent
    return str(path), {"urdf": str(path)}, path.parent


def catalogue_description(name: str) -> dict:
    """A copy of the catalogue's description of ``name``, with its name."""
    from dynstack.robot.catalogue import CATALOGUE
    return {"name": name, **copy.deepcopy(CATALOGUE[name])}


def _toml_description(path: Path) -> dict:
    """The description of a TOML file, its paths made absolute."""
    from dynstack.robot.catalogue import CATALOGUE
    try:
        description = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{path}: not a readable TOML file ({error})") from None
    unknown = sorted(set(description) - set(KEYWORDS) - {"urdf", "robot"})
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {', '.join(unknown)}; expected urdf or "
                         f"robot, and {', '.join(KEYWORDS)}")
    if ("urdf" in description) == ("robot" in description):
        raise ValueError(f"{path}: expected exactly one of urdf (a URDF path) and robot "
                         "(a catalogue name)")
    description = _absolute_paths(description, path.parent)
    base = description.pop("robot", None)
    if base is None:
        return description
    if base not in CATALOGUE:
        raise ValueError(f"{path}: robot {base!r} is not in the catalogue; known robots: "
                         f"{', '.join(CATALOGUE)}")
    from dynstack.robot.catalogue import robots_folder
    return {**_absolute_paths(catalogue_description(base), robots_folder()), **description}


def _absolute_paths(description: dict, folder: Path) -> dict:
    """``description`` with its relative urdf, srdf and package_dirs made absolute from
    ``folder`` (``package://`` URIs are kept)."""
    description = dict(description)

    def absolute(value):
        text = str(value)
        return text if text.startswith("package://") else str(folder / Path(text).expanduser())

    for key in ("urdf", "srdf"):
        if description.get(key) is not None:
            description[key] = absolute(description[key])
    if description.get("package_dirs") is not None:
        if isinstance(description["package_dirs"], (str, Path)):
            raise ValueError("package_dirs must be a list of folders, got "
                             f"{description['package_dirs']!r}")
        description["package_dirs"] = [absolute(folder) for folder in description["package_dirs"]]
    return description


def resolve_file(value: str, folder: Path, package_dirs: list[str], what: str) -> Path:
    """The file ``value`` names: a ``package://NAME/rest`` URI found in ``package_dirs``,
    else a path relative to ``folder``; ValueError naming ``what`` when it is missing."""
    text = str(value)
    if text.startswith("package://"):
        relative = text.removeprefix("package://")
        for package_dir in package_dirs:
            if (Path(package_dir) / relative).is_file():
                return Path(package_dir) / relative
        raise ValueError(f"{what} {text} not found in package_dirs {package_dirs}")
    path = folder / Path(text).expanduser()
    if not path.is_file():
        raise ValueError(f"{what} file not found: {path}")
    return path


def default_package_dirs(urdf_path: Path, packages) -> list[str]:
    """For each package name, the parent of the nearest folder of that name above the URDF
    (where ``package://NAME/...`` resolves)."""
    folders = []
    for package in packages:
        for ancestor in urdf_path.parents:
            if ancestor.name == package:
                folders.append(str(ancestor.parent))
                break
    return list(dict.fromkeys(folders))


def build_robot(description: dict, folder: Path) -> Robot:
    """The Robot of a description (module docstring), relative paths from ``folder``."""
    if "urdf" not in description:
        raise ValueError("a robot description needs its urdf")
    explicit_dirs = description.get("package_dirs")
    urdf_path = resolve_file(description["urdf"], folder, explicit_dirs or [], "URDF")
    tree = read_urdf_tree(urdf_path)
    package_dirs = (list(explicit_dirs) if explicit_dirs is not None
                    else default_package_dirs(urdf_path, tree.packages))
    free_flyer = description.get("free_flyer")
    model = _model(urdf_path, tree.floats if free_flyer is None else bool(free_flyer))
    free_flyer = model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
    name = description.get("name") or tree.robot_name or urdf_path.stem
    frames = {str(role): str(frame) for role, frame in (description.get("frames") or {}).items()}
    for frame_name, added in (description.get("added_frames") or {}).items():
        parent, translation, rotation = _added_frame(frame_name, added)
        _require_frame(model, parent, f"parent of added frame {frame_name!r}")
        building.add_frame(model, frame_name, parent, translation, rotation)
    limits = description.get("position_limits") or {}
    for joint in limits:
        _require_joint(model, joint, "position_limits", one_coordinate=True)
    building.replace_position_limits(model, {joint: tuple(map(float, pair))
                                             for joint, pair in limits.items()})
    surfaces = _surfaces(model, description.get("surfaces") or {}, frames, free_flyer,
                         urdf_path, package_dirs)
    srdf = description.get("srdf")
    srdf_path = None if srdf is None else resolve_file(srdf, folder, package_dirs, "SRDF")
    soles = {sole: surfaces[sole] for sole in FEET.values()} if free_flyer else {}
    q_ref = _reference_posture(model, description, srdf_path, soles)
    if description.get("camera_on") is not None:
        _require_frame(model, description["camera_on"], "camera_on")
        building.add_forward_camera(model, q_ref, description["camera_on"])
    locked = list(description.get("locked_joints") or [])
    for joint in locked:
        _require_joint(model, joint, "locked_joints")
    if locked:
        model, q_ref = building.lock_joints(model, q_ref, locked)
    for role, frame in frames.items():
        _require_frame(model, frame, f"frames[{role!r}]")
    return Robot(name, model, q_ref, frames, surfaces, urdf_path=urdf_path,
                 package_dirs=package_dirs, notes=str(description.get("notes", "")))


def _model(urdf_path: Path, free_flyer: bool) -> pin.Model:
    try:
        if free_flyer:
            return pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
        return pin.buildModelFromUrdf(str(urdf_path))
    except (RuntimeError, ValueError) as error:
        raise ValueError(f"{urdf_path}: Pinocchio cannot build its model ({error})") from None


def _added_frame(name: str, added):
    """(parent, translation, rotation or None) of an added_frames entry."""
    if isinstance(added, dict):
        unknown = set(added) - {"parent", "translation", "rotation"}
        if unknown or "parent" not in added:
            raise ValueError(f"added_frames[{name!r}] has keys {sorted(added)}, expected "
                             "parent, translation and optionally rotation")
        added = (added["parent"], added.get("translation", (0.0, 0.0, 0.0)),
                 added.get("rotation"))
    if not isinstance(added, (list, tuple)) or len(added) not in (2, 3):
        raise ValueError(f"added_frames[{name!r}] is {added!r}, expected (parent, "
                         "translation[, rotation])")
    parent, translation, rotation = (list(added) + [None])[:3]
    translation = np.asarray(translation, dtype=float)
    if translation.shape != (3,):
        raise ValueError(f"added_frames[{name!r}] translation has shape {translation.shape}, "
                         "expected (3,)")
    if rotation is not None:
        rotation = np.asarray(rotation, dtype=float)
        if rotation.shape != (3, 3) or not np.allclose(rotation.T @ rotation, np.eye(3),
                                                       atol=1e-9):
            raise ValueError(f"added_frames[{name!r}] rotation must be a (3, 3) rotation "
                             "matrix")
    return str(parent), translation, rotation


def _surfaces(model, given: dict, frames: dict, free_flyer: bool, urdf_path,
              package_dirs) -> dict[str, ContactSurface]:
    """The sole surfaces (given, else measured on the feet) then the other given ones."""
    if free_flyer:
        missing = [role for role in FEET if role not in frames]
        if missing:
            raise ValueError(f"frames must name {' and '.join(missing)} for a free-flyer "
                             f"robot, got roles {sorted(frames) or 'none'}")
    surfaces = {name: _surface(name, value) for name, value in given.items()}
    for surface in surfaces.values():
        _require_frame(model, surface.frame, f"frame of surface {surface.name!r}")
    feet = {role: frames[role] for role, sole in FEET.items()
            if role in frames and sole not in surfaces}
    for role, frame in feet.items():
        _require_frame(model, frame, f"frames[{role!r}]")
    measured = soles_from_geometry(model, urdf_path, package_dirs, feet) if feet else {}
    soles = {}
    for role, sole in FEET.items():
        if role in measured:
            soles[sole] = ContactSurface(sole, feet[role], measured[role], (0.0, 0.0, 1.0))
        elif sole in surfaces:
            soles[sole] = surfaces.pop(sole)
    return {**soles, **surfaces}


def _surface(name: str, value) -> ContactSurface:
    if isinstance(value, ContactSurface):
        return ContactSurface(name, value.frame, value.points, value.normal_in_frame)
    if isinstance(value, dict):
        if set(value) != {"frame", "points", "normal"}:
            raise ValueError(f"surfaces[{name!r}] has keys {sorted(value)}, expected frame, "
                             "points and normal")
        value = (value["frame"], value["points"], value["normal"])
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"surfaces[{name!r}] is {value!r}, expected (frame, points, normal)")
    return ContactSurface(name, str(value[0]), value[1], value[2])


def _reference_posture(model, description: dict, srdf_path, soles: dict) -> np.ndarray:
    """q_ref (see :func:`load_robot`): the chosen configuration, the posture values
    written over it, then, with soles, the base put on the ground."""
    value = description.get("q_ref")
    if value is None:
        q = building.neutral_within_limits(model)
    elif isinstance(value, str):
        if srdf_path is None:
            raise ValueError(f"q_ref {value!r} names an SRDF configuration, but no srdf "
                             "was given")
        try:
            pin.loadReferenceConfigurations(model, str(srdf_path), False)
        except (RuntimeError, ValueError) as error:
            raise ValueError(f"{srdf_path}: Pinocchio cannot read it ({error})") from None
        if value not in model.referenceConfigurations:
            known = [name for name, _ in model.referenceConfigurations]
            raise ValueError(f"q_ref {value!r} is not a configuration of {srdf_path}; "
                             f"known: {', '.join(known) or 'none'}")
        q = np.array(model.referenceConfigurations[value])
    else:
        q = np.array(value, dtype=float)
        if q.shape != (model.nq,) or not np.isfinite(q).all():
            raise ValueError(f"q_ref has shape {q.shape}, expected a finite ({model.nq},) "
                             "configuration, an SRDF configuration name or None")
    posture = description.get("posture") or {}
    for joint, joint_value in posture.items():
        joint_model = model.joints[_require_joint(model, joint, "posture")]
        if np.size(joint_value) != joint_model.nq:
            raise ValueError(f"posture[{joint!r}] has {np.size(joint_value)} values, "
                             f"expected {joint_model.nq}")
    building.set_joint_values(model, q, posture)
    if soles:
        for sole in soles.values():
            if not np.allclose(sole.normal_in_frame, (0.0, 0.0, 1.0)):
                raise ValueError(f"surface {sole.name!r} has normal {sole.normal_in_frame} "
                                 f"in frame {sole.frame!r}, expected its z axis (0, 0, 1); "
                                 "add a sole frame with z up (added_frames)")
        left, right = soles["left_sole"], soles["right_sole"]
        q = building.stand_on_ground(model, q, (left.frame, right.frame),
                                     (float(left.points[:, 2].mean()),
                                      float(right.points[:, 2].mean())))
    return q


def _require_frame(model: pin.Model, name, what: str) -> None:
    if not isinstance(name, str) or not model.existFrame(name):
        known = [frame.name for frame in model.frames]
        close = difflib.get_close_matches(str(name), known, n=5, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise ValueError(f"{what}: unknown frame {name!r}{hint}")


def _require_joint(model: pin.Model, name, what: str, one_coordinate: bool = False) -> int:
    """The id of joint ``name`` (not the universe); ValueError with close matches."""
    names = list(model.names)[1:]
    if not isinstance(name, str) or name not in names:
        close = difflib.get_close_matches(str(name), names, n=5, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise ValueError(f"{what}: unknown joint {name!r}{hint}")
    joint_id = model.getJointId(name)
    joint = model.joints[joint_id]
    if one_coordinate and not joint.nq == joint.nv == 1:
        raise ValueError(f"{what}: joint {name!r} has nq={joint.nq}, nv={joint.nv}, expected "
                         "a one-coordinate joint")
    return joint_id
