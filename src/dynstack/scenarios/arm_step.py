"""Experiment C of the paper (Sec. IV-C), "arm-contact step", on any humanoid of roles.

The robot puts its left hand on a table, then makes a step with the right leg that is
too long to be made on the left foot alone under the ZMP and joint limits: "When the
arm is in contact with the table, the ZMP is not defined anymore, but the constraint
(40) is still valid." The contact set varies between 1 and 3 bodies (Sec. IV-C). World
frame: the robot faces +x, z up, the soles start on z = 0 (Talos: at y = ±0.085).

Phases (``PHASE_TIMES``, s) and the number of contact bodies:

1. *reach* [0, 1.8] (2): the COM crouches by ``CROUCH`` while the left hand goes,
   min-jerk, ``HAND_APPROACH`` above its table point, then down onto it (position
   task); an orientation task (one level below the COM) turns the hand plate flat, in
   the orientation the arm gives it on the table point (:func:`arm_on_table`).
2. *shift* [1.8, 2.8] (3): the hand contact is added (the catalogue's 6 cm × 3 cm
   ``left_hand`` rectangle, 4 points, normal +z world: the table pushes up) and the hand
   tasks removed; the COM moves forward-left to ``COM_ON_HAND``, in front of the
   left sole's toe (Talos: 3 cm): outside the left sole, inside the support of the sole and the hand.
3. *step* [2.8, 4.4] (2: left sole, hand): the right sole contact is released (its
   normal force ramped to 0 over ``CONTACT_RAMP_TIME`` before the lift) and a 6D task of
   the right sole inserted at the highest task priority (just below the torque and joint limits);
   min-jerk: up ``STEP_HEIGHT`` with the toe pitched down ``TOE_OFF_PITCH``, forward
   ``STEP_LENGTH`` flat, down to ``LANDING_CLEARANCE`` above the ground.
4. *land* [4.4, 4.6] (2): the foot task holds the landing placement while the
   velocity vanishes; at the end the task is removed and the right sole contact added
   (its normal force bound ramped up over ``CONTACT_RAMP_TIME``).
5. *triple* [4.6, 5.6] (3): the COM goes to the middle of the feet and up to
   ``CROUCH_BETWEEN_FEET`` below its initial height (the triple contact,
   ill-conditioned for the explicit HQP in the paper).
6. *release* [5.6, 6.1] (2: soles): the hand's normal force is ramped to 0 over the
   0.2 s before 5.6 s, the hand task inserted again, raising the hand
   ``HAND_RELEASE_LIFT``; then the hand task is removed and the left arm held where it
   is (the hand above the table top, moving with the trunk).
7. *to right foot* [6.1, 7.0] (2): the COM goes over the back half of the right sole
   (:func:`com_over_right_foot`: ``COM_ON_RIGHT_FOOT_OFFSET``, kept behind the ankle and
   inside the heel), ``CROUCH_RIGHT_FOOT`` below its initial height.
8. *left step* [7.0, 9.0] (1: right sole): the left sole contact is released and its
   6D task inserted at the highest task priority; the left foot comes forward next to
   the right one (same toe-off profile, 1.2 s over the ground: a faster swing drags the
   COM off the right sole).
9. *left land* [9.0, 9.2] (1 → 2): hold, then the left sole contact is added back.
10. *stand* [9.2, 10.5] (2): the COM goes up to its initial height between the feet.

Stack (the paper's (40), on the point forces with a friction pyramid of ``MU``, is the
formulation's hard level)::

    (40) ≺ torque limits ≺ joint limits ≺ foot in flight ≺ held joints
         ≺ [left arm, once free] ≺ left hand ≺ COM ≺ hand orientation
         ≺ [waist ×5, torso ×5, posture] ≺ effort

Why this stack (each change was measured on the rigid run, then in MuJoCo, see
docs/mujoco.md): a strict hierarchy uses every joint the levels above leave free to
reduce the violation of an infeasible level, and the lowest levels then see huge
accelerations. The right arm and the neck (``Body.joint_names("right_arm", "neck")``) have no task of their own:
held at high priority, they can no longer be spun to buy a little of a lower level (the
first design asked the right elbow for up to 181 × its effort). The same for the left
arm once its hand is free. The waist orientation and the torso are in the posture's
least-squares level (weights ``WAIST_WEIGHT``, ``TORSO_WEIGHT``): as a level of its
own the waist was infeasible at the joint limits and the arms were spun for it; with
weight 1 the pelvis rolled 0.2 rad and the hips reached their roll limits; without the
torso weight the hand orientation was made with the trunk (torso pitch on its −0.26 rad
limit). ``EffortRegularization`` at the bottom picks, among the contact forces the
levels above leave free (the internal forces between the soles and the hand, which
nothing bounded), the ones with the least Σ (τ_j / τmax_j)². The torque limits (the
URDF efforts, ``TorqueLimits``, the first level of every scenario) are a guard: the
motion needs at most 0.93 of them in the rigid run and they never bind there (on the
first motion, which needed up to 182 ×, the same level saturated the arm and the run
diverged at 8.9 s).

Talos replaced HRP-2, and the motion was designed on it; every distance is a fraction of
a size measured on the robot (:class:`~dynstack.scenarios.body.Body`: the straight leg
and arm lengths, the left shoulder, the soles' extents), chosen so that Talos gets the
numbers below (metres, world frame):

* hand contact centred ``HAND_ON_TABLE`` arm lengths forward-left of the left shoulder
  and ``TABLE_DEPTH`` below the crouched shoulder: (0.30, 0.41), table top 0.75, where
  the crouched robot's left arm puts the hand with the upper arm down and the forearm
  forward; the arm's posture reference (and the hand's flat orientation) are those of
  :func:`arm_on_table`, the configuration nearest ``q_ref`` that puts the hand flat
  there;
* step: the right sole goes ``STEP_LENGTH`` (0.60) straight forward (to x = 0.60,
  y = −0.085), then the left sole follows to x = 0.60, y = 0.085; on a robot whose
  ankle lets the rear shank lean less, at most ``STEP_REACH`` of the rear leg's forward
  reach with its sole flat (:func:`step_length`; g1: 0.47 m, its ankle stops the shank
  at 0.87 rad from the vertical, Talos' at 1.31). Leg geometry: hip
  pitch axis 0.812 m above the sole with the leg straight, 0.748 m in the initial
  posture; crouched by 0.16 it is at ≈ 0.59 m, and a bent leg (≤ 0.77 m) reaches
  √(0.77² − 0.59²) ≈ 0.49 m forward of the hip: the hip must be ≥ 0.11 m in front of
  the left sole for the right sole to land 0.60 m ahead. With the COM over the left
  sole (:func:`without_hand`) the COM task is missed by 3–4 cm; with ``COM_ON_HAND``
  ((0.13, 0.07)) it is met;
* the COM goes ``CROUCH`` (0.16) down during the reach and stays there until the
  triple contact, where it rises to 0.14 below its initial height (at 0.16 the left
  ankle reaches its −1.31 rad limit as the body moves over the wide stance).

Quasi-static load of the arm: about the left sole's toe edge (x = 0.10, the sole's CoP
at its limit), the weight W = 886 N with the COM 3 cm in front of it tips the robot
forward by W · 0.03 = 27 N·m; the hand, 0.20 m in front of the edge and 0.75 m up,
takes that moment with its normal force f_n and the friction force f_t the table
applies backwards: f_n · 0.20 + f_t · 0.75 ≥ 27 N·m, i.e. f_n ≥ 133 N for a vertical
push, f_n ≥ 47 N with f_t = 0.5 f_n (the pyramid's bound per axis is 0.49). The rigid
run's hand force is 45–110 N (5–13 % of W), tilted back up to |f_t| / f_n = 0.7 (both
axes), towards the shoulder. The elbow is 0.26 m behind the hand and 0.06 m above
the wrist, so a 100 N vertical push would be 26 N·m at the elbow (effort
17.9 N·m); the backward friction force takes part of it: the left arm stays within
0.93 of its efforts (``effort_ratio_max`` of the rigid run; the first design, COM at
(0.16, 0.14), hand at (0.38, 0.32), asked the arms for up to 182 ×).

Contacts: the friction pyramid everywhere (``MU``); PD correctors on the hand contact
(``KP_HAND_CONTACT``, ``KD_HAND_CONTACT``) and on the soles (``KP_SOLE_CONTACT``,
``KD_SOLE_CONTACT``, holding a landed sole on the ground, ``LANDING_CLEARANCE`` below
where the contact is made). The rigid simulation needs none (it projects the
velocities on the contacts), MuJoCo does: without them the hand box, then the landed
left sole, rolled over an edge (up to 0.34 rad) at the velocity they had when the
contact was made, which the rigid contact rows (zero acceleration) never correct.

Goals (``Phase.goals``, error norms at the end of each phase): hand position 5 mm,
hand orientation 0.01 rad, sole placement 5 mm (mixed m/rad norm of the 6D error), COM
1 cm.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.contacts import Contact
from dynstack.scenarios.base import Phase, Scenario
from dynstack.scenarios.body import Body, reach_posture
from dynstack.sim.environment import Environment, EnvironmentBox
from dynstack.tasks import (ComTask, EffortRegularization, JointLimits, PostureTask, SE3Task,
                            Weighted)
from dynstack.tasks.trajectories import MinJerk, MinJerkSE3

HAND_ON_TABLE = np.array([0.3734, 0.3255])  # arm lengths, (x, y) from the left shoulder
TABLE_DEPTH = 0.5331  # arm lengths of the table top below the crouched left shoulder
HAND_APPROACH = 0.0645  # arm lengths above the table before going down onto it
HAND_RELEASE_LIFT = 0.1289  # arm lengths, hand raised when it leaves the table
STEP_LENGTH = 0.7389  # leg lengths, forward displacement of the right sole
#: the step at most this fraction of the rear leg's forward reach (``Body.forward_reach``,
#: its ankle's dorsiflexion range; Talos' step is 0.881 of its 0.681 m)
STEP_REACH = 0.9
STEP_HEIGHT = 0.0985  # leg lengths, sole lift during a step
TOE_OFF_PITCH = 0.4  # rad, toe-down pitch of the lifted rear foot (its ankle's dorsiflexion limit)
LANDING_CLEARANCE = 0.00185  # leg lengths, sole height when the contact is made back
CROUCH = 0.1970  # leg lengths, COM drop during the reach (the leg reach of the right step)
CROUCH_BETWEEN_FEET = 0.1724  # leg lengths, COM drop below its initial height, triple end
CROUCH_RIGHT_FOOT = 0.1724  # leg lengths, COM drop below its initial height over the right foot
#: (sole lengths in front of the left sole's toe, leg lengths to the left of its frame):
#: the COM on the left sole + hand support
COM_ON_HAND = np.array([0.1429, -0.0185])
#: (sole lengths, sole widths): the COM (x, y) from the centre of the landed right sole,
#: before :func:`com_over_right_foot` keeps it behind the ankle and inside the heel
COM_ON_RIGHT_FOOT_OFFSET = np.array([-0.2143, 0.0725])
#: leg lengths the COM target over the right foot stays behind its ankle, at least (Talos':
#: 0.0616, 5.0 cm; g1's sole offset put it on the ankle, and its rear knee straightened)
COM_BEHIND_RIGHT_ANKLE = 0.06
#: the COM target over the right foot at most this fraction of the heel (the sole behind
#: the ankle) behind the ankle (Talos: 0.45 of its 11 cm; g1: binds, 2.5 cm of 5 cm)
COM_IN_HEEL = 0.5
MU = 0.7  # friction coefficient of every contact (inner pyramid, see Contact)
KP_FOOT, KP_HAND, KP_COM, KP_WAIST = 200.0, 100.0, 50.0, 50.0
KP_POSTURE, KD_POSTURE = 10.0, 10.0
#: row weights of the waist orientation and of the torso joints against the 32 posture
#: rows of their level (1 let the pelvis roll 0.2 rad; 20 made the COM level infeasible
#: in the triple contact)
WAIST_WEIGHT, TORSO_WEIGHT = 5.0, 5.0
#: hand contact corrector (1/s², 1/s): critically damped, 50 ms time constant
KP_HAND_CONTACT, KD_HAND_CONTACT = 400.0, 40.0
KP_SOLE_CONTACT, KD_SOLE_CONTACT = 100.0, 20.0  # sole contact corrector, 100 ms
CONTACT_RAMP_TIME = 0.2  # s, normal force ramped down before a contact is removed, up after

#: Key times (s) of the phases, see the module docstring.
PHASE_TIMES = {
    "above_table": 1.2, "touch": 1.7, "contact": 1.8, "lift": 2.8, "step_up": 3.2,
    "step_over": 4.0, "step_down": 4.4, "right_contact": 4.6, "release": 5.6,
    "hand_free": 6.1, "left_lift": 7.0, "left_up": 7.4, "left_over": 8.6, "left_down": 9.0,
    "left_contact": 9.2, "standing": 10.2, "end": 10.5,
}


def arm_on_table(robot, body: Body, position: np.ndarray) -> np.ndarray:
    """(nq,) ``q_ref`` with the left arm putting the hand surface flat (its normal down)
    on ``position`` (:func:`reach_posture`, the body as at ``q_ref``): the posture the
    arm's level below keeps, and the flat orientation the hand is turned to."""
    surface = robot.surfaces["left_hand"]
    return reach_posture(robot, robot.q_ref, [(surface.frame, position, 1.0)],
                         body.arms["left"].joints, axis=surface.normal_in_frame,
                         direction=(0.0, 0.0, -1.0))


