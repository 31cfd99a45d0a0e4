"""Small robots of the tests: URDFs of a box-footed biped whose sole is known in closed
form, and variants of it (geometry kinds, a fixed root, a loop, odd joints); a model with
a continuous and a spherical joint, built with Pinocchio's API (URDF has no spherical
joint). Imported as ``urdf_samples`` by tests/robot, ``robot.urdf_samples`` elsewhere."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

FOOT_BOX = (0.2, 0.1, 0.04)
"""Size (x, y, z) [m] of each foot's box."""
FOOT_BOX_CENTRE = (0.03, 0.0, -0.06)
"""Centre of the box in the foot link's frame."""
SOLE = {"forward": 0.13, "backward": 0.07, "half_width": 0.05, "height": -0.08}
"""The sole rectangle those give in the foot frame."""

_INERTIAL = """<inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>
      <inertia ixx="{i}" iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>"""


def _link(name: str, mass: float, z: float = 0.0, geometry: str = "") -> str:
    return (f'  <link name="{name}">{_INERTIAL.format(z=z, mass=mass, i=0.01 * mass)}'
            f"{geometry}</link>\n")


def _joint(name: str, parent: str, child: str, xyz: str, kind: str = "revolute",
           axis: str = "0 1 0") -> str:
    limit = ('<limit lower="-2" upper="2" effort="100" velocity="10"/>'
             if kind in ("revolute", "prismatic") else
             '<limit effort="100" velocity="10"/>' if kind == "continuous" else "")
    return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}"/><axis xyz="{axis}"/>{limit}'
            "</joint>\n")


def biped_urdf(foot_geometry: str = "collision", root_world: bool = False,
               extra: str = "", name: str = "box_biped", knee_kind: str = "revolute",
               foot_box=FOOT_BOX) -> str:
    """The biped's URDF text. ``foot_geometry``: "collision", "visual", "both" (a smaller
    visual box too) or "none"; ``root_world``: fixed to a ``world`` link; ``extra``: more
    URDF elements."""
    box = " ".join(map(str, foot_box))
    centre = " ".join(map(str, FOOT_BOX_CENTRE))
    collision = f'<collision><origin xyz="{centre}"/><geometry><box size="{box}"/></geometry></collision>'
    visual = f'<visual><origin xyz="{centre}"/><geometry><box size="{box}"/></geometry></visual>'
    small = '<visual><origin xyz="0 0 -0.02"/><geometry><box size="0.05 0.05 0.04"/></geometry></visual>'
    foot = {"collision": collision, "visual": visual, "both": small + collision,
            "none": ""}[foot_geometry]
    parts = [f'<robot name="{name}">\n']
    if root_world:
        parts.append('  <link name="world"/>\n')
        parts.append('  <joint name="fix" type="fixed"><parent link="world"/>'
                     '<child link="pelvis"/><origin xyz="0 0 1"/></joint>\n')
    parts.append(_link("pelvis", 10.0, 0.05))
    for side, y in (("l", 0.1), ("r", -0.1)):
        parts.append(_link(f"{side}_thigh", 3.0, -0.2))
        parts.append(_link(f"{side}_shin", 2.0, -0.2))
        parts.append(_link(f"{side}_foot", 1.0, -0.05, foot))
        parts.append(_joint(f"{side}_hip", "pelvis", f"{side}_thigh", f"0 {y} -0.05"))
        parts.append(_joint(f"{side}_knee", f"{side}_thigh", f"{side}_shin", "0 0 -0.4",
                            kind=knee_kind))
        parts.append(_joint(f"{side}_ankle", f"{side}_shin", f"{side}_foot", "0 0 -0.4"))
    parts.append(extra)
    parts.append("</robot>\n")
    return "".join(parts)


FEET = {"left_foot": "l_foot", "right_foot": "r_foot"}
STANDING_PELVIS_HEIGHT = 0.05 + 0.4 + 0.4 + 0.08
"""Height of the pelvis origin with straight legs and the soles on z = 0."""


def wheel_and_ball_model(free_flyer: bool = False) -> pin.Model:
    """A base (free flyer or fixed) carrying a continuous wheel (RUBY) and a spherical
    shoulder with a revolute elbow, and a frame "tip" at the end of the forearm."""
    model = pin.Model()
    base = 0
    if free_flyer:
        base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
        model.appendBodyToJoint(base, pin.Inertia.FromBox(5.0, 0.3, 0.3, 0.2), pin.SE3.Identity())
    wheel = model.addJoint(base, pin.JointModelRUBY(),
                           pin.SE3(np.eye(3), np.array([0.0, 0.2, 0.0])), "wheel")
    model.appendBodyToJoint(wheel, pin.Inertia.FromCylinder(1.0, 0.1, 0.04),
                            pin.SE3(np.eye(3), np.array([0.01, 0.0, 0.02])))
    ball = model.addJoint(base, pin.JointModelSpherical(),
                          pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])), "ball")
    model.appendBodyToJoint(ball, pin.Inertia.FromBox(2.0, 0.1, 0.1, 0.4),
                            pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.2])))
    elbow = model.addJoint(ball, pin.JointModelRY(),
                           pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.4])), "elbow")
    model.appendBodyToJoint(elbow, pin.Inertia.FromBox(1.0, 0.05, 0.05, 0.3),
                            pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.15])))
    model.addFrame(pin.Frame("tip", elbow, 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.3])),
                             pin.FrameType.OP_FRAME))
    lower, upper = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    if free_flyer:
        lower[:3], upper[:3] = -1.0, 1.0
    elbow_q = model.joints[elbow].idx_q
    lower[elbow_q], upper[elbow_q] = -1.5, 2.0
    model.lowerPositionLimit, model.upperPositionLimit = lower, upper
    model.velocityLimit = np.full(model.nv, 5.0)
    model.effortLimit = np.full(model.nv, 50.0)
    return model


def random_state(model: pin.Model, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A reproducible (q, v): q = neutral ⊕ a normal tangent step (every joint's unit
    coordinates stay unit), the one-coordinate joints clipped into their limits."""
    rng = np.random.default_rng(seed)
    q = pin.integrate(model, pin.neutral(model), 1.5 * rng.normal(size=model.nv))
    for joint in model.joints[1:]:
        if joint.nq == joint.nv == 1:
            i = joint.idx_q
            q[i] = np.clip(q[i], model.lowerPositionLimit[i], model.upperPositionLimit[i])
    return q, rng.normal(size=model.nv)
