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
    """A frame the URDF lacks, fixed on frame ``parent`` at (rotation, translation)."""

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
        camera_on: when set, a frame named "camera" is added on this frame: an optical
            frame looking along world +x at ``q_ref`` (the URDF has no usable camera).
        locked_joints: joints removed from the model (``pin.buildReducedModel``), fixed at
            their ``q_ref`` value.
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
    camera_on: str | None = None
    locked_joints: tuple[str, ...] = ()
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
                           "TSID/inria_wbc Talos contact constants lxp, lxn, lyp, lyn; the "
                           "collision mesh ankle_X_collision.stl spans x in [-0.116, 0.105], "
                           "y in [-0.067, 0.067] around the sole frame"),
        hand_normals=((0.0, 0.0, -1.0), (0.0, 0.0, -1.0)),
        posture={"leg_left_6_joint": 0.0, "leg_right_6_joint": 0.0},
        notes="The SRDF half_sitting sets the ankle rolls leg_*_6_joint to -0.001708, "
              "which rolls both soles by 1.7e-3 rad; they are set to 0 (feet flat).",
    ),
    "romeo": CatalogueEntry(
        urdf="romeo_description/urdf/romeo.urdf",
        srdf="romeo_description/srdf/romeo.srdf",
        free_flyer=True,
        frames={"left_foot": "l_sole", "right_foot": "r_sole",
                "left_hand": "l_gripper", "right_hand": "r_gripper",
                "waist": "body", "chest": "torso", "head": "HeadRollLink",
                "camera": "camera"},
        soles=("l_sole", "r_sole"),
        sole_size=SoleSize(0.14, 0.08, 0.055, 0.055,
                           "rectangle inscribed in the collision mesh LAnkleRoll.dae, whose "
                           "footprint spans x in [-0.089, 0.155], y in [-0.056, 0.071] "
                           "(left foot; mirrored for the right) around the sole frame"),
        hand_normals=((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        camera_on="gaze",
        locked_joints=tuple(f"{side}{joint}" for side in "LR" for joint in (
            "Hand", "Thumb1", "Thumb2", "Thumb3", "Finger12", "Finger13", "Finger21",
            "Finger22", "Finger23", "Finger31", "Finger32", "Finger33")),
        notes="The 24 hand joints (LHand, thumbs, fingers) carry massless links and have "
              "no velocity/effort limits: they make A singular, so they are locked at "
              "their half_sitting value (nv 61 -> 37).",
    ),
    "g1": CatalogueEntry(
        urdf="g1_description/urdf/g1_29dof_rev_1_0.urdf",
        srdf=None,
        free_flyer=True,
        frames={"left_foot": "left_sole", "right_foot": "right_sole",
                "left_hand": "left_rubber_hand", "right_hand": "right_rubber_hand",
                "waist": "pelvis", "chest": "torso_link", "head": "head_link",
                "camera": "camera"},
        soles=("left_sole", "right_sole"),
        sole_size=SoleSize(0.12, 0.05, 0.025, 0.025,
                           "the four 5 mm collision spheres under *_ankle_roll_link at "
                           "x = -0.05 (y = +-0.025) and x = 0.12 (y = +-0.03), z = -0.03; "
                           "the rectangle keeps the narrower heel width"),
        hand_normals=((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        added_frames=(AddedFrame("left_sole", "left_ankle_roll_link", (0.0, 0.0, -0.035)),
                      AddedFrame("right_sole", "right_ankle_roll_link", (0.0, 0.0, -0.035))),
        posture={"left_hip_pitch_joint": -0.1, "left_knee_joint": 0.3,
                 "left_ankle_pitch_joint": -0.2, "right_hip_pitch_joint": -0.1,
                 "right_knee_joint": 0.3, "right_ankle_pitch_joint": -0.2,
                 "left_shoulder_roll_joint": 0.15, "right_shoulder_roll_joint": -0.15,
                 "left_elbow_joint": 0.6, "right_elbow_joint": 0.6},
        camera_on="head_link",
        notes="No SRDF: standing posture with slightly bent knees (hip pitch -0.1, knee "
              "0.3, ankle pitch -0.2 rad: the pitches sum to 0 so the soles stay level) "
              "and the arms slightly away from the body. The URDF has no sole frame: "
              "left_sole/right_sole are added 0.035 m under the ankle roll links, on the "
              "bottom of the foot collision spheres.",
    ),
    "icub": CatalogueEntry(
        urdf="icub_description/robots/icub_reduced.urdf",
        srdf="icub_description/srdf/icub.srdf",
        free_flyer=True,
        frames={"left_foot": "l_sole", "right_foot": "r_sole",
                "left_hand": "l_gripper", "right_hand": "r_gripper",
                "waist": "base_link", "chest": "chest", "head": "head", "camera": "camera"},
        soles=("l_sole", "r_sole"),
        sole_size=SoleSize(0.125, 0.025, 0.028, 0.028,
                           "rectangle inscribed in the footprint of the collision mesh "
                           "icub_simple_collision_l_foot.dae: x in [-0.029, 0.127], "
                           "y in [-0.030, 0.031] around the sole frame"),
        hand_normals=((1.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
        camera_on="head",
        notes="The SRDF half_sitting has the whole robot pitched by 0.063 rad and turned "
              "by pi about z (base quaternion (0, 0, 1, 0)); the base is levelled and "
              "turned to face +x.",
    ),
    "simple_humanoid": CatalogueEntry(
        urdf="simple_humanoid_description/urdf/simple_humanoid.urdf",
        srdf="simple_humanoid_description/srdf/simple_humanoid.srdf",
        free_flyer=True,
        frames={"left_foot": "l_sole", "right_foot": "r_sole",
                "left_hand": "l_wrist", "right_hand": "r_wrist",
                "waist": "BODY", "chest": "torso", "head": "head", "camera": "camera"},
        soles=("l_sole", "r_sole"),
        sole_size=SoleSize(0.13, 0.10, 0.075, 0.055,
                           "the URDF has no geometry: HRP-2-like sole of 0.23 m x 0.13 m, "
                           "centred 1 cm outwards, chosen by dynstack"),
        hand_normals=((0.0, 0.0, -1.0), (0.0, 0.0, -1.0)),
        added_frames=(AddedFrame("l_sole", "l_ankle", (0.0, 0.0, 0.0)),
                      AddedFrame("r_sole", "r_ankle", (0.0, 0.0, 0.0)),
                      AddedFrame("head", "torso", (0.0, 0.0, 0.3))),
        position_limits={joint: (-np.pi, np.pi) for joint in (
            "LLEG_HIP_R", "LLEG_HIP_P", "LLEG_HIP_Y", "LLEG_KNEE", "LLEG_ANKLE_P", "LLEG_ANKLE_R",
            "RLEG_HIP_R", "RLEG_HIP_P", "RLEG_HIP_Y", "RLEG_KNEE", "RLEG_ANKLE_P", "RLEG_ANKLE_R")},
        camera_on="head",
        notes="A toy model without geometry. Its URDF leg limits are shuffled between "
              "joints (e.g. LLEG_KNEE upper 0.7, ANKLE_P lower 0) and exclude its own "
              "half_sitting; the leg position limits are replaced by [-pi, pi]. The soles "
              "are at the ankle frames (no foot geometry); 'head' is a frame added 0.3 m "
              "above the torso joint.",
    ),
    "ur5": CatalogueEntry(
        urdf="ur_description/urdf/ur5_robot.urdf",
        srdf=None,
        free_flyer=False,
        frames={"tool": "tool0", "waist": "base_link"},
        posture={"shoulder_lift_joint": -np.pi / 2, "elbow_joint": np.pi / 2,
                 "wrist_1_joint": -np.pi / 2, "wrist_2_joint": -np.pi / 2},
        notes="Fixed-base arm, no contact surface. q_ref is the usual 'up' posture "
              "(0, -pi/2, pi/2, -pi/2, -pi/2, 0): upper arm vertical, forearm horizontal, "
              "tool pointing down.",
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
    if entry.camera_on is not None:
        _add_forward_camera(model, q_ref, entry.camera_on)
    if entry.locked_joints:
        model, q_ref = _lock_joints(model, q_ref, entry.locked_joints)
    surfaces = _surfaces(entry)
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


def _add_forward_camera(model: pin.Model, q_ref: np.ndarray, parent: str) -> None:
    """Add the optical frame "camera" on ``parent``, looking along world +x at q_ref."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q_ref)
    parent_rotation = data.oMf[model.getFrameId(parent)].rotation
    _add_frame(model, AddedFrame("camera", parent, (0.0, 0.0, 0.0),
                                 parent_rotation.T @ OPTICAL_FROM_FORWARD))


def _lock_joints(model: pin.Model, q: np.ndarray,
                 joints: tuple[str, ...]) -> tuple[pin.Model, np.ndarray]:
    """The model without ``joints`` (fixed at their value in q) and q without them."""
    reduced = pin.buildReducedModel(model, [model.getJointId(joint) for joint in joints], q)
    reduced_q = np.empty(reduced.nq)
    for joint_id in range(1, reduced.njoints):
        joint = reduced.joints[joint_id]
        source = model.joints[model.getJointId(reduced.names[joint_id])]
        reduced_q[joint.idx_q:joint.idx_q + joint.nq] = q[source.idx_q:source.idx_q + source.nq]
    return reduced, reduced_q


def _replace_position_limits(model: pin.Model, limits: dict[str, tuple[float, float]]) -> None:
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    for joint, (low, high) in limits.items():
        index = model.joints[model.getJointId(joint)].idx_q
        lower[index], upper[index] = low, high
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper


def _surfaces(entry: CatalogueEntry) -> dict[str, ContactSurface]:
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