def step_length(body: Body) -> float:
    """Forward displacement of each sole (m): ``STEP_LENGTH`` leg lengths, at most
    ``STEP_REACH`` of the rear (left) leg's forward reach with its sole flat
    (:meth:`~dynstack.scenarios.body.Body.forward_reach`): the COM goes over the landed
    right sole with the left sole flat where it stood, and where the reach binds the rear
    knee straightens. Talos' step is ``STEP_LENGTH`` leg lengths."""
    return min(STEP_LENGTH * body.leg_length, STEP_REACH * body.forward_reach("left"))


def com_over_right_foot(body: Body, com0: np.ndarray, landing: np.ndarray) -> np.ndarray:
    """(3,) world COM target over the landed right sole, before the left step.

    (x, y): ``COM_ON_RIGHT_FOOT_OFFSET`` from the sole's centre (``landing``, (2,), is the
    sole frame's origin, the ankle's projection), x then moved back to at least
    ``COM_BEHIND_RIGHT_ANKLE`` leg lengths behind the ankle but at most ``COM_IN_HEEL`` of
    the heel (the sole behind the ankle): the rear leg's sole stays flat where it stood,
    and the farther forward its root goes, the straighter its knee. z:
    ``CROUCH_RIGHT_FOOT`` leg lengths below ``com0``. On Talos neither bound binds: its
    target is the sole offset.
    """
    sole, leg = body.soles["right"], body.leg_length
    centre = np.array([(sole.forward - sole.backward) / 2, (sole.left - sole.right) / 2])
    x, y = landing + centre + COM_ON_RIGHT_FOOT_OFFSET * [sole.length, sole.width]
    x = max(min(x, landing[0] - COM_BEHIND_RIGHT_ANKLE * leg),
            landing[0] - COM_IN_HEEL * sole.backward)
    return np.array([x, y, com0[2] - CROUCH_RIGHT_FOOT * leg])


