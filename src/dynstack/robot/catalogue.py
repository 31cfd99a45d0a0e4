"""The robot catalogue: offline models of the `example-robot-data` wheel.

example-robot-data 6.0.0 ships URDF/SRDF/meshes under the installed distribution's
``cmeel.prefix/share/example-robot-data/robots`` and no Python loader; this module
locates that folder through ``importlib.metadata`` and builds each entry:

* the Pinocchio model (free-flyer root for the humanoids, fixed base for ``ur5``), with
  a few added frames where the URDF lacks one (soles of g1, head/camera of g1 and
  simple_humanoid);
* the standing reference posture ``q_ref``: the SRDF ``half_sitting`` where there is
  one (talos, romeo, icub, simple_humanoid), a documented posture otherwise (g1, ur5);
  humanoids are then levelled and put on the ground (:func:`stand_on_ground`);
* role -> frame names and the named contact surfaces with the real foot sizes.

Conventions of every humanoid: sole frames have z up (normal of the ground) and x
forward; the "camera" role is an optical frame (z forward, x right, y down); each hand
surface is a 6 cm x 3 cm rectangle centred on the hand frame, its normal being the
hand-frame axis that points away from the elbow along the forearm at ``q_ref`` (the
hand pressing onto a table), its long side across the forearm.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from dynstack.robot.model import ContactSurface, Robot

HAND_SURFACE_SIZE = (0.06, 0.03)
"""Length and width [m] of the hand contact rectangle."""

OPTICAL_FROM_FORWARD = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation of an optical frame (z forward, x right, y down) in a link frame whose x
axis points forward and z axis up."""


def robots_folder() -> Path:
    """Folder ``.../share/example-robot-data/robots`` of the installed wheel."""
    distribution = importlib.metadata.distribution("example-robot-data")
    folder = Path(distribution.locate_file("cmeel.prefix/share/example-robot-data/robots"))
    if not folder.is_dir():
        raise FileNotFoundError(f"example-robot-data robots folder not found at {folder}")
    return folder


def package_dirs() -> list[str]:
    """Package directories resolving the ``package://example-robot-data/...`` URIs of the
    URDFs (for geometry models: ``pin.buildGeomFromUrdf(model, urdf, type, package_dirs)``)."""
    return [str(robots_folder().parent.parent)]


@dataclass(frozen=True)
class SoleSize:
    """Rectangle of a sole around its frame origin [m]: extent forward (x+), backward
    (x-), to the left (y+) and to the right (y-), with the source of the numbers."""

    forward: float
    backward: float
    left: float
    right: float
    source: str

    def corners(self) -> np.ndarray:
        """(4, 3) corners in the sole frame: front-left, front-right, back-right, back-left."""
        return np.array([[self.forward, self.left, 0.0], [self.forward, -self.right, 0.0],
                         [-self.backward, -self.right, 0.0], [-self.backward, self.left, 0.0]])


@dataclass(frozen=True)
class AddedFrame:
    """A frame the URDF lacks, fixed on the parent frame ``parent`` at ``offset``."""

    name: str
    parent: str
    translation: tuple[float, float, float]
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))


@dataclass(frozen=True)
class CatalogueEntry:
    """Everything needed to build one catalogue robot.

    Attributes:
        urdf, srdf: paths relative to :func:`robots_folder` (srdf may be None).
        free_flyer: whether to add a ``pin.JointModelFreeFlyer`` root.
        frames: role -> frame name.
        soles: (left, right) sole frame names, empty for a fixed base.
        sole_size: rectangle of each sole.
        hand_normals: (left, right) hand-frame axis (unit, frame coordinates) used as
            normal of the hand surfaces; None for robots without hand surfaces.
        posture: joint name -> value applied on top of the SRDF/neutral posture.
        added_frames: frames built on top of the URDF ones.
        position_limits: joint name -> (lower, upper) replacing the URDF limits.
        notes: what was adjusted and why.
    """

    urdf: str
    srdf: str | None
    free_flyer: bool
    frames: dict[str, str]
    soles: tuple[str, str] | tuple[()] = ()
    sole_size: SoleSize | None = None
    hand_normals: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    posture: dict[str, float] = field(default_factory=dict)
    added_frames: tuple[AddedFrame, ...] = ()
    position_limits: dict[str, tuple[float, float]] = field(default_factory=dict)
    notes: str = ""


CATALOGUE: dict[str, CatalogueEntry] = {
    "talos": CatalogueEntry(
        urdf="talos_data/robots/talos_reduced.urdf",
        srdf="talos_data/srdf/talos.srdf",
        free_flyer=True,
        frames={"left_foot": "left_sole_link", "right_foot": "right_sole_link",
                "left_hand": "gripper_left_base_link", "right_hand": "gripper_right_base_link",
                "waist": "base_link", "chest": "torso_2_link", "head": "head_2_link",
                "camera": "rgbd_rgb_optical_frame"},
        soles=("left_sole_link", "right_sole_link"),
        sole_size=SoleSize(0.10, 0.11, 0.069, 0.069,
                           "TSID/inria_wbc Talos contact constants lxp, lxn, lyp, lyn"),
        hand_normals=((0.0, 0.0, -1.0), (0.0, 0.0, -1.0)),
        posture={"leg_left_6_joint": 0.0, "leg_right_6_joint": 0.0},
        notes="The SRDF half_sitting sets the ankle rolls leg_*_6_joint to -0.001708, "
              "which rolls both soles by 1.7e-3 rad; they are set to 0 (feet flat).",
    ),
}


