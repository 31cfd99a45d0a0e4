"""Whether a robot survived a MuJoCo run: the verdict of a push-recovery study.

A run *survived* when every one of these holds (the constants below):

1. **the base stays up**: the base height (q[2]) never drops below HEIGHT_FRACTION of its
   height at t = 0, and the base's z axis never tilts more than TILT_LIMIT from its
   direction at t = 0;
2. **nothing but the planned contacts touches the world**: no robot surface touches
   the world (MuJoCo, the ``touch/<surface>`` columns) farther than GRACE_TIME from a
   cycle where it is one of the controller's active contacts (``planned/<surface>``: a
   sole still on the floor just after its contact is released, or touching just
   before the contact is made, is planned), and no joint origin of a
   body that carries no contact surface comes lower than CLEARANCE above the floor (the
   MuJoCo model gives collision geometry to the contact surfaces only, so a knee, hand or
   hip reaching the floor is seen through its joint);
3. **it ends at rest over its feet**: at the last cycle, the instantaneous capture point
   c + ċ/ω (ċ from the last two COM samples, ω = √(g/z)) lies inside the convex hull of
   the robot surfaces of the active contacts (the physical soles, not the controller's
   reduced rectangles), so a robot still tipping over when the run ends is not counted;
4. the run ended without an error (a MuJoCo instability, a solver failure).

:func:`verdict` returns the verdict with the earliest broken condition and its time
(conditions 1 and 2 before 3); :func:`fallen` tells a run it may stop, its verdict
reached.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from dynstack.sweep.capture import edge_distance, support_polygon

HEIGHT_FRACTION = 0.75  # of the base height at t = 0
TILT_LIMIT = 30.0  # degrees
CLEARANCE = 0.05  # m, lowest joint origin of a body without contact surface
GRACE_TIME = 0.1  # s, around an active contact, in which its surface may touch the world


def _quaternion_z(q) -> np.ndarray:
    """(3,) world z axis of the base whose free-flyer q has the quaternion q[3:7] (x, y, z, w)."""
    x, y, z, w = q[3:7] / np.linalg.norm(q[3:7])
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _surface_joints(robot) -> set[int]:
    model = robot.model
    return {model.frames[model.getFrameId(s.frame)].parentJoint for s in robot.surfaces.values()}


def _free_joint_heights(robot, qs) -> np.ndarray:
    """(N,) lowest height of the origins of the joints that carry no contact surface."""
    model, data = robot.model, robot.model.createData()
    joints = [j for j in range(2 if robot.has_free_flyer else 1, model.njoints)
              if j not in _surface_joints(robot)]
    heights = np.empty(len(qs))
    for i, q in enumerate(qs):
        pin.forwardKinematics(model, data, q)
        heights[i] = min(data.oMi[j].translation[2] for j in joints)
    return heights


def _unplanned_touches(log, t) -> np.ndarray:
    """(N,) whether some surface touches the world farther than GRACE_TIME from a cycle
    where it is planned (an active contact's)."""
    dt = float(t[1] - t[0]) if len(t) > 1 else 1.0
    reach = int(round(GRACE_TIME / dt))
    window = np.ones(2 * reach + 1)
    out = np.zeros(len(t), dtype=bool)
    for name in log.names("touch"):
        planned = np.convolve(np.asarray(log[f"planned/{name}"]) > 0, window, "same") > 0
        out |= (np.asarray(log[f"touch/{name}"]) > 0) & ~planned
    return out


def _first(mask) -> int | None:
    rows = np.flatnonzero(mask)
    return int(rows[0]) if rows.size else None


def fallen(q, q0) -> bool:
    """Condition 1 broken at the free-flyer configuration ``q`` (``q0``: at t = 0): what
    lets a run stop early, its verdict already reached."""
    tilt = np.degrees(np.arccos(np.clip(_quaternion_z(q) @ _quaternion_z(q0), -1, 1)))
    return bool(q[2] < HEIGHT_FRACTION * q0[2] or tilt > TILT_LIMIT)


def _sole_polygon(robot, q, contact_frames) -> np.ndarray:
    """The x-y convex hull of the robot surfaces on ``contact_frames`` at ``q``."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    points = []
    for surface in robot.surfaces.values():
        if surface.frame in contact_frames:
            placement = data.oMf[model.getFrameId(surface.frame)]
            points.extend(placement.act(p) for p in np.asarray(surface.points))
    return support_polygon(np.array(points))


def verdict(log, robot, contact_frames) -> dict:
    """``{"survived": bool, "reason": str, "time": s or NaN}`` of a MuJoCo run log (with
    the columns of :func:`dynstack.sim.mujoco.run_in_mujoco`) of ``robot``;
    ``contact_frames``: the frames of the controller's active contacts at the end."""
    t, q = np.asarray(log["t"]), np.asarray(log["q"])

    def failed(reason, row):
        return {"survived": False, "reason": reason, "time": float(t[row])}

    z0 = _quaternion_z(q[0])
    tilts = np.degrees(np.arccos(np.clip([_quaternion_z(x) @ z0 for x in q], -1, 1)))
    heights = _free_joint_heights(robot, q)
    breaks = [
        (_first(q[:, 2] < HEIGHT_FRACTION * q[0, 2]),
         f"base below {HEIGHT_FRACTION:g} of its initial height"),
        (_first(tilts > TILT_LIMIT), f"base tilted more than {TILT_LIMIT:g} degrees"),
        (_first(_unplanned_touches(log, t)),
         "a surface that is no active contact touched the world"),
        (_first(heights < CLEARANCE),
         f"a joint without contact surface came within {CLEARANCE * 1e3:.0f} mm of the floor"),
    ]
    broken = [(row, reason) for row, reason in breaks if row is not None]
    if broken:  # the earliest, so that a run stopped at its fall has the same verdict
        return failed(*min(broken, key=lambda b: b[0])[::-1])
    com = np.asarray(log["com"])
    if len(com) >= 2:
        dt = t[-1] - t[-2]
        height_com = com[-1, 2]
        omega = math.sqrt(np.linalg.norm(robot.gravity) / height_com)
        capture = com[-1, :2] + (com[-1, :2] - com[-2, :2]) / dt / omega
        polygon = _sole_polygon(robot, q[-1], contact_frames)
        towards = np.append(capture - com[-1, :2], 0.0)
        if np.linalg.norm(towards) > 0 and (
                edge_distance(polygon, com[-1, :2], towards) < np.linalg.norm(towards)):
            return failed("the capture point at the end lies outside the soles", len(t) - 1)
        if edge_distance(polygon, com[-1, :2], (1.0, 0.0)) == 0.0:
            return failed("the COM at the end lies outside the soles", len(t) - 1)
    return {"survived": True, "reason": "", "time": float("nan")}
