"""Sizes and joint groups of a humanoid, measured from its model and roles.

The scenarios are written on these (never on one robot's frame names, joint names or
distances): a :class:`Body` reads the kinematic tree between the roles of
``robot.frames`` (waist, chest, head, hands, feet) and the sole surfaces
(``robot.surfaces["left_sole"]``, ``["right_sole"]``), at the reference posture
``robot.q_ref``. Lengths are sums of the distances between consecutive joint origins
along a chain (its length stretched straight, independent of the posture); positions
are world positions at ``q_ref``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

SIDES = ("left", "right")

VERTICAL = 0.85
"""|z| of a joint's unit world axis above which :meth:`Body.yaw_range` counts it as a yaw."""

COINCIDENT = 1e-2
"""m: joint origins closer than this are one articulation (e.g. a two-axis elbow)."""


def lateral(side: str) -> float:
    """+1 for the left side, −1 for the right: the sign of world y on that side."""
    return 1.0 if side == "left" else -1.0


@dataclass(frozen=True)
class Limb:
    """One arm or leg: its joints from the trunk to the end frame, and where they are.

    Attributes:
        joints: actuated joint names from the root of the limb to its end, in tree order.
        origins: (len(joints), 3) world positions of their origins at ``q_ref``.
        end: (3,) world position of the end frame (hand or sole) at ``q_ref``.
        length: the chain's straight length, root joint origin to the end frame [m].
    """

    joints: tuple[str, ...]
    origins: np.ndarray
    end: np.ndarray
    length: float

    @property
    def root(self) -> np.ndarray:
        """(3,) origin of the limb's first joint (the shoulder or the hip)."""
        return self.origins[0]

    def middle_joint(self) -> int:
        """Index of the elbow or the knee: among the joints farthest from both ends (whose
        smaller distance to the first joint's origin and to the last joint's is the
        largest), the last of those whose origins coincide within COINCIDENT (a joint
        with two axes is two joints at one origin)."""
        to_root = np.linalg.norm(self.origins - self.origins[0], axis=1)
        to_tip = np.linalg.norm(self.origins - self.origins[-1], axis=1)
        index = int(np.argmax(np.minimum(to_root, to_tip)))
        while (index + 1 < len(self.joints)
               and np.linalg.norm(self.origins[index + 1] - self.origins[index]) < COINCIDENT):
            index += 1
        return index


@dataclass(frozen=True)
class Sole:
    """A sole rectangle's extent in its frame (x forward, y left) [m]."""

    frame: str
    forward: float
    backward: float
    left: float
    right: float

    @property
    def length(self) -> float:
        return self.forward + self.backward

    @property
    def width(self) -> float:
        return self.left + self.right


