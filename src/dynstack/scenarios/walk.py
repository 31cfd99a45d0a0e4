"""Walking: a footstep plan, a COM from ZMP preview control, and the strict hierarchy.

The plan (:func:`dynstack.walking.plan_footsteps`): ``steps`` steps of ``stride`` forward,
``lateral`` sideways and ``turn`` of heading in all, then a closing step; the feet start
where the robot stands, their distance is the step width. The ZMP reference runs through
the centres of the stance soles (:meth:`FootstepPlan.zmp_reference`); the COM reference
is the cart-table COM of Kajita's preview servo on it (:mod:`dynstack.walking.preview`),
at the initial COM height, sampled every ``PREVIEW_DT`` and splined (``Sampled``).

Each step: the swing sole's normal force is ramped to 0 over the last ``ramp`` of the
double support (``Controller.release_contact``), its contact then removed and a 6D task
on it inserted just below the joint limits, following :class:`SwingTrajectory` (min-jerk
x, y, yaw; a height bump; zero velocity at touchdown) to ``LANDING_CLEARANCE`` above its
footprint; at touchdown the task is removed and the contact made again on the footprint
(its corrector holds the footprint on the ground), its normal-force bound ramped up over
``ramp``. Stack::

    (40) ≺ torque limits ≺ joint limits ≺ [swing foot] ≺ COM ≺ base orientation
         ≺ posture [≺ force regularization, hqp and pinv]

(the torque limits are the first level of every scenario; they and the joint limits are
both bounds on the motion the robot can make, and hold together in this motion). The
base orientation follows the mean heading of the feet. With the explicit HQP (and PINV)
a force regularization closes the stack: it picks, among the double-support force
distributions the levels above leave free, the one closest to an even share (as in
``lotus``, where the explicit HQP's own last step put forces on the friction pyramid's
edge). RED spends its last freedom on min ‖(u, ψ)‖, the least internal forces K ψ, and
the level would add 24 rows to every RED cycle.

Sizes are measured on the robot: the durations are multiples of the pendulum's time
constant √(z_c / g), the default stride and the step height fractions of the waist height
above the soles (0.2 m and 0.05 m on Talos), the footprints the robot's sole surfaces.

Log columns besides the usual ones: ``zmp_ref`` and ``com_ref`` (N, 3); ``meta["walk"]``
holds the plan, the footprint polygons and the planned final base position.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from dynstack.contacts import Contact
from dynstack.scenarios.base import Phase, Scenario
from dynstack.scenarios.body import Body
from dynstack.tasks import ComTask, ForceRegularization, JointLimits, PostureTask, SE3Task
from dynstack.tasks.trajectories import Sampled, SampledSE3
from dynstack.walking import SwingTrajectory, plan_footsteps, preview_gains, preview_trajectory
from dynstack.walking.footsteps import SIDES
from dynstack.walking.swing import min_jerk

PREVIEW_DT = 5e-3  # s, sampling period of the preview servo (Kajita's)
#: durations in time constants √(z_c/g) of the pendulum (0.30 s on Talos)
SINGLE_SUPPORT_TAU, DOUBLE_SUPPORT_TAU, START_TAU, SETTLE_TAU = 2.7, 1.0, 3.4, 3.4
STRIDE_FRACTION = 0.196  # default stride / waist height above the soles (0.2 m on Talos)
STEP_HEIGHT_FRACTION = 0.05  # swing height / waist height above the soles (5 cm on Talos)
LANDING_CLEARANCE = 1e-3  # m above the footprint at touchdown
RAMP_FRACTION = 0.5  # contact force ramps, fraction of the double support
MU = 0.7  # friction coefficient of the soles (inner pyramid)
KP_SWING, KP_COM, KP_BASE = 400.0, 100.0, 100.0
KP_POSTURE = 10.0
KP_SOLE_CONTACT, KD_SOLE_CONTACT = 100.0, 20.0  # sole contact corrector (rigid contacts hold)
FOOT_GOAL, COM_GOAL = 5e-3, 2e-2  # error norms at the end of a swing and of the walk
BASE_SAMPLE_DT = 0.02  # s, sampling of the base orientation reference
#: rad, the least knee bend the walk starts from (Talos stands at 0.86, romeo at 0.70)
WALK_KNEE_BEND = 0.7


def _yaw(rotation) -> float:
    return math.atan2(rotation[1, 0], rotation[0, 0])


def _rz(angle: float) -> np.ndarray:
    return pin.rpy.rpyToMatrix(0.0, 0.0, angle)


def walking_crouch(body: Body) -> float:
    """How far (m) the walk lowers the COM before the first step: the drop of the hip
    that bends a planar leg, of the robot's thigh and shank (the joints before and after
    the knee), by ``WALK_KNEE_BEND`` from its reference posture (the larger of the two
    legs); 0 for a robot whose reference knees bend as much (Talos, romeo). A stance knee
    near straight is singular, and the walk's constant COM height stretches it further at
    the end of each stance: g1, whose reference knees are nearly straight (0.06 rad),
    fell in MuJoCo in its second step; lowered by this (2.8 cm) it walks, its knees bent
    by 0.41 rad (its pelvis moves back as it crouches, so they bend less than the planar
    leg's)."""
    crouch = 0.0
    for leg in body.legs.values():
        k = leg.middle_joint()
        hip, knee, ankle = leg.origins[k - 1], leg.origins[k], leg.origins[k + 1]
        thigh, shank = np.linalg.norm(knee - hip), np.linalg.norm(ankle - knee)
        bent = math.sqrt(thigh ** 2 + shank ** 2 + 2 * thigh * shank * math.cos(WALK_KNEE_BEND))
        crouch = max(crouch, float(np.linalg.norm(ankle - hip)) - bent)
    return crouch


def sole_surfaces(robot) -> dict:
    """side -> the contact surface on the frame of the robot's ``<side>_foot`` role."""
    surfaces = {}
    for side in SIDES:
        frame = robot.frames.get(f"{side}_foot")
        matches = [s for s in robot.surfaces.values() if s.frame == frame]
        if frame is None or not matches:
            raise ValueError(f"{robot.name} has no contact surface on a {side}_foot frame "
                             f"(roles {sorted(robot.frames)}, surfaces {sorted(robot.surfaces)})")
        surfaces[side] = matches[0]
    return surfaces


class WalkScenario(Scenario):
    """A walk (module docstring).

    Args:
        robot, **options: the :class:`Scenario` arguments.
        steps: number of steps before the closing one.
        stride: forward advance per step, m (default: ``STRIDE_FRACTION`` of the waist
            height).
        turn: total heading change, degrees (positive to the left).
        lateral: leftward advance per step, m.
        single_support, double_support: durations, s (default: from the pendulum's time
            constant).
        step_height: swing height, m (default ``STEP_HEIGHT_FRACTION`` of the waist height).
        crouch: how far the COM goes down during the start phase, m; the walk runs at the
            lowered height (default :func:`walking_crouch`: 0 on Talos, 2.8 cm on g1).
    """

    name = "walk"

    def __init__(self, robot="talos", steps: int = 10, stride: float | None = None,
                 turn: float = 0.0, lateral: float = 0.0, single_support: float | None = None,
                 double_support: float | None = None, step_height: float | None = None,
                 crouch: float | None = None, **options):
        self.walk_options = {"steps": steps, "stride": stride, "turn": turn, "lateral": lateral,
                                 "single_support": single_support, "double_support": double_support,
                                 "step_height": step_height, "crouch": crouch}
        super().__init__(robot, **options)

    # -- plan -------------------------------------------------------------------------------
    def _plan(self):
        robot, o = self.robot, self.walk_options
        self.soles = sole_surfaces(robot)
        placements = {side: robot.placement(s.frame) for side, s in self.soles.items()}
        self.ground = float(np.mean([p.translation[2] for p in placements.values()]))
        waist = robot.placement(robot.frames["waist"])
        waist_height = waist.translation[2] - self.ground
        crouch = walking_crouch(Body(robot)) if o["crouch"] is None else float(o["crouch"])
        height = float(robot.com[2] - self.ground) - crouch
        gravity = float(np.linalg.norm(robot.gravity))
        tau = math.sqrt(height / gravity)
        stride = STRIDE_FRACTION * waist_height if o["stride"] is None else float(o["stride"])
        self.step_height = (STEP_HEIGHT_FRACTION * waist_height if o["step_height"] is None
                            else float(o["step_height"]))
        single = SINGLE_SUPPORT_TAU * tau if o["single_support"] is None else o["single_support"]
        double = DOUBLE_SUPPORT_TAU * tau if o["double_support"] is None else o["double_support"]
        poses = {side: (p.translation[0], p.translation[1], _yaw(p.rotation))
                 for side, p in placements.items()}
        self.plan = plan_footsteps(poses["left"], poses["right"], o["steps"], stride=stride,
                                   lateral=float(o["lateral"]), turn=math.radians(o["turn"]),
                                   single_support=single, double_support=double,
                                   start=START_TAU * tau, settle=SETTLE_TAU * tau)
        self.ramp = RAMP_FRACTION * self.plan.double_support
        # the soles' rotation without their heading: footprints are that, turned
        self.level = {side: _rz(-_yaw(p.rotation)) @ p.rotation for side, p in placements.items()}
        centres = {side: s.points.mean(axis=0)[:2] for side, s in self.soles.items()}
        times = np.arange(0.0, self.plan.end + PREVIEW_DT / 2, PREVIEW_DT)
        zmp_ref = self.plan.zmp_reference(times, centres, robot.com[:2])
        gains = preview_gains(PREVIEW_DT, height, gravity)
        states, _ = preview_trajectory(zmp_ref, gains, robot.com[:2])
        start = self.plan.steps[0].lift
        s = np.clip(times / (0.8 * start), 0.0, 1.0)
        z = robot.com[2] - crouch * min_jerk(s)[0]
        com = np.column_stack([states[:, 0, :], z])
        self.com_reference = Sampled(times, com)
        self._zmp_times, self._zmp_ref = times, zmp_ref
        # the base's (root joint's) planned final position: its initial offset from the
        # feet, turned with them
        finals = self.plan.final_poses()
        mid0 = (placements["left"].translation[:2] + placements["right"].translation[:2]) / 2
        mid1 = (finals["left"][:2] + finals["right"][:2]) / 2
        turned = (finals["left"][2] + finals["right"][2] - poses["left"][2] - poses["right"][2]) / 2
        c, s = math.cos(turned), math.sin(turned)
        self.base_final = mid1 + np.array([[c, -s], [s, c]]) @ (self.q0[:2] - mid0)
        self.base_reference = self._base_reference(waist)

    def _footprint(self, side: str, pose) -> pin.SE3:
        return pin.SE3(_rz(pose[2]) @ self.level[side], np.array([pose[0], pose[1], self.ground]))

    def _base_reference(self, waist: pin.SE3) -> SampledSE3:
        """The waist orientation turned by the mean heading change of the planned feet."""
        plan, yaw0 = self.plan, _yaw(waist.rotation)
        start_yaw = {side: pose[2] for side, pose in plan.initial.items()}
        swings = []
        yaws = dict(start_yaw)
        for step in plan.steps:
            swings.append((step, yaws[step.side]))
            yaws[step.side] = step.yaw
        times = np.arange(0.0, plan.end + BASE_SAMPLE_DT / 2, BASE_SAMPLE_DT)
        placements = []
        for t in times:
            yaws = dict(start_yaw)
            for step, before in swings:
                if t >= step.touchdown:
                    yaws[step.side] = step.yaw
                elif t > step.lift:
                    s = (t - step.lift) / (step.touchdown - step.lift)
                    yaws[step.side] = before + (step.yaw - before) * min_jerk(s)[0]
            heading = (yaws["left"] + yaws["right"]) / 2 - (start_yaw["left"]
                                                             + start_yaw["right"]) / 2
            placements.append(pin.SE3(_rz(yaw0 + heading) @ _rz(-yaw0) @ waist.rotation,
                                      waist.translation))
        return SampledSE3(times, placements)

    # -- stack ------------------------------------------------------------------------------
    def build(self) -> None:
        robot, controller = self.robot, self.controller
        self._plan()
        self.contacts = {
            side: Contact.from_surface(robot, s.name, mu=MU, friction=True, kp=KP_SOLE_CONTACT,
                                       kd=KD_SOLE_CONTACT)
            for side, s in self.soles.items()}
        for contact in self.contacts.values():
            controller.add_contact(contact)
        self.swing = {side: SE3Task(robot, s.frame, kp=KP_SWING, name=f"{side}_foot")
                      for side, s in self.soles.items()}
        com = ComTask(robot, reference=self.com_reference, kp=KP_COM, name="com")
        base = SE3Task(robot, robot.frames["waist"], reference=self.base_reference, kp=KP_BASE,
                       mask=(0, 0, 0, 1, 1, 1), name="base_orientation")
        controller.push_level("joint_limits", JointLimits(robot, dt=self.dt))
        controller.push_level("com", com)
        controller.push_level("base_orientation", base)
        controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=KP_POSTURE))
        if controller.formulation.name != "red":
            controller.push_level("force_regularization", ForceRegularization(robot))
        self.tracked_tasks = [*self.swing.values(), com, base]
        self.column_hooks.append(self._reference_columns)

        plan, events = self.plan, []
        self.phases = [Phase("start", 0.0, plan.steps[0].lift)]
        for k, step in enumerate(plan.steps):
            events += [(step.lift - self.ramp, self._release, step),
                       (step.lift, self._lift, step), (step.touchdown, self._land, step)]
            following = plan.steps[k + 1].lift if k + 1 < len(plan.steps) else plan.end
            self.phases.append(Phase(f"step {k + 1} ({step.side})", step.lift, step.touchdown,
                                     goals={f"{step.side}_foot": FOOT_GOAL}))
            self.phases.append(Phase(f"double support {k + 1}", step.touchdown, following,
                                     goals={"com": COM_GOAL} if k + 1 == len(plan.steps)
                                     else {}))
        self._events = sorted(events, key=lambda event: event[0])
        self._next_event = 0
        self.default_duration = plan.end

    def meta(self) -> dict:
        meta = super().meta()
        corners = {side: s.points[:, :2] for side, s in self.soles.items()}

        def polygon(side, pose):
            c, s = math.cos(pose[2]), math.sin(pose[2])
            return (np.asarray(pose[:2]) + corners[side] @ np.array([[c, s], [-s, c]])).tolist()

        meta["walk"] = {
            "plan": self.plan.as_dict(),
            "footprints": [{"side": side, "polygon": polygon(side, pose), "t": 0.0}
                           for side, pose in self.plan.initial.items()]
            + [{"side": st.side, "polygon": polygon(st.side, st.pose), "t": st.touchdown}
               for st in self.plan.steps],
            "base_final": self.base_final.tolist(),
            "step_height": self.step_height,
            "options": {k: v for k, v in self.walk_options.items()},
        }
        return meta

    def _reference_columns(self, t, q, v, command) -> dict:
        zmp = [np.interp(t, self._zmp_times, self._zmp_ref[:, j]) for j in range(2)]
        return {"zmp_ref": np.array([*zmp, self.ground]),
                "com_ref": self.com_reference.sample(t)[0]}

    # -- contact switches -------------------------------------------------------------------
    def on_cycle(self, t: float) -> None:
        """Run the contact and level switches whose time has come (module docstring)."""
        events = self._events
        while self._next_event < len(events) and events[self._next_event][0] <= t + self.dt / 2:
            _, action, step = events[self._next_event]
            action(step)
            self._next_event += 1

    def _release(self, step) -> None:
        self.controller.release_contact(self.contacts[step.side].name, self.ramp)

    def _lift(self, step) -> None:
        controller, side = self.controller, step.side
        name = self.contacts[side].name
        if name in controller.contacts:
            controller.remove_contact(name)
        start = self.robot.placement(self.soles[side].frame)
        start = pin.SE3(_rz(_yaw(start.rotation)) @ self.level[side], start.translation)
        end = self._footprint(side, step.pose)
        end = pin.SE3(end.rotation, end.translation + [0.0, 0.0, LANDING_CLEARANCE])
        self.swing[side].reference = SwingTrajectory(start, end, step.lift, step.touchdown,
                                                     self.step_height)
        controller.insert_level(f"{side}_foot", self.swing[side], after="joint_limits")

    def _land(self, step) -> None:
        self.controller.remove_level(f"{step.side}_foot")
        contact = self.contacts[step.side]
        contact.reference = self._footprint(step.side, step.pose)
        self.controller.add_contact(contact, keep_reference=True, ramp=self.ramp)