def _sole_step(start: pin.SE3, target: np.ndarray, times, height: float) -> MinJerkSE3:
    """Up ``height`` with the toe pitched down by ``TOE_OFF_PITCH``, over to above
    ``target`` flat again, down to it (min-jerk, zero velocity at each keyframe)."""
    lift = np.array([0.0, 0.0, height])
    toe_down = pin.exp3(np.array([0.0, TOE_OFF_PITCH, 0.0])) @ start.rotation
    return MinJerkSE3(times, [pin.SE3(start.rotation, start.translation),
                              pin.SE3(toe_down, start.translation + lift),
                              pin.SE3(start.rotation, np.asarray(target + lift, float)),
                              pin.SE3(start.rotation, np.asarray(target, float))])


class ArmStepScenario(Scenario):
    """Exp. C. See the module docstring for the phases, distances and stack.

    Args:
        hand_contact: make the hand contact with the table (default). With ``False`` the
            hand still goes onto the table but no contact is made (it touches without
            pushing) and the COM is kept over the left sole during the right step, the
            only support then: the COM task fails (:func:`without_hand`).
        **options: the :class:`Scenario` arguments.
    """

    name = "arm_step"

    def __init__(self, robot="talos", hand_contact: bool = True, **options):
        self.hand_contact = bool(hand_contact)
        super().__init__(robot, **options)

    def build(self) -> None:
        robot, controller, T = self.robot, self.controller, PHASE_TIMES
        body = Body(robot)
        leg, arm = body.leg_length, body.arm_length
        soles = {side: robot.surfaces[f"{side}_sole"] for side in ("left", "right")}
        self.sole_contacts = {
            side: Contact(f"{side}_sole", s.frame, s.points, mu=MU, friction=True,
                          kp=KP_SOLE_CONTACT, kd=KD_SOLE_CONTACT)
            for side, s in soles.items()
        }
        for contact in self.sole_contacts.values():
            controller.add_contact(contact)
        hand_surface = robot.surfaces["left_hand"]
        self.hand_contact_model = Contact("left_hand", hand_surface.frame, hand_surface.points,
                                          mu=MU, normal=(0.0, 0.0, 1.0), friction=True,
                                          kp=KP_HAND_CONTACT, kd=KD_HAND_CONTACT)

        start = {side: robot.placement(s.frame) for side, s in soles.items()}
        step = np.array([step_length(body), 0.0, LANDING_CLEARANCE * leg])
        right_landing = start["right"].translation + step
        left_landing = start["left"].translation + step
        # where the soles are held once landed: the landing placement on the ground
        self.sole_on_ground = {
            side: pin.SE3(start[side].rotation, landing - [0.0, 0.0, step[2]])
            for side, landing in (("right", right_landing), ("left", left_landing))}
        self.feet = {
            "right": SE3Task(robot, soles["right"].frame, kp=KP_FOOT, name="right_foot",
                             reference=_sole_step(start["right"], right_landing,
                                                  [T["lift"], T["step_up"], T["step_over"],
                                                   T["step_down"]], STEP_HEIGHT * leg)),
            "left": SE3Task(robot, soles["left"].frame, kp=KP_FOOT, name="left_foot",
                            reference=_sole_step(start["left"], left_landing,
                                                 [T["left_lift"], T["left_up"], T["left_over"],
                                                  T["left_down"]], STEP_HEIGHT * leg)),
        }

        hand_start = robot.placement(hand_surface.frame)
        rotation = hand_start.rotation
        shoulder = body.shoulder("left")
        on_table = np.array([*(shoulder[:2] + HAND_ON_TABLE * arm),
                             shoulder[2] - CROUCH * leg - TABLE_DEPTH * arm])
        self.hand_on_table = on_table
        """(3,) world centre of the hand contact on the table top."""
        above = on_table + [0.0, 0.0, HAND_APPROACH * arm]
        released = on_table + [0.0, 0.0, HAND_RELEASE_LIFT * arm]
        hand_path = MinJerkSE3(
            [0.0, T["above_table"], T["touch"], T["release"], T["hand_free"]],
            [hand_start] + [pin.SE3(rotation, p) for p in (above, on_table, on_table, released)])
        self.hand = SE3Task(robot, hand_surface.frame, reference=hand_path, kp=KP_HAND,
                            mask=(1, 1, 1, 0, 0, 0), name="left_hand")
        # the arm's posture and the hand's flat orientation on the table, the body as at
        # q_ref: the table point raised by the crouch
        q_on_table = arm_on_table(robot, body, on_table + [0.0, 0.0, CROUCH * leg])
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q_on_table)
        flat_rotation = data.oMf[robot.model.getFrameId(hand_surface.frame)].rotation
        flat = pin.SE3(flat_rotation, hand_start.translation)
        self.hand_tilt = SE3Task(robot, hand_surface.frame, kp=KP_HAND, mask=(0, 0, 0, 1, 1, 1),
                                 reference=MinJerkSE3([0.0, T["above_table"]], [hand_start, flat]),
                                 name="left_hand_tilt")

        com0 = robot.com.copy()
        low = com0[2] - CROUCH * leg
        between_feet = (start["left"].translation[:2] + right_landing[:2]) / 2
        middle_end = (left_landing[:2] + right_landing[:2]) / 2
        over_left = start["left"].translation[:2] + [soles["left"].points[:, 0].mean(), 0.0]
        left_sole = body.soles["left"]
        on_hand = start["left"].translation[:2] + [
            left_sole.forward + COM_ON_HAND[0] * left_sole.length, COM_ON_HAND[1] * leg]
        single = on_hand if self.hand_contact else over_left
        over_right = com_over_right_foot(body, com0, right_landing[:2])
        com_keyframes = [
            (0.0, [*com0[:2], com0[2]]),
            (T["touch"], [*com0[:2], low]),
            (T["lift"], [*single, low]),
            (T["right_contact"], [*single, low]),
            (T["release"], [*between_feet, com0[2] - CROUCH_BETWEEN_FEET * leg]),
            (T["left_lift"], over_right),
            (T["left_contact"], over_right),
            (T["standing"], [*middle_end, com0[2]]),
        ]
        com_path = MinJerk([k[0] for k in com_keyframes], [k[1] for k in com_keyframes])
        com = ComTask(robot, kp=KP_COM, reference=com_path, name="com")
        waist = SE3Task(robot, robot.frames["waist"], kp=KP_WAIST, mask=(0, 0, 0, 1, 1, 1),
                        name="waist")

        controller.push_level("joint_limits", JointLimits(robot, dt=self.dt))
        held = body.joint_names("right_arm", "neck")
        controller.push_level("held", PostureTask(robot, robot.q_ref, kp=KP_POSTURE,
                                                  kd=KD_POSTURE, joints=held, name="held"))
        left_arm = body.joint_names("left_arm")
        self.left_arm_posture = PostureTask(robot, robot.q_ref, kp=KP_POSTURE, kd=KD_POSTURE,
                                            joints=left_arm, name="left_arm")
        controller.push_level("left_hand", self.hand)
        controller.push_level("com", com)
        controller.push_level("left_hand_tilt", self.hand_tilt)
        posture = PostureTask(robot, q_on_table, kp=KP_POSTURE, kd=KD_POSTURE)
        torso = PostureTask(robot, q_on_table, kp=KP_POSTURE, kd=KD_POSTURE,
                            joints=body.joint_names("trunk"), name="torso")
        controller.push_level("posture", [Weighted(robot, waist, WAIST_WEIGHT),
                                          Weighted(robot, torso, TORSO_WEIGHT), posture])
        controller.push_level("effort", EffortRegularization(robot))
        self.tracked_tasks = [self.hand, self.hand_tilt, self.feet["right"], self.feet["left"], com,
                              waist]

        ramp = CONTACT_RAMP_TIME
        self._events = sorted([
            (T["contact"], self._put_hand),
            (T["lift"] - ramp, lambda: self._release_sole("right")),
            (T["lift"], lambda: self._lift("right")),
            (T["right_contact"], lambda: self._land("right")),
            (T["release"] - ramp, self._release_hand_contact),
            (T["release"], self._release_hand),
            (T["hand_free"], self._free_hand),
            (T["left_lift"] - ramp, lambda: self._release_sole("left")),
            (T["left_lift"], lambda: self._lift("left")),
            (T["left_contact"], lambda: self._land("left")),
        ], key=lambda event: event[0])
        self._next_event = 0

        com_goal, foot_goal, hand_goal, tilt_goal = 1e-2, 5e-3, 5e-3, 1e-2
        self.phases = [
            Phase("reach", 0.0, T["contact"], goals={"left_hand": hand_goal, "com": com_goal,
                                                     "left_hand_tilt": tilt_goal}),
            Phase("shift", T["contact"], T["lift"], goals={"com": com_goal}),
            Phase("step", T["lift"], T["step_down"],
                  goals={"right_foot": foot_goal, "com": com_goal}),
            Phase("land", T["step_down"], T["right_contact"], goals={"right_foot": foot_goal}),
            Phase("triple", T["right_contact"], T["release"], goals={"com": com_goal}),
            Phase("release", T["release"], T["hand_free"], goals={"left_hand": hand_goal}),
            Phase("to right foot", T["hand_free"], T["left_lift"], goals={"com": com_goal}),
            Phase("left step", T["left_lift"], T["left_down"], goals={"left_foot": foot_goal,
                                                                       "com": com_goal}),
            Phase("left land", T["left_down"], T["left_contact"], goals={"left_foot": foot_goal}),
            Phase("stand", T["left_contact"], T["end"], goals={"com": com_goal}),
        ]
        self.default_duration = T["end"]

    # -- contact switches (on_cycle events) -------------------------------------------------
    def environment(self) -> Environment:
        """The floor and a 0.4 m x 0.4 m table whose top is at the hand's table point
        (``hand_on_table``), the hand contact 0.1 m from its near corner, clear of the feet."""
        x, y, top = self.hand_on_table
        half_height = 0.5 * top
        table = EnvironmentBox("table", (x + 0.1, y + 0.1, half_height), (0.2, 0.2, half_height))
        return Environment(boxes=(table,))

    def on_cycle(self, t: float) -> None:
        """Run the contact/level switches whose time has come (see the module docstring)."""
        events = self._events
        while self._next_event < len(events) and events[self._next_event][0] <= t + self.dt / 2:
            events[self._next_event][1]()
            self._next_event += 1

    def _put_hand(self) -> None:
        if self.hand_contact:
            self.controller.remove_level("left_hand")
            self.controller.remove_level("left_hand_tilt")
            self.controller.add_contact(self.hand_contact_model, ramp=CONTACT_RAMP_TIME)

    def _release_hand_contact(self) -> None:
        if self.hand_contact:
            self._release("left_hand")

    def _release_hand(self) -> None:
        if self.hand_contact:
            if "left_hand" in self.controller.contacts:
                self.controller.remove_contact("left_hand")
            self.controller.insert_level("left_hand", self.hand, before="com")

    def _free_hand(self) -> None:
        self.controller.remove_level("left_hand")
        # the arm is held where it is (the hand above the table top) and moves with the
        # trunk, clear of the table (in MuJoCo the hand hit the table top at 6.64 s when
        # the posture brought it down)
        robot = self.robot
        model = robot.model
        index = [model.joints[model.getJointId(j)].idx_q for j in self.left_arm_posture.joints]
        self.left_arm_posture.q_ref = np.asarray(robot.q)[index].copy()
        self.controller.insert_level("left_arm", self.left_arm_posture, after="held")

    def _release(self, name: str) -> None:
        """Ramp the contact's normal force to 0; the controller removes it at the end."""
        self.controller.release_contact(name, CONTACT_RAMP_TIME)

    def _release_sole(self, side: str) -> None:
        self._release(f"{side}_sole")

    def _lift(self, side: str) -> None:
        if f"{side}_sole" in self.controller.contacts:
            self.controller.remove_contact(f"{side}_sole")
        self.controller.insert_level(f"{side}_foot", self.feet[side], after="joint_limits")

    def _land(self, side: str) -> None:
        self.controller.remove_level(f"{side}_foot")
        contact = self.sole_contacts[side]
        contact.reference = self.sole_on_ground[side].copy()
        self.controller.add_contact(contact, keep_reference=True, ramp=CONTACT_RAMP_TIME)


def without_hand(**options) -> ArmStepScenario:
    """The same scenario with the hand contact disabled (``hand_contact=False``).

    The hand touches the table without pushing; during the right step the COM is kept
    over the left sole, the only support. The right foot (highest task priority) still
    reaches its landing placement, but the 0.60 m reach drags the body forward (the hip
    has to be ≥ 0.11 m in front of the sole, module docstring): the ZMP is pushed onto
    the edge of the left sole (constraint (40) saturated) and the COM level, below, is
    infeasible: 3.8 cm (1 ms run; 2.9 cm at 4 ms) off its reference when the foot
    arrives, the torques on their limits, the hand and its orientation levels lost
    too. The step is not feasible as a balanced motion without the hand (Sec. IV-C).
    """
    return ArmStepScenario(hand_contact=False, **options)
