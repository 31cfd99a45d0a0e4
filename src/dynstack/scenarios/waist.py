"""Experiment A of the paper (Sec. IV-A), "waist motion", on any humanoid of roles.

Both feet flat on the ground for the whole motion; each support polygon is a tight
5 cm × 3 cm rectangle centred under the ankle (the paper's allowance for the ankle
flexibility), so the ZMP must stay close to the ankles. Its four point forces carry the
friction pyramid of the default ``mu`` (as TSID's contacts in the comparison): with the
paper's normal rows alone the tangential internal forces are free, and the strict
hierarchy trades them for the damping level whenever a normal force reaches zero (a
MuJoCo run of the waist motion then fell at t = 0.73 s, with torques of 10⁵ N·m). The
hands reach a fixed point in front of the shoulders (position task), then hold their
whole placement, which keeps their rotation about the robot's forward axis (a 1-D
rotation feature about a fixed axis is not well defined once the other two rotations are
free: holding all three is the well-defined version of the paper's task); the COM is
kept on the segment between the feet (one row); the waist is driven through the four
corners of a rectangle in the lateral–vertical plane; the damping ("friction") task
closes the stack (with a pull of the trunk and neck joints to their reference, TRUNK_KP):

    (40) ≺ torque limits ≺ joint limits ≺ right hand ≺ left hand ≺ COM ≺ waist ≺ damping

Distances are fractions of sizes measured on the robot (:class:`~dynstack.scenarios.body.Body`;
metres on Talos in brackets, world frame, robot facing +x):

* ankle rectangle: SUPPORT_LENGTH × SUPPORT_WIDTH of the sole's length and width
  (Talos: 5 cm × 3 cm, the paper's), lengthened towards the COM where the COM stands
  off the ankle (:func:`ankle_support`);
* waist rectangle: y = ±WAIST_HALF_WIDTH leg lengths (paper: ±0.10 on HRP-2; Talos
  ±0.07), z from the reference waist height − WAIST_TOP_DROP down to
  − WAIST_BOTTOM_DROP leg lengths (paper: a 0.30 m stroke from 0.65 to 0.35 on HRP-2;
  Talos 0.02 → 0.18, what its ankle range allows with the tight ZMP rectangle);
* hands: HAND_OFFSET arm lengths in front of, outside and below each shoulder (the
  first joint of the arm; Talos (0.30, ±0.12, −0.35)).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.contacts import CONTACT_MODELS, Contact
from dynstack.scenarios.base import Phase, Scenario
from dynstack.scenarios.body import SIDES, Body, lateral
from dynstack.surface_contact import SurfaceContact
from dynstack.tasks import ComTask, DampingTask, JointLimits, SE3Task
from dynstack.tasks.trajectories import MinJerkSE3

SUPPORT_LENGTH = 0.2381  # of the sole's length: Talos 5 cm, the paper's
SUPPORT_WIDTH = 0.2174  # of the sole's width: Talos 3 cm, the paper's
WAIST_HALF_WIDTH = 0.0862  # leg lengths (Talos 0.07 m)
WAIST_TOP_DROP = 0.0246  # leg lengths below the reference waist height (Talos 0.02 m)
WAIST_BOTTOM_DROP = 0.2217  # leg lengths below it (Talos 0.18 m)
HAND_OFFSET = np.array([0.3868, 0.1547, -0.4512])  # arm lengths from the shoulder (y mirrored)
REACH_TIME = 2.0  # s, hands to their fixed point
HAND_GAIN = 100.0  # 1/s², hand tasks' kp (kd = 2 √kp)
CORNER_TIME = 1.5  # s, per edge of the rectangle
HOLD_TIME = 0.5  # s of stillness after the reach and at the end
DAMPING_KD = 10.0  # 1/s, the "friction" level
#: 1/s², its pull of the trunk and neck joints to the reference posture (nothing else holds
#: them: without it a light trunk is pitched to its joint limit to help the hands' reach)
TRUNK_KP = 25.0  # (kd = 2√kp there)
SOLE_SURFACES = ("left_sole", "right_sole")


def ankle_support(robot, surface_name: str, model: str = "points", **contact_options) -> Contact:
    """The sole contact reduced to the paper's rectangle under the ankle: SUPPORT_LENGTH
    × SUPPORT_WIDTH of the sole, centred on its frame (the ankle), stretched forward or
    back (inside the sole) just enough that the COM of the current posture lies at least
    a quarter of that length inside it (``model``: a :class:`Contact` of its corners or a
    :class:`SurfaceContact` of the rectangle; ``contact_options``: their arguments).
    The ankle stays inside: a rectangle shifted off it to the COM leaves the ZMP no room
    on the ankle's side, where the reach takes it."""
    surface = robot.surfaces[surface_name]
    points = np.asarray(surface.points)
    extent = np.ptp(points[:, :2], axis=0)
    half_length, half_width = SUPPORT_LENGTH * extent[0] / 2, SUPPORT_WIDTH * extent[1] / 2
    placement = robot.placement(surface.frame)
    com_x = (placement.rotation.T @ (robot.com - placement.translation))[0]
    front = np.clip(max(half_length, com_x + half_length / 2), None, points[:, 0].max())
    back = np.clip(min(-half_length, com_x - half_length / 2), points[:, 0].min(), None)
    corners = np.array([[x, sy * half_width, 0.0]
                        for x, sy in ((front, 1), (front, -1), (back, -1), (back, 1))])
    if model == "wrench":
        return SurfaceContact(surface_name, surface.frame, corners,
                              normal_in_frame=surface.normal_in_frame, **contact_options)
    return Contact(surface_name, surface.frame, corners, **contact_options)


