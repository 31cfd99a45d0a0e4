"""The footstep plan of a walk: where each foot lands and when.

A walk starts and ends in double support with the feet side by side. A centreline pose
P_k = (x, y, yaw) advances at every step by the displacement (``stride``, ``lateral``,
``turn / steps``) in its own frame, along the chord of the arc when it turns:

    yaw_k = yaw_{k−1} + Δ,   (x, y)_k = (x, y)_{k−1} + R(yaw_{k−1} + Δ/2) (stride, lateral)

Step k (1..N) puts the swing foot (sides alternate) at P_k offset sideways by
± (w + |lateral|) / 2, w the initial distance between the soles; a closing step N+1 then
puts the other foot beside it, w apart. Forward, each foot lands ``stride`` ahead of the
other (the first foot moves ``stride``, the others 2 ``stride``); sideways, the leading
foot steps out and the trailing one follows, the feet never closer than w. The first
swing foot is the leading side of a sideways walk, the inner side of a turn, the right
foot of a straight walk.

Timeline (s): an initial double support ``start``, then for every step a single support
``single_support`` (the swing) and a double support ``double_support``, and a final
``settle`` after the closing step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SIDES = ("left", "right")
SIDE_SIGN = {"left": 1.0, "right": -1.0}


@dataclass(frozen=True)
class Footstep:
    """One step: the ``side`` foot leaves the ground at ``lift`` and lands at
    ``touchdown`` with its sole frame at (x, y) on the ground, heading ``yaw`` (rad)."""

    side: str
    x: float
    y: float
    yaw: float
    lift: float
    touchdown: float

    @property
    def pose(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw])


def _pose(argname: str, value) -> np.ndarray:
    pose = np.array(value, dtype=float)
    if pose.shape != (3,) or not np.isfinite(pose).all():
        raise ValueError(f"{argname} must be a finite (x, y, yaw), got {value!r}")
    return pose


def _duration(argname: str, value, allow_zero: bool = False) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{argname} must be a number of seconds, got {value!r}") from None
    if not math.isfinite(number) or number < 0 or (number == 0 and not allow_zero):
        raise ValueError(f"{argname} must be a {'non-negative' if allow_zero else 'positive'} "
                         f"number of seconds, got {value!r}")
    return number


def _offset(pose: np.ndarray, forward: float, left: float) -> np.ndarray:
    """``pose`` moved by (forward, left) in its own frame, same yaw."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * forward - s * left, pose[1] + s * forward + c * left, pose[2]])


@dataclass(frozen=True)
class FootstepPlan:
    """The initial sole poses, the steps (the closing one last) and the timeline.

    ``initial``: side -> (x, y, yaw) of the sole frames at t = 0. ``end``: the time the
    walk ends (after ``settle``).
    """

    initial: dict
    steps: tuple
    single_support: float
    double_support: float
    start: float
    settle: float

    @property
    def end(self) -> float:
        last = self.steps[-1].touchdown if self.steps else 0.0
        return last + self.double_support + self.settle

    def final_poses(self) -> dict:
        """side -> (x, y, yaw) of the soles once the walk is over."""
        poses = {side: np.array(pose, dtype=float) for side, pose in self.initial.items()}
        for step in self.steps:
            poses[step.side] = step.pose
        return poses

    def stance_sequence(self) -> list[tuple[float, float, dict]]:
        """[(t_from, t_to, {side: pose of every foot on the ground})] over [0, end]."""
        poses = {side: np.array(pose, dtype=float) for side, pose in self.initial.items()}
        out, t = [], 0.0
        for step in self.steps:
            out.append((t, step.lift, dict(poses)))
            out.append((step.lift, step.touchdown,
                        {s: p for s, p in poses.items() if s != step.side}))
            poses[step.side] = step.pose
            t = step.touchdown
        out.append((t, self.end, dict(poses)))
        return out

    def zmp_reference(self, times, sole_centres: dict, start_point) -> np.ndarray:
        """(n, 2) ZMP reference at ``times``: ``start_point`` (x, y) until half of ``start``,
        then linearly to the centre of the first stance sole by ``start``; on the stance
        sole's centre in single support; linearly from one sole's centre to the other's
        over each double support; after the closing step, linearly over
        ``double_support`` to the final midpoint of the sole centres moved by the offset
        of ``start_point`` from the initial one (turned with the feet), held to the end.

        ``sole_centres``: side -> (x, y) of the centre of the support polygon in the
        sole frame.
        """
        times = np.asarray(times, dtype=float)
        centres = {side: np.asarray(sole_centres[side], dtype=float) for side in SIDES}

        def centre(side, pose):
            return _offset(np.asarray(pose, float), *centres[side])[:2]

        poses = {side: np.array(pose, dtype=float) for side, pose in self.initial.items()}
        start_point = np.asarray(start_point, dtype=float)[:2]
        mid0 = (centre("left", poses["left"]) + centre("right", poses["right"])) / 2
        yaw0 = (poses["left"][2] + poses["right"][2]) / 2
        # knots (t, point) of a piecewise-linear curve
        first_stance = "right" if self.steps[0].side == "left" else "left"
        knots = [(0.0, start_point), (self.start / 2, start_point),
                 (self.start, centre(first_stance, poses[first_stance]))]
        for i, step in enumerate(self.steps):
            stance = "right" if step.side == "left" else "left"
            knots.append((step.touchdown, centre(stance, poses[stance])))
            poses[step.side] = step.pose
            if i + 1 < len(self.steps):
                knots.append((self.steps[i + 1].lift, centre(step.side, step.pose)))
        yaw = (poses["left"][2] + poses["right"][2]) / 2 - yaw0
        c, s = math.cos(yaw), math.sin(yaw)
        offset = np.array([[c, -s], [s, c]]) @ (start_point - mid0)
        final = (centre("left", poses["left"]) + centre("right", poses["right"])) / 2 + offset
        last = self.steps[-1].touchdown
        knots += [(last + self.double_support, final), (max(self.end, last + self.double_support)
                                                        + 1.0, final)]
        knot_t = np.array([k[0] for k in knots])
        knot_p = np.array([k[1] for k in knots])
        return np.column_stack([np.interp(times, knot_t, knot_p[:, j]) for j in range(2)])

    def as_dict(self) -> dict:
        """The plan as JSON-ready lists (what a log's meta keeps)."""
        return {
            "initial": {side: [float(v) for v in pose] for side, pose in self.initial.items()},
            "steps": [{"side": s.side, "x": s.x, "y": s.y, "yaw": s.yaw, "lift": s.lift,
                       "touchdown": s.touchdown} for s in self.steps],
            "single_support": self.single_support, "double_support": self.double_support,
            "start": self.start, "settle": self.settle,
        }


