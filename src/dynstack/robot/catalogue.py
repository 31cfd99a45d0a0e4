"""The robot catalogue: descriptions of offline models of the `example-robot-data` wheel.

example-robot-data 6.0.0 ships URDF/SRDF/meshes under the installed distribution's
``cmeel.prefix/share/example-robot-data/robots`` and no Python loader; this module
locates that folder through ``importlib.metadata``. Each entry of :data:`CATALOGUE` is
a description, the keywords of :func:`dynstack.robot.loader.load_robot` (the same as a
TOML file's) with ``urdf`` and ``srdf`` relative to that folder:

* the free-flyer root for the humanoids (their URDF root is not ``world``), the fixed
  base for ``ur5``; a few added frames where the URDF lacks one (soles of g1,
  head/camera of g1 and simple_humanoid);
* the standing reference posture ``q_ref``: the SRDF ``half_sitting`` where there is
  one (talos, romeo, icub, simple_humanoid), a documented posture otherwise (g1, ur5);
  humanoids are then levelled and put on the ground;
* role -> frame names and the named contact surfaces with the real foot sizes.

Conventions of every humanoid: sole frames have z up (normal of the ground) and x
forward; the "camera" role is an optical frame (z forward, x right, y down); each hand
surface is a 6 cm x 3 cm rectangle centred on the hand frame, its normal being the
hand-frame axis that points away from the elbow along the forearm at ``q_ref`` (the
hand pressing onto a table), its long side across the forearm.
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import numpy as np

from dynstack.robot.building import stand_on_ground
from dynstack.robot.loader import load_robot
from dynstack.robot.soles import rectangle_corners

__all__ = ["CATALOGUE", "HAND_SURFACE_SIZE", "load_robot", "package_dirs", "robot_names",
           "robots_folder", "stand_on_ground"]

HAND_SURFACE_SIZE = (0.06, 0.03)
"""Length and width [m] of the hand contact rectangle."""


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


def hand_corners(normal) -> list[list[float]]:
    """Corners of the hand rectangle (:data:`HAND_SURFACE_SIZE`), centred on the frame
    origin, orthogonal to ``normal``."""
    normal = np.asarray(normal, dtype=float)
    length_axis = np.roll(np.abs(normal), 1)
    width_axis = np.cross(normal, length_axis)
    half_length, half_width = 0.5 * HAND_SURFACE_SIZE[0], 0.5 * HAND_SURFACE_SIZE[1]
    return [list(sx * half_length * length_axis + sy * half_width * width_axis)
            for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))]


def _contact_surfaces(frames: dict[str, str], sole: tuple[float, float, float, float],
                      hand_normal: tuple[float, float, float]) -> dict:
    """The surfaces of a humanoid: both soles, the (forward, backward, left, right)
    rectangle on the foot frames, and both hands."""
    corners = rectangle_corners(*sole).tolist()
    surfaces = {f"{side}_sole": (frames[f"{side}_foot"], corners, (0.0, 0.0, 1.0))
                for side in ("left", "right")}
    for side in ("left", "right"):
        surfaces[f"{side}_hand"] = (frames[f"{side}_hand"], hand_corners(hand_normal),
                                    hand_normal)
    return surfaces


_TALOS_FRAMES = {"left_foot": "left_sole_link", "right_foot": "right_sole_link",
                 "left_hand": "gripper_left_base_link", "right_hand": "gripper_right_base_link",
                 "waist": "base_link", "chest": "torso_2_link", "head": "head_2_link",
                 "camera": "rgbd_rgb_optical_frame"}
_ROMEO_FRAMES = {"left_foot": "l_sole", "right_foot": "r_sole",
                 "left_hand": "l_gripper", "right_hand": "r_gripper",
                 "waist": "body", "chest": "torso", "head": "HeadRollLink", "camera": "camera"}
_G1_FRAMES = {"left_foot": "left_sole", "right_foot": "right_sole",
              "left_hand": "left_rubber_hand", "right_hand": "right_rubber_hand",
              "waist": "pelvis", "chest": "torso_link", "head": "head_link", "camera": "camera"}
_ICUB_FRAMES = {"left_foot": "l_sole", "right_foot": "r_sole",
                "left_hand": "l_gripper", "right_hand": "r_gripper",
                "waist": "base_link", "chest": "chest", "head": "head", "camera": "camera"}
_SIMPLE_HUMANOID_FRAMES = {"left_foot": "l_sole", "right_foot": "r_sole",
                           "left_hand": "l_wrist", "right_hand": "r_wrist",
                           "waist": "BODY", "chest": "torso", "head": "head", "camera": "camera"}

CATALOGUE: dict[str, dict] = {
    "talos": {
        "urdf": "talos_data/robots/talos_reduced.urdf",
        "srdf": "talos_data/srdf/talos.srdf",
        "q_ref": "half_sitting",
        "frames": _TALOS_FRAMES,
        # sole: TSID/inria_wbc Talos contact constants lxp, lxn, lyp, lyn; the collision
        # mesh ankle_X_collision.stl spans x in [-0.116, 0.105], y in [-0.067, 0.067]
        "surfaces": _contact_surfaces(_TALOS_FRAMES, (0.10, 0.11, 0.069, 0.069),
                                      (0.0, 0.0, -1.0)),
        "posture": {"leg_left_6_joint": 0.0, "leg_right_6_joint": 0.0},
        "notes": "The SRDF half_sitting sets the ankle rolls leg_*_6_joint to -0.001708, "
                 "which rolls both soles by 1.7e-3 rad; they are set to 0 (feet flat).",
    },
    "romeo": {
        "urdf": "romeo_description/urdf/romeo.urdf",
        "srdf": "romeo_description/srdf/romeo.srdf",
        "q_ref": "half_sitting",
        "frames": _ROMEO_FRAMES,
        # sole: rectangle inscribed in the collision mesh LAnkleRoll.dae, whose footprint
        # spans x in [-0.089, 0.155], y in [-0.056, 0.071] (left foot; mirrored for the
        # right) around the sole frame
        "surfaces": _contact_surfaces(_ROMEO_FRAMES, (0.14, 0.08, 0.055, 0.055),
                                      (1.0, 0.0, 0.0)),
        "camera_on": "gaze",
        "locked_joints": [f"{side}{joint}" for side in "LR" for joint in (
            "Hand", "Thumb1", "Thumb2", "Thumb3", "Finger12", "Finger13", "Finger21",
            "Finger22", "Finger23", "Finger31", "Finger32", "Finger33")],
        "notes": "The 24 hand joints (LHand, thumbs, fingers) carry massless links and have "
                 "no velocity/effort limits: they make A singular, so they are locked at "
                 "their half_sitting value (nv 61 -> 37).",
    },
    "g1": {
        "urdf": "g1_description/urdf/g1_29dof_rev_1_0.urdf",
        "frames": _G1_FRAMES,
        # sole: the four 5 mm collision spheres under *_ankle_roll_link at x = -0.05
        # (y = +-0.025) and x = 0.12 (y = +-0.03), z = -0.03; the rectangle keeps the
        # narrower heel width
        "surfaces": _contact_surfaces(_G1_FRAMES, (0.12, 0.05, 0.025, 0.025), (1.0, 0.0, 0.0)),
        "added_frames": {"left_sole": ("left_ankle_roll_link", (0.0, 0.0, -0.035)),
                         "right_sole": ("right_ankle_roll_link", (0.0, 0.0, -0.035))},
        "posture": {"left_hip_pitch_joint": -0.1, "left_knee_joint": 0.3,
                    "left_ankle_pitch_joint": -0.2, "right_hip_pitch_joint": -0.1,
                    "right_knee_joint": 0.3, "right_ankle_pitch_joint": -0.2,
                    "left_shoulder_roll_joint": 0.15, "right_shoulder_roll_joint": -0.15,
                    "left_elbow_joint": 0.6, "right_elbow_joint": 0.6},
        "camera_on": "head_link",
        "notes": "No SRDF: standing posture with slightly bent knees (hip pitch -0.1, knee "
                 "0.3, ankle pitch -0.2 rad: the pitches sum to 0 so the soles stay level) "
                 "and the arms slightly away from the body. The URDF has no sole frame: "
                 "left_sole/right_sole are added 0.035 m under the ankle roll links, on the "
                 "bottom of the foot collision spheres.",
    },
    "icub": {
        "urdf": "icub_description/robots/icub_reduced.urdf",
        "srdf": "icub_description/srdf/icub.srdf",
        "q_ref": "half_sitting",
        "frames": _ICUB_FRAMES,
        # sole: rectangle inscribed in the footprint of the collision mesh
        # icub_simple_collision_l_foot.dae: x in [-0.029, 0.127], y in [-0.030, 0.031]
        "surfaces": _contact_surfaces(_ICUB_FRAMES, (0.125, 0.025, 0.028, 0.028),
                                      (1.0, 0.0, 0.0)),
        "camera_on": "head",
        "notes": "The SRDF half_sitting has the whole robot pitched by 0.063 rad and turned "
                 "by pi about z (base quaternion (0, 0, 1, 0)); the base is levelled and "
                 "turned to face +x.",
    },
    "simple_humanoid": {
        "urdf": "simple_humanoid_description/urdf/simple_humanoid.urdf",
        "srdf": "simple_humanoid_description/srdf/simple_humanoid.srdf",
        "q_ref": "half_sitting",
        "frames": _SIMPLE_HUMANOID_FRAMES,
        # sole: the URDF has no geometry: HRP-2-like sole of 0.23 m x 0.13 m, centred
        # 1 cm outwards, chosen by dynstack
        "surfaces": _contact_surfaces(_SIMPLE_HUMANOID_FRAMES, (0.13, 0.10, 0.075, 0.055),
                                      (0.0, 0.0, -1.0)),
        "added_frames": {"l_sole": ("l_ankle", (0.0, 0.0, 0.0)),
                         "r_sole": ("r_ankle", (0.0, 0.0, 0.0)),
                         "head": ("torso", (0.0, 0.0, 0.3))},
        "position_limits": {joint: (-np.pi, np.pi) for joint in (
            "LLEG_HIP_R", "LLEG_HIP_P", "LLEG_HIP_Y", "LLEG_KNEE", "LLEG_ANKLE_P", "LLEG_ANKLE_R",
            "RLEG_HIP_R", "RLEG_HIP_P", "RLEG_HIP_Y", "RLEG_KNEE", "RLEG_ANKLE_P", "RLEG_ANKLE_R")},
        "camera_on": "head",
        "notes": "A toy model without geometry. Its URDF leg limits are shuffled between "
                 "joints (e.g. LLEG_KNEE upper 0.7, ANKLE_P lower 0) and exclude its own "
                 "half_sitting; the leg position limits are replaced by [-pi, pi]. The soles "
                 "are at the ankle frames (no foot geometry); 'head' is a frame added 0.3 m "
                 "above the torso joint.",
    },
    "ur5": {
        "urdf": "ur_description/urdf/ur5_robot.urdf",
        "frames": {"tool": "tool0", "waist": "base_link"},
        "posture": {"shoulder_lift_joint": -np.pi / 2, "elbow_joint": np.pi / 2,
                    "wrist_1_joint": -np.pi / 2, "wrist_2_joint": -np.pi / 2},
        "notes": "Fixed-base arm (its URDF root link is world), no contact surface. q_ref "
                 "is the usual 'up' posture (0, -pi/2, pi/2, -pi/2, -pi/2, 0): upper arm "
                 "vertical, forearm horizontal, tool pointing down.",
    },
}
"""Catalogue name -> description (the keywords of ``load_robot``, plus ``urdf``)."""


def robot_names() -> list[str]:
    """Names accepted by :func:`load_robot`."""
    return list(CATALOGUE)