class WaistScenario(Scenario):
    """Exp. A. Phases: reach (hands to their point), then the four edges of the rectangle."""

    name = "waist"
    contact_models = CONTACT_MODELS

    def build(self) -> None:
        robot, controller, dt = self.robot, self.controller, self.dt
        for surface in SOLE_SURFACES:
            controller.add_contact(ankle_support(robot, surface, self.contact_model, kp=0.0,
                                                 kd=0.0, friction=True))

        body = Body(robot)
        self.reach_tasks, self.hold_tasks = {}, {}
        for side in SIDES:
            frame = robot.frames[f"{side}_hand"]
            start = robot.placement(frame)
            offset = HAND_OFFSET * body.arm_length * np.array([1.0, lateral(side), 1.0])
            target = pin.SE3(start.rotation, body.shoulder(side) + offset)
            trajectory = MinJerkSE3([0.0, REACH_TIME], [start, target])
            name = f"{side}_hand"
            self.reach_tasks[name] = SE3Task(robot, frame, reference=trajectory, kp=HAND_GAIN,
                                             mask=(1, 1, 1, 0, 0, 0), name=f"{name}_reach")
            self.hold_tasks[name] = SE3Task(robot, frame, kp=HAND_GAIN, name=name)
        hands = self.reach_tasks

        left, right = (robot.placement(robot.surfaces[s].frame).translation for s in SOLE_SURFACES)
        com = ComTask.on_segment(robot, left, right, kp=10.0, name="com")

        waist_frame = robot.frames["waist"]
        start = robot.placement(waist_frame)
        top = start.translation[2] - WAIST_TOP_DROP * body.leg_length
        bottom = start.translation[2] - WAIST_BOTTOM_DROP * body.leg_length
        x, half_width = start.translation[0], WAIST_HALF_WIDTH * body.leg_length
        corners = [
            start.translation,
            start.translation,
            [x, half_width, top],
            [x, -half_width, top],
            [x, -half_width, bottom],
            [x, half_width, bottom],
            [x, half_width, top],
        ]
        t_first = REACH_TIME + HOLD_TIME
        times = [0.0] + [t_first + i * CORNER_TIME for i in range(len(corners) - 1)]
        waist_path = MinJerkSE3(times, [pin.SE3(start.rotation, np.asarray(c, float)) for c in corners])
        waist = SE3Task(robot, waist_frame, reference=waist_path, kp=50.0,
                        mask=(0, 1, 1, 1, 1, 1), name="waist")

        controller.push_level("joint_limits", JointLimits(robot, dt=dt))
        controller.push_level("right_hand", hands["right_hand"])
        controller.push_level("left_hand", hands["left_hand"])
        controller.push_level("com", com)
        controller.push_level("waist", waist)
        trunk = np.isin(robot.actuated_joint_names, body.joint_names("trunk", "neck"))
        kp = np.where(trunk, TRUNK_KP, 0.0)
        kd = np.where(trunk, 2.0 * np.sqrt(TRUNK_KP), DAMPING_KD)
        controller.push_level("damping", DampingTask(robot, kd=kd, posture=robot.q_ref, kp=kp))
        self.tracked_tasks = [*self.reach_tasks.values(), *self.hold_tasks.values(), com, waist]
        self._holding = False

        reach_goal = {"right_hand_reach": 5e-3, "left_hand_reach": 5e-3}
        hand_goal = {"right_hand": 5e-3, "left_hand": 5e-3}
        self.phases = [Phase("reach", 0.0, t_first, goals=reach_goal)]
        edge_names = ["to top-left", "to top-right", "to bottom-right", "to bottom-left", "to top-left again"]
        for i, edge in enumerate(edge_names):
            start_t, end_t = times[i + 1], times[i + 2]
            self.phases.append(Phase(edge, start_t, end_t, goals={**hand_goal, "waist": 1e-2}))
        self.default_duration = times[-1] + HOLD_TIME

    def on_cycle(self, t: float) -> None:
        """At the end of the reach, the hands hold their whole placement (position and
        rotation, so the rotation about the forward axis is kept, as in the paper)."""
        if self._holding or t < REACH_TIME:
            return
        for side, task in self.hold_tasks.items():
            task.reference = self.robot.placement(task.frame)
            self.controller.stack[side].tasks = [task]
        self._holding = True