class Body:
    """What the scenarios measure on a humanoid ``robot`` (a free-flyer Robot).

    Attributes:
        arms, legs: side -> :class:`Limb`, the chains from the chest to each hand and
            from the waist to each foot.
        trunk: joints from the waist to the chest; neck: from the chest to the head.
        soles: side -> :class:`Sole` of ``robot.surfaces[f"{side}_sole"]``.
        leg_length: mean straight length of the legs (hip joint to sole) [m].
        arm_length: mean straight length of the arms (shoulder joint to hand) [m].
        height: highest frame origin above the lowest sole at ``q_ref`` [m].

    Raises:
        ValueError: a missing role or sole surface, or a hand (foot) frame that is not
            below the chest (waist) in the kinematic tree.
    """

    ROLES = ("left_foot", "right_foot", "left_hand", "right_hand", "waist", "chest", "head")

    def __init__(self, robot) -> None:
        missing = [role for role in self.ROLES if role not in robot.frames]
        missing += [f"surface {side}_sole" for side in SIDES
                    if f"{side}_sole" not in robot.surfaces]
        if missing:
            raise ValueError(f"{robot.name} lacks {', '.join(missing)}: the scenarios need the "
                             f"roles {', '.join(self.ROLES)} and the left_sole and right_sole "
                             "surfaces")
        self.robot = robot
        model = robot.model
        self._data = model.createData()
        pin.framesForwardKinematics(model, self._data, robot.q_ref)
        frames = robot.frames
        self.arms = {side: self._limb(frames["chest"], frames[f"{side}_hand"])
                     for side in SIDES}
        self.legs = {side: self._limb(frames["waist"], robot.surfaces[f"{side}_sole"].frame)
                     for side in SIDES}
        self.trunk = self._joints_between(frames["waist"], frames["chest"])
        self.neck = self._joints_between(frames["chest"], frames["head"])
        self.soles = {side: _sole(robot.surfaces[f"{side}_sole"]) for side in SIDES}
        self.leg_length = float(np.mean([leg.length for leg in self.legs.values()]))
        self.arm_length = float(np.mean([arm.length for arm in self.arms.values()]))
        ground = min(leg.end[2] for leg in self.legs.values())
        self.height = float(max(p.translation[2] for p in self._data.oMf) - ground)

    def position(self, frame: str) -> np.ndarray:
        """(3,) world position of ``frame`` at ``q_ref``."""
        return self._data.oMf[self._frame_id(frame)].translation.copy()

    def shoulder(self, side: str) -> np.ndarray:
        """(3,) origin of the first joint of the ``side`` arm at ``q_ref``."""
        return self.arms[side].root.copy()

    def knee(self, side: str) -> np.ndarray:
        """(3,) origin of the ``side`` knee (:meth:`Limb.middle_joint`) at ``q_ref``."""
        leg = self.legs[side]
        return leg.origins[leg.middle_joint()].copy()

    def forward_reach(self, side: str) -> float:
        """How far (m) in front of the ``side`` ankle the leg's root can go with the sole
        flat: the leg's straight length from its root to the ankle (the joint after the
        knee, :meth:`Limb.middle_joint`; the sum of the distances between consecutive
        joint origins) times the sine of the shank's largest forward lean, its lean at
        ``q_ref`` (the knee origin from the ankle's, in the x-z plane) plus the ankle
        joint's range from ``q_ref`` towards dorsiflexion (the limit that turns the sole
        toe-up about the world y axis). A leg bent at the knee reaches less.

        Raises:
            ValueError: the ankle joint does not turn the sole about the world y axis.
        """
        leg = self.legs[side]
        ankle = leg.middle_joint() + 1
        model, q = self.robot.model, self.robot.q_ref
        pin.computeJointJacobians(model, self._data, q)
        joint = model.joints[model.getJointId(leg.joints[ankle])]
        toe_up = -np.sign(self._data.J[4, joint.idx_v])  # rotation about −y lifts the toe
        if toe_up == 0:
            raise ValueError(f"the {side} ankle of {self.robot.name} ({leg.joints[ankle]}) "
                             "does not pitch the sole about the world y axis")
        limit = model.upperPositionLimit if toe_up > 0 else model.lowerPositionLimit
        dorsiflexion = abs(limit[joint.idx_q] - q[joint.idx_q])
        shank = leg.origins[ankle - 1] - leg.origins[ankle]
        lean = math.atan2(shank[0], shank[2]) + dorsiflexion
        straight = float(np.linalg.norm(np.diff(leg.origins[:ankle + 1], axis=0), axis=1).sum())
        return straight * math.sin(min(lean, math.pi / 2))

    def yaw_range(self, side: str) -> tuple[float, float]:
        """(lowest, highest) rotation of the ``side`` sole about the vertical from
        ``q_ref`` that the leg's yaw joints allow: the sums, over the leg joints whose
        axis is within VERTICAL of the world z axis at ``q_ref``, of their position
        limits' distances to their ``q_ref`` value (signed by the axis direction)."""
        model, q = self.robot.model, self.robot.q_ref
        pin.computeJointJacobians(model, self._data, q)
        lowest = highest = 0.0
        for joint in self.legs[side].joints:
            joint_model = model.joints[model.getJointId(joint)]
            axis_z = self._data.J[5, joint_model.idx_v]
            if abs(axis_z) < VERTICAL:
                continue
            below = model.lowerPositionLimit[joint_model.idx_q] - q[joint_model.idx_q]
            above = model.upperPositionLimit[joint_model.idx_q] - q[joint_model.idx_q]
            low, high = sorted((below * np.sign(axis_z), above * np.sign(axis_z)))
            lowest, highest = lowest + low, highest + high
        return float(lowest), float(highest)

    def joint_names(self, *groups: str) -> list[str]:
        """The joints of ``groups`` among "trunk", "neck", "left_arm", "right_arm",
        "left_leg", "right_leg", in that order of the arguments."""
        chains = {"trunk": self.trunk, "neck": self.neck,
                  **{f"{side}_arm": self.arms[side].joints for side in SIDES},
                  **{f"{side}_leg": self.legs[side].joints for side in SIDES}}
        unknown = [group for group in groups if group not in chains]
        if unknown:
            raise ValueError(f"unknown joint groups {unknown}; expected among {list(chains)}")
        return [joint for group in groups for joint in chains[group]]

    def actuated_configuration(self, q: np.ndarray) -> np.ndarray:
        """The actuated joints' part of the configuration ``q`` (without the free
        flyer's 7 coordinates): what a posture reference over all joints takes."""
        return np.array(q[7 if self.robot.has_free_flyer else 0:], dtype=float)

    # ---------------------------------------------------------------- internals
    def _frame_id(self, frame: str) -> int:
        if not self.robot.model.existFrame(frame):
            raise ValueError(f"unknown frame {frame!r} for {self.robot.name}")
        return self.robot.model.getFrameId(frame)

    def _joints_between(self, start: str, end: str) -> tuple[str, ...]:
        """Actuated joints on the tree path from frame ``start``'s joint down to frame
        ``end`` (``start``'s joint excluded); ValueError unless ``start`` is above ``end``."""
        return tuple(self.robot.model.names[j] for j in self._joint_ids_between(start, end))

    def _joint_ids_between(self, start: str, end: str) -> list[int]:
        model = self.robot.model
        first = model.frames[self._frame_id(start)].parentJoint
        joint = model.frames[self._frame_id(end)].parentJoint
        path = []
        while joint != first:
            if joint == 0:
                raise ValueError(f"frame {end!r} is not below frame {start!r} in the "
                                 f"kinematic tree of {self.robot.name}")
            path.append(joint)
            joint = model.parents[joint]
        root_nv = 6 if self.robot.has_free_flyer else 0
        return [j for j in reversed(path) if model.joints[j].idx_v >= root_nv]

    def _limb(self, start: str, end: str) -> Limb:
        ids = self._joint_ids_between(start, end)
        if not ids:
            raise ValueError(f"no joint between {start!r} and {end!r} on {self.robot.name}")
        origins = np.array([self._data.oMi[j].translation for j in ids])
        tip = self.position(end)
        points = np.vstack([origins, tip])
        length = float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())
        names = tuple(self.robot.model.names[j] for j in ids)
        return Limb(names, origins, tip, length)