def plan_footsteps(left, right, steps: int, stride: float = 0.2, lateral: float = 0.0,
                   turn: float = 0.0, single_support: float = 0.8, double_support: float = 0.2,
                   start: float = 1.0, settle: float = 1.0, first: str | None = None
                   ) -> FootstepPlan:
    """The plan of ``steps`` steps and the closing one (module docstring).

    Args:
        left, right: (x, y, yaw) of the left and right sole frames at t = 0.
        steps: N >= 1.
        stride: forward advance of the centreline per step, m (may be 0 or negative).
        lateral: leftward advance of the centreline per step, m.
        turn: total change of heading over the N steps, rad (positive: to the left).
        single_support, double_support, start, settle: durations, s (> 0; settle >= 0).
        first: the first swing side, "left" or "right" (default: see the module docstring).
    """
    left, right = _pose("left", left), _pose("right", right)
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < 1:
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    for argname, value in (("stride", stride), ("lateral", lateral), ("turn", turn)):
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value)):
            raise ValueError(f"{argname} must be a finite number, got {value!r}")
    single_support = _duration("single_support", single_support)
    double_support = _duration("double_support", double_support)
    start = _duration("start", start)
    settle = _duration("settle", settle, allow_zero=True)
    if first is None:
        lead = lateral if lateral != 0 else turn
        first = "left" if lead > 0 else "right"
    if first not in SIDES:
        raise ValueError(f"first must be 'left' or 'right', got {first!r}")
    width = float(np.linalg.norm(left[:2] - right[:2]))
    if width <= 0:
        raise ValueError("left and right soles are at the same place: no step width")
    centre = np.array([*(left[:2] + right[:2]) / 2, math.atan2(
        math.sin(left[2]) + math.sin(right[2]), math.cos(left[2]) + math.cos(right[2]))])
    half = (width + abs(lateral)) / 2
    delta = turn / steps
    period = single_support + double_support
    side = first
    placed = []
    for k in range(steps):
        heading = centre[2] + delta / 2
        centre = np.array([centre[0] + math.cos(heading) * stride - math.sin(heading) * lateral,
                           centre[1] + math.sin(heading) * stride + math.cos(heading) * lateral,
                           centre[2] + delta])
        foot = _offset(centre, 0.0, SIDE_SIGN[side] * half)
        lift = start + k * period
        placed.append(Footstep(side, float(foot[0]), float(foot[1]), float(foot[2]), lift,
                               lift + single_support))
        side = "right" if side == "left" else "left"
    last = placed[-1]
    closing = _offset(last.pose, 0.0, -SIDE_SIGN[last.side] * width)
    lift = start + steps * period
    placed.append(Footstep(side, float(closing[0]), float(closing[1]), float(closing[2]), lift,
                           lift + single_support))
    return FootstepPlan({"left": tuple(map(float, left)), "right": tuple(map(float, right))},
                        tuple(placed), single_support, double_support, start, settle)
