"""Experiment B of the paper (Sec. IV-B), "standing lotus", on any humanoid of roles.

From double support the robot moves its COM over the left foot, lifts the right foot
(the right sole contact is removed and replaced by a 6D task on the sole, inserted at
the highest task priority, right after the contact-force inequality (40) and the
torque limits), brings it near the left knee while both hands come close to contact in
front of the chest, holds the pose 2 s, then goes back: hands home, right sole above its
initial placement, landing, re-contact, COM back between the feet. The paper's stack,
with the foot task on top during single support:

    (40) ≺ torque limits ≺ [right foot] ≺ right hand ≺ left hand ≺ COM ≺ waist ≺ gaze ≺ friction
         ≺ force regularization

The last level picks, among the contact forces the levels above leave free (the internal
forces between the soles), those closest to an even share of the weight
(``ForceRegularization``). Without it the formulations leave them to their own last
step: the explicit HQP's least-τ choice put the re-made right sole's tangential forces on
the friction pyramid's edge while its normal force was ramped up (t = 8.75 s), and in
MuJoCo the sole slipped 1.1 cm and the run left RED's (gaze goal missed).

The paper tracked motion-capture trajectories of the arms, of the right leg and of the
"overall posture" [18]; none is available here, so every reference is a piecewise
minimum-jerk interpolation of keyframes (velocity and acceleration zero at each
keyframe), and the overall posture is a joint-space keyframe trajectory tracked by the
last ("friction") level: joint damping plus a pull towards that posture (a recorded
motion can replace any of them: ``Sampled``, ``SampledSE3`` in
``dynstack.tasks.trajectories`` read CSV or NPZ time series). Both feet use
the full soles (``robot.surfaces``) with the friction pyramid
of the default ``mu``, no corrector (the rigid integrator holds them). In single support
(40) keeps the ZMP in the left sole; the COM reference is the centre of that sole,
reached by a slow shift with both feet down, so that (40) stays feasible (the measured
ZMP stays about 6 cm inside the sole edges).

Values used (seconds, radians; distances as fractions of sizes measured on the robot,
:class:`~dynstack.scenarios.body.Body`, with the metres they give on Talos, 1.75 m,
90 kg; world frame, robot facing +x, reference-posture start). The paper gives no
distances for this experiment (motion capture on HRP-2, 1.54 m); these were chosen on
Talos within its joint limits:

* timeline: COM shift SHIFT_TIME = 1.5; right sole straight up FOOT_LIFT leg lengths
  (0.05 m) in LIFTOFF_TIME = 0.5, then to the knee in KNEE_TIME = 1.5; hands start
  HANDS_LEAD = 0.5 before the foot arrives and take HANDS_TIME = 1.5 (through a halfway
  point); hold HOLD_TIME = 2.0; return RETURN_TIME = 1.75 (hands home HANDS_HOME_LEAD =
  0.25 earlier); landing LANDING_TIME = 0.5; COM shift back 1.5; settle 0.5; 11.25 s in
  all, single support from 1.5 to 8.75 s;
* COM: horizontal (x, y) task, to the centre of the left sole polygon (Talos: a 0.08 m
  shift);
* right sole: near the left knee (:meth:`Body.knee`, the leg joint farthest from the
  hip and the ankle) at FOOT_FROM_KNEE leg lengths (Talos (0, −0.13, −0.15) from the
  knee 0.40 m above the ground: the sole at 0.25 m), level, yawed FOOT_YAW = −0.35
  (toes out; at most YAW_SHARE of what the hip's yaw joints allow,
  :meth:`Body.yaw_range`); it lands back LANDING_CLEARANCE leg lengths (1 mm) above
  its initial placement, where the contact is made again;
* hands (position only): HAND_FROM_SHOULDERS arm lengths from the midpoint of the
  shoulders (the arms' first joints, moved with the COM shift; Talos (0.27, ±0.06,
  −0.18), 0.12 apart), through HAND_VIA_FROM_SHOULDERS (Talos (0.35, ±0.30, −0.38), out
  in front, where the joint-space path of the arms passes); while the COM shifts, the
  hands' references move with it;
* posture (last level): the reference posture, with the arm joints from the shoulder
  to the elbow in the pose at the configuration :func:`~dynstack.scenarios.body.reach_posture`
  finds for the hands' points (the elbows pulled towards ELBOW_FROM_SHOULDER arm
  lengths, Talos (0.14, ±0.23, −0.19): out to the sides); gains kp = 25, kd = 10,
  stiffer on the trunk and neck joints (kp = 400, kd = 40) so that the trunk stays
  upright and the arms, not the trunk, reach for the hands' points;
* waist: orientation and height held (kp = 50), the height lowered during the shift
  when it would stretch the right leg towards a straight knee (:func:`waist_drop`; 0
  on Talos); COM kp = 50; hands kp = 100; right
  sole kp = 200 (kd = 2√kp everywhere but the posture);
* gaze: the camera's optical axis on a point GAZE_DISTANCE eye heights ahead, at eye
  height (Talos (2, 0, 1.6); kp = 20).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.contacts import CONTACT_MODELS, Contact
from dynstack.scenarios.base import Phase, Scenario
from dynstack.scenarios.body import SIDES, Body, lateral, reach_posture
from dynstack.tasks import ComTask, DampingTask, ForceRegularization, GazeTask, SE3Task
from dynstack.tasks.trajectories import MinJerk, MinJerkSE3

SHIFT_TIME = 1.5  # s, COM over the left sole (and back)
LIFTOFF_TIME = 0.5  # s, right sole straight up
KNEE_TIME = 1.5  # s, right sole from lift-off to near the left knee
HANDS_LEAD = 0.5  # s, the hands leave before the right sole reaches the knee
HANDS_TIME = 1.5  # s, hands to their point in front of the chest
HOLD_TIME = 2.0  # s, the standing-lotus pose (paper: 2 s)
RETURN_TIME = 1.75  # s, hands home and right sole back above its placement
HANDS_HOME_LEAD = 0.25  # s, the hands are home before the right sole is back above its place
LANDING_TIME = 0.5  # s, right sole down to LANDING_CLEARANCE
RELEASE_TIME = 0.2  # s, the right sole's normal force ramped to 0 before lift-off
CONTACT_RAMP_TIME = 0.2  # s, its normal force bound ramped up after the re-contact
SETTLE_TIME = 0.5  # s, at the end
FOOT_LIFT = 0.0616  # leg lengths (Talos 0.05 m)
FOOT_FROM_KNEE = np.array([0.0, -0.1601, -0.1847])  # leg lengths, right sole from the left knee
FOOT_YAW = -0.35  # rad, about z (toes out)
YAW_SHARE = 0.8  # of the right leg's yaw range the foot's yaw may use (Body.yaw_range)
LANDING_CLEARANCE = 1.23e-3  # leg lengths above the initial sole placement at the contact
HAND_FROM_SHOULDERS = np.array([0.3461, 0.0774, -0.2346])  # arm lengths (y mirrored: right)
HAND_VIA_FROM_SHOULDERS = np.array([0.4492, 0.3868, -0.4925])  # arm lengths, halfway
ELBOW_FROM_SHOULDER = np.array([0.179, 0.302, -0.247])  # arm lengths, elbow in the pose
ELBOW_WEIGHT = 0.3  # of the elbow's pull against the hand's in the pose's reach_posture
GAZE_DISTANCE = 1.246  # eye heights ahead
STRETCH_TOLERANCE = 0.01  # leg lengths the COM shift may stretch the right leg (waist_drop)
DAMPING_KD = 10.0  # 1/s, the "friction" level
POSTURE_KP = 25.0  # 1/s², its pull to the reference posture
TRUNK_KP = 400.0  # 1/s², the same on the trunk and neck joints (kd = 2√kp there)


def waist_drop(body: Body, shift: np.ndarray) -> float:
    """How far the waist goes down while the COM is shifted by ``shift`` over the left
    sole, m: 0 unless the shift would stretch the right leg (hip joint to ankle joint) by
    more than STRETCH_TOLERANCE leg lengths; then what keeps its q_ref length (a straight
    knee is singular)."""
    leg = body.legs["right"]
    hip, ankle = leg.root, leg.origins[-1]
    reference = np.linalg.norm(hip - ankle)
    moved = hip + [shift[0], shift[1], 0.0] - ankle
    if np.linalg.norm(moved) - reference <= STRETCH_TOLERANCE * body.leg_length:
        return 0.0
    horizontal = np.linalg.norm(moved[:2])
    return float(moved[2] - np.sqrt(max(reference**2 - horizontal**2, 0.0)))


def lotus_posture(robot, body: Body) -> np.ndarray:
    """(nq,) the reference posture with each arm, shoulder to elbow, reaching its hand's
    point in the pose (HAND_FROM_SHOULDERS), the elbow pulled out to ELBOW_FROM_SHOULDER
    (:func:`reach_posture` at ``q_ref``, no COM shift)."""
    middle = (body.shoulder("left") + body.shoulder("right")) / 2
    q = robot.q_ref.copy()
    for side in SIDES:
        arm = body.arms[side]
        mirror = np.array([1.0, lateral(side), 1.0])
        hand = middle + HAND_FROM_SHOULDERS * mirror * body.arm_length
        elbow = body.shoulder(side) + ELBOW_FROM_SHOULDER * mirror * body.arm_length
        elbow_joint = arm.middle_joint()
        q = reach_posture(robot, q, [(robot.frames[f"{side}_hand"], hand, 1.0),
                                     (arm.joints[elbow_joint], elbow, ELBOW_WEIGHT)],
                          arm.joints[:elbow_joint + 1])
    return q


class LotusScenario(Scenario):
    """Exp. B. Phases: shift, lift, hands, hold, return, land, shift back."""

    name = "lotus"
    contact_models = CONTACT_MODELS

    def build(self) -> None:
        robot, controller = self.robot, self.controller
        body = Body(robot)
        leg, arm = body.leg_length, body.arm_length
        # friction pyramids bound the internal forces (frictionless rows leave their
        # tangential parts free: docs/reliability.md, "Ill-conditioning")
        model = self.contact_model
        self.left_sole = Contact.from_surface(robot, "left_sole", model=model, friction=True)
        self.right_sole = Contact.from_surface(robot, "right_sole", model=model, friction=True)
        controller.add_contact(self.left_sole)
        controller.add_contact(self.right_sole)

        t_lift = SHIFT_TIME
        t_liftoff = t_lift + LIFTOFF_TIME
        t_knee = t_liftoff + KNEE_TIME
        hands_start = t_knee - HANDS_LEAD
        t_hands = hands_start + HANDS_TIME
        t_release = t_hands + HOLD_TIME
        t_hands_via = hands_start + HANDS_TIME / 2
        t_hands_home = t_release + RETURN_TIME - HANDS_HOME_LEAD
        t_release_via = (t_release + t_hands_home) / 2
        t_back = t_release + RETURN_TIME
        t_contact = t_back + LANDING_TIME
        t_centred = t_contact + SHIFT_TIME
        self.lift_time, self.contact_time = t_lift, t_contact
        self._released = self._foot_in_stack = False

        com_start = robot.com.copy()
        over_left = self.left_sole.point_positions(robot).mean(axis=0)
        com_left = np.array([over_left[0], over_left[1], com_start[2]])
        com_path = MinJerk([0.0, t_lift, t_contact, t_centred],
                           [com_start, com_left, com_left, com_start])
        com = ComTask(robot, reference=com_path, kp=50.0, mask=(1, 1, 0), name="com")

        foot_frame = self.right_sole.frame
        foot_start = robot.placement(foot_frame)
        lifted = pin.SE3(foot_start.rotation,
                         foot_start.translation + [0.0, 0.0, FOOT_LIFT * leg])
        foot_yaw = max(FOOT_YAW, YAW_SHARE * body.yaw_range("right")[0])
        near_knee = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, foot_yaw) @ foot_start.rotation,
                            body.knee("left") + FOOT_FROM_KNEE * leg)
        landing = pin.SE3(foot_start.rotation,
                          foot_start.translation + [0.0, 0.0, LANDING_CLEARANCE * leg])
        foot_path = MinJerkSE3([t_lift, t_liftoff, t_knee, t_release, t_back, t_contact],
                               [foot_start, lifted, near_knee, near_knee, lifted, landing])
        self.foot_task = SE3Task(robot, foot_frame, reference=foot_path, kp=200.0,
                                 name="right_foot")

        shift = com_left - com_start
        shoulders = (body.shoulder("left") + body.shoulder("right")) / 2 + shift
        hands = {}
        for side in SIDES:
            frame = robot.frames[f"{side}_hand"]
            start = robot.placement(frame)
            shifted = pin.SE3(start.rotation, start.translation + shift)
            mirror = np.array([1.0, lateral(side), 1.0]) * arm
            via = pin.SE3(start.rotation, shoulders + HAND_VIA_FROM_SHOULDERS * mirror)
            target = pin.SE3(start.rotation, shoulders + HAND_FROM_SHOULDERS * mirror)
            path = MinJerkSE3(
                [0.0, t_lift, hands_start, t_hands_via, t_hands, t_release, t_release_via,
                 t_hands_home, t_contact, t_centred],
                [start, shifted, shifted, via, target, target, via, shifted, shifted, start])
            hands[f"{side}_hand"] = SE3Task(robot, frame, reference=path, kp=100.0,
                                            mask=(1, 1, 1, 0, 0, 0), name=f"{side}_hand")

        rest = body.actuated_configuration(robot.q_ref)
        lotus = body.actuated_configuration(lotus_posture(robot, body))
        posture = MinJerk([0.0, hands_start, t_hands, t_release, t_hands_home],
                          [rest, rest, lotus, lotus, rest])

        waist_start = robot.placement(robot.frames["waist"])
        drop = waist_drop(body, shift)
        lowered = pin.SE3(waist_start.rotation, waist_start.translation - [0.0, 0.0, drop])
        waist_path = MinJerkSE3([0.0, t_lift, t_contact, t_centred],
                                [waist_start, lowered, lowered, waist_start])
        waist = SE3Task(robot, robot.frames["waist"], reference=waist_path, kp=50.0,
                        mask=(0, 0, 1, 1, 1, 1), name="waist")
        if "camera" not in robot.frames:
            raise ValueError(f"{robot.name} has no camera role: the lotus gaze task needs an "
                             "optical frame (z forward) in robot.frames['camera']")
        eye = body.position(robot.frames["camera"])
        ground = foot_start.translation[2]
        gaze_target = np.array([GAZE_DISTANCE * (eye[2] - ground), 0.0, eye[2]])
        gaze = GazeTask(robot, robot.frames["camera"], gaze_target, kp=20.0, name="gaze")

        controller.push_level("right_hand", hands["right_hand"])
        controller.push_level("left_hand", hands["left_hand"])
        controller.push_level("com", com)
        controller.push_level("waist", waist)
        controller.push_level("gaze", gaze)
        trunk = np.isin(robot.actuated_joint_names, body.joint_names("trunk", "neck"))
        kp = np.where(trunk, TRUNK_KP, POSTURE_KP)
        kd = np.where(trunk, 2.0 * np.sqrt(TRUNK_KP), DAMPING_KD)
        controller.push_level("damping", DampingTask(robot, kd=kd, posture=posture, kp=kp))
        controller.push_level("force_regularization", ForceRegularization(robot))
        self.tracked_tasks = [self.foot_task, hands["right_hand"], hands["left_hand"], com, waist,
                              gaze]

        # Goals (error norms at the phase end): 2 mm for the hands and the COM, 1 mm /
        # 1 mrad for the waist, 1e-3 on the image plane for the gaze; the foot's 6D error
        # (m and rad mixed) 5e-3, 2e-3 at the landing.
        common = {"right_hand": 2e-3, "left_hand": 2e-3, "com": 2e-3, "waist": 1e-3, "gaze": 1e-3}
        foot = {**common, "right_foot": 5e-3}
        self.phases = [
            Phase("shift", 0.0, t_lift, goals=common),
            Phase("lift", t_lift, t_knee, goals=foot),
            Phase("hands", t_knee, t_hands, goals=foot),
            Phase("hold", t_hands, t_release, goals=foot),
            Phase("return", t_release, t_back, goals=foot),
            Phase("land", t_back, t_contact, goals={**common, "right_foot": 2e-3}),
            Phase("shift back", t_contact, t_centred + SETTLE_TIME, goals=common),
        ]
        self.default_duration = t_centred + SETTLE_TIME

    def on_cycle(self, t: float) -> None:
        """Swap the right sole contact for the foot task at lift-off, and back at landing.

        The swaps are smooth (issue 8): the right sole's normal force is ramped down to 0
        over RELEASE_TIME before lift-off (``Controller.release_contact``, which removes
        the contact at lift-off), and ramped up over CONTACT_RAMP_TIME when it is made
        again (``add_contact(ramp=...)``).
        """
        controller = self.controller
        name = self.right_sole.name
        if not self._released and t >= self.lift_time - RELEASE_TIME:
            controller.release_contact(name, RELEASE_TIME)
            self._released = True
        if not self._foot_in_stack and self.lift_time <= t < self.contact_time:
            controller.insert_level("right_foot", self.foot_task, before="right_hand")
            self._foot_in_stack = True
        elif self._foot_in_stack and t >= self.contact_time:
            controller.remove_level("right_foot")
            controller.add_contact(self.right_sole, ramp=CONTACT_RAMP_TIME)
            self._foot_in_stack = False