def _sole(surface) -> Sole:
    points = np.asarray(surface.points)
    return Sole(surface.frame, float(points[:, 0].max()), float(-points[:, 0].min()),
                float(points[:, 1].max()), float(-points[:, 1].min()))


IK_ITERATIONS = 200
"""Gauss-Newton steps of :func:`reach_posture`."""

IK_DAMPING = 1e-2
"""Damping (squared, on the normal equations) of the :func:`reach_posture` steps."""

IK_LIMIT_MARGIN = 0.05
"""rad kept between a :func:`reach_posture` joint and its position limits."""

IK_CENTRING = 0.1
"""Gain of the pull of :func:`reach_posture`'s joints towards the middle of their ranges
(in the null space of its targets, when ``centre`` is set)."""


def reach_posture(robot, q: np.ndarray, targets, joints, axis=None, direction=None,
                  centre: bool = False) -> np.ndarray:
    """A configuration that puts frames at positions moving ``joints`` only.

    ``targets`` is a list of ``(frame, position, weight)``; the first frame may also
    turn its axis ``axis`` (frame coordinates) along the world ``direction`` (rows
    ``direction × (R axis)``). Damped Gauss-Newton steps from ``q`` on the weighted
    world errors, each joint clipped to its position limits less ``IK_LIMIT_MARGIN``.
    The steps are least-norm, so the joints stay as close to ``q`` as the targets
    allow; with ``centre`` they are also pulled towards the middle of their ranges in
    the targets' null space (``IK_CENTRING``). Returns the new (nq,) configuration; a
    target may be out of reach (the result is then the closest the steps came).
    """
    model = robot.model
    data = model.createData()
    frame_ids = [model.getFrameId(frame) for frame, _, _ in targets]
    ids = [model.getJointId(joint) for joint in joints]
    idx_q = np.array([model.joints[j].idx_q for j in ids])
    idx_v = np.array([model.joints[j].idx_v for j in ids])
    lower = model.lowerPositionLimit[idx_q] + IK_LIMIT_MARGIN
    upper = np.maximum(lower, model.upperPositionLimit[idx_q] - IK_LIMIT_MARGIN)
    middle, half_range = (lower + upper) / 2, np.maximum((upper - lower) / 2, 1e-3)
    q = np.array(q, dtype=float)
    q[idx_q] = np.clip(q[idx_q], lower, upper)
    for _ in range(IK_ITERATIONS):
        pin.framesForwardKinematics(model, data, q)
        pin.computeJointJacobians(model, data, q)
        error, rows = [], []
        for k, (frame_id, (_, position, weight)) in enumerate(zip(frame_ids, targets)):
            placement = data.oMf[frame_id]
            jacobian = pin.getFrameJacobian(model, data, frame_id,
                                            pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:, idx_v]
            error.append(weight * (np.asarray(position, dtype=float) - placement.translation))
            rows.append(weight * jacobian[:3])
            if k == 0 and axis is not None:
                world_axis = placement.rotation @ np.asarray(axis, dtype=float)
                target = np.asarray(direction, dtype=float)
                # the residual a × t moves as d(a × t) = [t]× [a]× ω: the step asks −(a × t)
                error.append(weight * np.cross(target, world_axis))
                rows.append(weight * pin.skew(target) @ pin.skew(world_axis) @ jacobian[3:])
        e, J = np.concatenate(error), np.vstack(rows)
        inverse = J.T @ np.linalg.inv(J @ J.T + IK_DAMPING * np.eye(len(e)))
        step = inverse @ e
        if centre:
            pull = IK_CENTRING * (middle - q[idx_q]) / half_range
            step += pull - inverse @ (J @ pull)
        q[idx_q] = np.clip(q[idx_q] + step, lower, upper)
    return q