def robot_names() -> list[str]:
    """Names accepted by :func:`load_robot`."""
    return list(CATALOGUE)


def load_robot(name: str) -> Robot:
    """Build the catalogue robot ``name`` (see :func:`robot_names`).

    Raises ValueError listing the known names for an unknown robot.
    """
    entry = CATALOGUE.get(name)
    if entry is None:
        raise ValueError(f"unknown robot {name!r}; known robots: {', '.join(robot_names())}")
    folder = robots_folder()
    urdf_path = folder / entry.urdf
    if entry.free_flyer:
        model = pin.buildModelFromUrdf(str(urdf_path), pin.JointModelFreeFlyer())
    else:
        model = pin.buildModelFromUrdf(str(urdf_path))
    for added in entry.added_frames:
        _add_frame(model, added)
    _replace_position_limits(model, entry.position_limits)
    q_ref = _reference_posture(model, entry, folder)
    surfaces = _surfaces(model, entry, q_ref)
    robot = Robot(name, model, q_ref, entry.frames, surfaces)
    robot.urdf_path = urdf_path
    robot.package_dirs = package_dirs()
    robot.notes = entry.notes
    return robot


def stand_on_ground(model: pin.Model, q: np.ndarray, soles: tuple[str, str]) -> np.ndarray:
    """Move the free-flyer base so that the soles lie flat on z = 0.

    The base is rotated so that the mean orientation of the two soles becomes the
    identity (sole z axes vertical, robot facing +x), then translated so that the
    midpoint of the sole origins is at x = y = 0 and the lowest sole at z = 0. The
    joint posture is untouched: whether both soles then lie on the ground is a property
    of the posture, checked by the tests.
    """
    q = np.array(q, dtype=float)
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    left, right = (data.oMf[model.getFrameId(sole)] for sole in soles)
    mean_rotation = left.rotation @ pin.exp3(0.5 * pin.log3(left.rotation.T @ right.rotation))
    correction = mean_rotation.T
    base = pin.XYZQUATToSE3(q[:7])
    levelled_base = pin.SE3(correction @ base.rotation, correction @ base.translation)
    left_origin = correction @ left.translation
    right_origin = correction @ right.translation
    shift = -np.array([0.5 * (left_origin[0] + right_origin[0]),
                       0.5 * (left_origin[1] + right_origin[1]),
                       min(left_origin[2], right_origin[2])])
    levelled_base.translation = levelled_base.translation + shift
    q[:7] = pin.SE3ToXYZQUAT(levelled_base)
    return q


def _reference_posture(model: pin.Model, entry: CatalogueEntry, folder: Path) -> np.ndarray:
    if entry.srdf is not None:
        pin.loadReferenceConfigurations(model, str(folder / entry.srdf), False)
        q = np.array(model.referenceConfigurations["half_sitting"])
    else:
        q = pin.neutral(model)
    for joint, value in entry.posture.items():
        q[model.joints[model.getJointId(joint)].idx_q] = value
    if entry.soles:
        q = stand_on_ground(model, q, entry.soles)
    return q


def _add_frame(model: pin.Model, added: AddedFrame) -> None:
    parent = model.frames[model.getFrameId(added.parent)]
    placement = parent.placement * pin.SE3(np.asarray(added.rotation, dtype=float),
                                           np.asarray(added.translation, dtype=float))
    model.addFrame(pin.Frame(added.name, parent.parentJoint, model.getFrameId(added.parent),
                             placement, pin.FrameType.OP_FRAME))


def _replace_position_limits(model: pin.Model, limits: dict[str, tuple[float, float]]) -> None:
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for joint, (low, high) in limits.items():
        index = model.joints[model.getJointId(joint)].idx_q
        lower[index], upper[index] = low, high
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def _surfaces(model: pin.Model, entry: CatalogueEntry, q_ref: np.ndarray) -> dict[str, ContactSurface]:
    surfaces: dict[str, ContactSurface] = {}
    if entry.sole_size is not None:
        for side, sole in zip(("left", "right"), entry.soles):
            surfaces[f"{side}_sole"] = ContactSurface(f"{side}_sole", sole,
                                                      entry.sole_size.corners(), (0.0, 0.0, 1.0))
    if entry.hand_normals is not None:
        for side, normal in zip(("left", "right"), entry.hand_normals):
            frame = entry.frames[f"{side}_hand"]
            surfaces[f"{side}_hand"] = ContactSurface(f"{side}_hand", frame,
                                                      _hand_corners(normal), normal)
    return surfaces


def _hand_corners(normal: tuple[float, float, float]) -> np.ndarray:
    """Corners of the hand rectangle, centred on the frame origin, orthogonal to normal."""
    normal = np.asarray(normal, dtype=float)
    length_axis = np.roll(np.abs(normal), 1)
    width_axis = np.cross(normal, length_axis)
    half_length, half_width = 0.5 * HAND_SURFACE_SIZE[0], 0.5 * HAND_SURFACE_SIZE[1]
    return np.array([sx * half_length * length_axis + sy * half_width * width_axis
                     for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))])
