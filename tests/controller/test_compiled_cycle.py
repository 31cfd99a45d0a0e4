"""The compiled fast path of ``Controller.step`` (RED formulation, ``active_set`` solver).

Every test runs two controllers built the same way, one with ``compiled=True`` and one
with ``compiled=False`` (the generic path), on the same states and times, and checks
that they return the same :class:`Command` to rounding (relative 1e-9 on a scale of
max(1, |expected|)): accelerations, torques, every contact's point forces, wrenches and
CoP, the ZMP, every level's violation by name, the hard levels, the solver's status,
iterations and point x. ``Command.compiled`` tells which path a cycle ran: True on the
compiled controller for the cycles that qualify (a free-floating robot on a contact set
that balances its base, every task a motion task on q̈), False for everything else and
always on the generic controller.

The scenarios of the paper (waist, lotus) are driven by the generic controller's
accelerations; hand-built Talos stacks use fixed random states. Changes between cycles
(gains, references, levels, contacts) are applied to both controllers, and a third,
unchanged controller shows that each change does change the command (so that a fast path
ignoring it would fail the comparison).
"""

from __future__ import annotations

import inspect
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import pytest
from shared_references import assert_close, random_state, standing_soles

import dynstack
from dynstack import Contact, Controller, scenarios
from dynstack.controller import SolverFailure
from dynstack.formulations import _cycle_kernels
from dynstack.formulations.red import ReducedHQP
from dynstack.hqp import _hcod_kernels
from dynstack.scenarios.lotus import RELEASE_TIME, SHIFT_TIME
from dynstack.scenarios.waist import REACH_TIME
from dynstack.tasks import (
    ComTask,
    DampingTask,
    EffortRegularization,
    ForceRegularization,
    GazeTask,
    JointLimits,
    MomentumTask,
    PostureTask,
    SE3Task,
    Task,
    TaskRows,
    TorqueLimits,
    Weighted,
)
from dynstack.tasks.trajectories import MinJerk, MinJerkSE3

TOLERANCE = 1e-9
"""rtol and atol of every comparison of the two paths (rounding only)."""
OBSERVABLE = 1e-7
"""A change counts as changing the command when some quantity moves by more than this."""
DT = 1e-3
TRUNK_JOINTS = ("torso_1_joint", "torso_2_joint", "head_1_joint", "head_2_joint")


# -- comparing commands ---------------------------------------------------------------------

def assert_close_or_nan(actual, expected, tolerance, what):
    """``assert_close`` with NaN where ``expected`` has NaN (the CoP of a contact that
    carries no normal force)."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    nan = np.isnan(expected)
    assert np.array_equal(np.isnan(actual), nan), f"{what}: NaN at {np.isnan(actual)}, not {nan}"
    assert_close(np.where(nan, 0.0, actual), np.where(nan, 0.0, expected), rtol=tolerance,
                 atol=tolerance, what=what)


def _same_reports(actual, expected, where, tolerance):
    names = [report.name for report in actual]
    assert names == [report.name for report in expected], f"{where}: level names {names}"
    for got, want in zip(actual, expected):
        assert_close(got.violation, want.violation, rtol=tolerance, atol=tolerance,
                     what=f"{where}: violation of {want.name!r}")


def assert_same_command(actual, expected, where="", tolerance=TOLERANCE, solver_fields=True,
                        iterations=True):
    """``actual`` equals ``expected`` field by field, to ``tolerance`` (relative to
    max(1, |expected|)); the solver's bookkeeping only when ``solver_fields``: x (unique,
    the min-norm point) and, with ``iterations``, the number of iterations."""
    def close(got, want, what):
        assert_close_or_nan(got, want, tolerance, f"{where}: {what}")

    assert actual.t == expected.t, f"{where}: t {actual.t} != {expected.t}"
    close(actual.qdd, expected.qdd, "qdd")
    close(actual.tau, expected.tau, "tau")
    for kind in ("forces", "wrenches", "cops"):
        got, want = getattr(actual, kind), getattr(expected, kind)
        assert list(got) == list(want), f"{where}: {kind} of {list(got)} != {list(want)}"
        for name in want:
            close(got[name], want[name], f"{kind}[{name!r}]")
    if expected.zmp is None:
        assert actual.zmp is None, f"{where}: zmp {actual.zmp} instead of None"
    else:
        assert actual.zmp is not None, f"{where}: zmp is None"
        close(actual.zmp, expected.zmp, "zmp")
    _same_reports(actual.levels, expected.levels, where, tolerance)
    _same_reports(actual.hard_levels, expected.hard_levels, where, tolerance)
    for name in ("status", "ok", "fallback", "formulation", "skipped"):
        got, want = getattr(actual, name), getattr(expected, name)
        assert got == want, f"{where}: {name} {got!r} != {want!r}"
    if solver_fields and iterations:
        assert actual.iterations == expected.iterations, (
            f"{where}: iterations {actual.iterations} != {expected.iterations}")
    if solver_fields:
        if expected.x is None:
            assert actual.x is None, f"{where}: x given instead of None"
        else:
            close(actual.x, expected.x, "x")


def commands_differ(first, second) -> bool:
    """True when the two commands differ by more than OBSERVABLE in what they command or
    report (the solver's bookkeeping aside)."""
    try:
        assert_same_command(first, second, tolerance=OBSERVABLE, solver_fields=False)
    except AssertionError:
        return True
    return False


def assert_compiled(command, expected: bool, where=""):
    assert command.compiled is expected, (
        f"{where}: Command.compiled is {command.compiled!r}, expected {expected}")


# -- scenarios side by side -----------------------------------------------------------------

def make_scenario(name: str, compiled: bool):
    """The scenario with the RED formulation and the active_set solver, compiled or not."""
    scenario = scenarios.make(name, formulation="red", solver="active_set", dt=DT)
    scenario.controller.compiled = compiled
    return scenario


def advance(name: str, n_cycles: int):
    """(q, v) at cycle ``n_cycles`` of the scenario run by the generic controller alone."""
    scenario = make_scenario(name, compiled=False)
    q, v = scenario.q0.copy(), scenario.v0.copy()
    for i in range(n_cycles):
        t = i * scenario.dt
        scenario.on_cycle(t)
        command = scenario.controller.step(q, v, t)
        q, v = scenario.integrator.step(q, v, command.qdd, scenario.controller.contacts.values())
    return q, v


def compare_scenario(name: str, first: int, n_cycles: int, q=None, v=None):
    """Run fresh compiled and generic instances of the scenario side by side over cycles
    ``first`` to ``first + n_cycles`` from (q, v) (default its initial state), the state
    driven by the generic accelerations; compare every cycle. Returns the generic
    commands."""
    fast, generic = make_scenario(name, True), make_scenario(name, False)
    if q is None:
        q, v = generic.q0.copy(), generic.v0.copy()
    commands = []
    for i in range(first, first + n_cycles):
        t = i * generic.dt
        fast.on_cycle(t)
        generic.on_cycle(t)
        command = fast.controller.step(q, v, t)
        expected = generic.controller.step(q, v, t)
        where = f"{name} t={t:.3f}"
        assert_same_command(command, expected, where)
        assert_compiled(command, True, where)
        assert_compiled(expected, False, where)
        assert list(fast.controller.contacts) == list(generic.controller.contacts), where
        # both integrators, on the same input: both robots then hold the same cache,
        # which the next on_cycle may read (the waist's hold references do)
        fast.integrator.step(q, v, expected.qdd, fast.controller.contacts.values())
        q, v = generic.integrator.step(q, v, expected.qdd, generic.controller.contacts.values())
        commands.append(expected)
    return commands


def test_waist_reach_matches_the_generic_path():
    """Waist motion, the first 150 cycles of the reach (both feet, the hands' MinJerkSE3
    position tasks, the COM on the segment, the waist rectangle, damping)."""
    compare_scenario("waist", first=0, n_cycles=150)


def test_waist_switch_to_the_hold_tasks_matches_the_generic_path():
    """Waist motion across t = REACH_TIME, where ``on_cycle`` replaces each hand level's
    reach task by its hold task (a 6D SE3Task with a new constant reference): the
    compiled path must follow the replaced tasks from that cycle on. The state 40 cycles
    before comes from a run of the generic controller alone; the compared pair starts
    there, both cold, and the switch happens while they run."""
    switch = round(REACH_TIME / DT)
    first = switch - 40
    q, v = advance("waist", first)
    commands = compare_scenario("waist", first, n_cycles=100, q=q, v=v)
    before, after = commands[39], commands[40]
    assert [r.name for r in before.levels] == [r.name for r in after.levels]
    right_hand = [r.name for r in before.levels].index("right_hand")
    assert before.levels[right_hand].violation.shape == (3,)
    assert after.levels[right_hand].violation.shape == (6,)


def test_lotus_lift_off_matches_the_generic_path():
    """Standing lotus around lift-off: the right sole's force is ramped to 0 over
    RELEASE_TIME (``release_contact``), the contact is removed and the foot task inserted
    at the top of the stack; the last cycles stand on the left sole alone."""
    lift = round(SHIFT_TIME / DT)
    first = lift - round(RELEASE_TIME / DT) - 20
    q, v = advance("lotus", first)
    commands = compare_scenario("lotus", first, n_cycles=lift + 40 - first, q=q, v=v)
    assert list(commands[0].forces) == ["left_sole", "right_sole"]
    assert list(commands[-1].forces) == ["left_sole"]
    assert [r.name for r in commands[-1].levels][:2] == ["torque_limits", "right_foot"]


# -- a hand-built Talos stack with every supported kind of task --------------------------------

@dataclass
class World:
    """One controller on its own robot, with its tasks by name."""

    robot: object
    controller: Controller
    tasks: dict = field(default_factory=dict)
    start: dict = field(default_factory=dict)


def talos_world(compiled: bool, **options) -> World:
    """Talos on both soles with every kind of task the compiled path supports::

        joint limits ≺ right hand (position, MinJerkSE3) ≺ COM on the segment between the
        soles ≺ [left hand (6D, constant), gaze] ≺ COM (x, y, MinJerk) ≺ trunk posture
        (MinJerk) ≺ damping with a posture

    ``options`` go to the Controller (formulation, solver, strict, ...).
    """
    robot = dynstack.load_robot("talos")
    soles = standing_soles(robot)
    controller = Controller(robot, compiled=compiled, **options)
    for contact in soles.values():
        controller.add_contact(contact)
    frames = robot.frames
    right, left = robot.placement(frames["right_hand"]), robot.placement(frames["left_hand"])
    target = pin.SE3(right.rotation, right.translation + np.array([0.15, 0.05, 0.2]))
    feet = [robot.placement(contact.frame).translation for contact in soles.values()]
    com = robot.com.copy()
    trunk = list(TRUNK_JOINTS)
    rest = robot.q_ref[[robot.model.joints[robot.model.getJointId(j)].idx_q for j in trunk]]
    tasks = {
        "limits": JointLimits(robot, dt=DT),
        "right_hand": SE3Task(robot, frames["right_hand"], MinJerkSE3([0.0, 0.5], [right, target]),
                              kp=50.0, mask=(1, 1, 1, 0, 0, 0), name="right_hand"),
        "com_segment": ComTask.on_segment(robot, *feet, kp=10.0),
        "left_hand": SE3Task(robot, frames["left_hand"], kp=30.0, name="left_hand"),
        "gaze": GazeTask(robot, frames["camera"], np.array([2.0, 0.3, 1.4]), kp=20.0),
        "com_xy": ComTask(robot, MinJerk([0.0, 0.5], [com, com + [0.02, -0.03, 0.0]]),
                          kp=20.0, mask=(1, 1, 0), name="com_xy"),
        "posture": PostureTask(robot, MinJerk([0.0, 0.4], [rest, rest + 0.1]), kp=25.0,
                               joints=trunk),
        "damping": DampingTask(robot, kd=10.0, posture=robot.q_ref, kp=1.0),
    }
    controller.push_level("joint_limits", tasks["limits"])
    controller.push_level("right_hand", tasks["right_hand"])
    controller.push_level("com_segment", tasks["com_segment"])
    controller.push_level("left_hand_and_gaze", [tasks["left_hand"], tasks["gaze"]])
    controller.push_level("com_xy", tasks["com_xy"])
    controller.push_level("posture", tasks["posture"])
    controller.push_level("damping", tasks["damping"])
    return World(robot, controller, tasks, {"right_hand": right, "left_hand": left, "com": com})


def standing_states(robot, n: int, seed: int):
    """``n`` states near the reference posture, the base at its reference placement (the
    soles move only with the legs' small joint offsets), with random velocities."""
    rng = np.random.default_rng(seed)
    states = []
    for _ in range(n):
        q, v = random_state(robot, rng, joint_noise=0.02, velocity_noise=0.2)
        q[:7] = robot.q_ref[:7]
        states.append((q, v))
    return states


def step_and_compare(fast: World, generic: World, q, v, t, where, compiled=True,
                     solver_fields=True, iterations=False):
    """One step of both worlds at (q, v, t), compared (the solver's x only with
    ``solver_fields``, its iterations also with ``iterations``); the generic command.

    Iterations are not compared by default: the one-call cycle compiles the solver's
    kernel inside another function, where fast-math contractions may round differently,
    and on the degenerate states of this hand-built stack the search can then take
    another path to the same optimum (x, unique, is compared)."""
    command = fast.controller.step(q, v, t)
    expected = generic.controller.step(q, v, t)
    assert_same_command(command, expected, where, solver_fields=solver_fields,
                        iterations=iterations)
    assert_compiled(command, compiled, where)
    assert_compiled(expected, False, where)
    return expected


def test_random_states_of_a_full_talos_stack_match_the_generic_path():
    """20 random states (random base placement, small joint offsets, random velocities)
    of the full hand-built stack, the sole contacts made anew at each state (their
    normals follow the soles): every command matches the generic one, x included (not
    the iterations, :func:`step_and_compare`: state 3 takes 43 against 45 on bitwise
    equal levels, the kernel alone 45 on both)."""
    fast, generic = talos_world(True), talos_world(False)
    rng = np.random.default_rng(7)
    for k in range(20):
        q, v = random_state(fast.robot, rng, joint_noise=0.05, velocity_noise=0.2)
        for world in (fast, generic):
            world.robot.update(q, v)
            for name in ("left_sole", "right_sole"):
                world.controller.remove_contact(name)
                world.controller.add_contact(Contact.from_surface(world.robot, name))
        step_and_compare(fast, generic, q, v, 0.02 * k, f"state {k}")


# -- changes between cycles -----------------------------------------------------------------

def _shifted(placement, offset):
    return pin.SE3(placement.rotation, placement.translation + np.asarray(offset, float))


def _replace_right_hand(world):
    frame = world.robot.frames["right_hand"]
    reference = _shifted(world.start["right_hand"], [0.1, 0.0, 0.1])
    task = SE3Task(world.robot, frame, reference, kp=80.0, name="right_hand_6d")
    world.controller.stack["right_hand"].tasks[0] = task


def _insert_waist(world):
    task = SE3Task(world.robot, world.robot.frames["waist"], kp=40.0, mask=(0, 0, 1, 1, 1, 1),
                   name="waist")
    world.controller.insert_level("waist", task, before="com_xy")


def _ramp_back_right_sole(world):
    contact = world.controller.remove_contact("right_sole")
    world.controller.add_contact(contact, ramp=3 * DT)


def _add_right_hand_contact(world):
    world.controller.add_contact(Contact.from_surface(world.robot, "right_hand"), ramp=2 * DT)


def _set(getter, name, value):
    """A change: ``setattr(getter(world), name, value)``."""
    def change(world):
        setattr(getter(world), name, value)
    return change


def _task(name):
    return lambda world: world.tasks[name]


def _contact(name):
    return lambda world: world.controller.contacts[name]


CHANGES = {
    "kp_scalar": _set(_task("right_hand"), "kp", 5.0),
    "kd_array": _set(_task("com_xy"), "kd", np.array([3.0, 4.0, 5.0])),
    "posture_kp_array": _set(_task("posture"), "kp", np.array([1.0, 2.0, 3.0, 4.0])),
    "gaze_kp": _set(_task("gaze"), "kp", 2.0),
    "se3_reference": lambda w: setattr(
        w.tasks["left_hand"], "reference", _shifted(w.start["left_hand"], [0.05, 0.05, 0.1])),
    "se3_trajectory": lambda w: setattr(
        w.tasks["right_hand"], "reference",
        MinJerkSE3([0.0, 0.01], [w.start["right_hand"],
                                 _shifted(w.start["right_hand"], [0.0, -0.1, 0.05])])),
    "com_reference": lambda w: setattr(
        w.tasks["com_xy"], "reference", w.start["com"] + np.array([-0.03, 0.02, 0.0])),
    "com_trajectory": lambda w: setattr(
        w.tasks["com_xy"], "reference",
        MinJerk([0.0, 0.01], [w.start["com"], w.start["com"] + [0.0, 0.04, 0.0]])),
    "posture_reference": _set(_task("posture"), "q_ref", np.array([0.2, -0.1, 0.3, 0.1])),
    "gaze_target": _set(_task("gaze"), "target", np.array([1.5, -0.8, 0.6])),
    "replace_task": _replace_right_hand,
    "replace_level_tasks": lambda w: setattr(
        w.controller.stack["left_hand_and_gaze"], "tasks", [w.tasks["gaze"]]),
    "push_level": lambda w: w.controller.push_level(
        "extra_posture", PostureTask(w.robot, w.robot.q_ref, kp=5.0, name="extra_posture")),
    "insert_level": _insert_waist,
    "remove_level": lambda w: w.controller.remove_level("com_xy"),
    "remove_contact": lambda w: w.controller.remove_contact("right_sole"),
    "add_contact_with_ramp": _ramp_back_right_sole,
    "add_new_contact": _add_right_hand_contact,
    "release_contact": lambda w: w.controller.release_contact("right_sole", 3 * DT),
    "mu": _set(_contact("left_sole"), "mu", 0.02),
    "friction": _set(_contact("right_sole"), "friction", False),
    "contact_kp": _set(_contact("left_sole"), "kp", 200.0),
    "contact_kd": _set(_contact("right_sole"), "kd", 30.0),
    "se3_frame": _set(_task("right_hand"), "frame", "arm_right_7_link"),
    "contact_frame": _set(_contact("right_sole"), "frame", "leg_right_6_link"),
}


@pytest.mark.parametrize("change", list(CHANGES))
def test_a_change_between_cycles_is_followed_exactly(change):
    """Two cycles, then the change on the compiled and the generic controllers, then six
    cycles compared (a ramp or a release ends within them). A third controller left
    unchanged shows that the change changes the command."""
    fast, generic, unchanged = talos_world(True), talos_world(False), talos_world(False)
    states = standing_states(fast.robot, 8, seed=3)
    changed = False
    for k, (q, v) in enumerate(states):
        if k == 2:
            for world in (fast, generic):
                CHANGES[change](world)
        expected = step_and_compare(fast, generic, q, v, k * DT, f"{change}, cycle {k}")
        reference = unchanged.controller.step(q, v, k * DT)
        changed = changed or (k >= 2 and commands_differ(expected, reference))
    assert changed, f"{change!r} changed nothing: the test would not see it ignored"


def test_released_and_removed_contacts_leave_the_contact_set():
    """After a release (ramp of 3 cycles) the contact is gone from both controllers and
    from the command, as on the generic path."""
    fast, generic = talos_world(True), talos_world(False)
    for k, (q, v) in enumerate(standing_states(fast.robot, 6, seed=5)):
        if k == 1:
            for world in (fast, generic):
                world.controller.release_contact("left_sole", 3 * DT)
        command = step_and_compare(fast, generic, q, v, k * DT, f"cycle {k}")
    assert list(command.forces) == ["right_sole"]
    assert list(fast.controller.contacts) == list(generic.controller.contacts) == ["right_sole"]


# -- gains ----------------------------------------------------------------------------------

@pytest.mark.parametrize("task, gain", [("right_hand", "kp"), ("right_hand", "kd"),
                                        ("com_xy", "kp"), ("com_segment", "kd"),
                                        ("gaze", "kp"), ("posture", "kd"), ("damping", "kd")])
def test_gain_arrays_are_read_only_and_assignment_still_works(task, gain):
    """Writing into a gain array raises numpy's read-only ValueError (it would otherwise be
    silently ignored by a path that copied the gains); assigning the attribute works and
    the next step follows it."""
    fast, generic = talos_world(True), talos_world(False)
    (q, v), (q2, v2) = standing_states(fast.robot, 2, seed=11)
    step_and_compare(fast, generic, q, v, 0.0, "before")
    before = getattr(fast.tasks[task], gain).copy()
    with pytest.raises(ValueError, match="read-only"):
        getattr(fast.tasks[task], gain)[0] = before[0] + 1.0
    assert np.array_equal(getattr(fast.tasks[task], gain), before)
    for world in (fast, generic):
        setattr(world.tasks[task], gain, 2.5)
    assert np.all(getattr(fast.tasks[task], gain) == 2.5)
    step_and_compare(fast, generic, q2, v2, DT, "after")


def test_compiled_is_on_by_default_and_can_be_switched_per_controller():
    """``Controller.compiled`` defaults to True, and setting it to False after
    construction makes the next cycle run the generic path."""
    world = talos_world(True)
    default = Controller(world.robot)
    assert default.compiled is True
    (q, v), (q2, v2) = standing_states(world.robot, 2, seed=13)
    assert_compiled(world.controller.step(q, v, 0.0), True, "compiled")
    world.controller.compiled = False
    assert_compiled(world.controller.step(q2, v2, DT), False, "switched off")


# -- cycles that do not qualify --------------------------------------------------------------

class _UserJointTask(Task):
    """A user task: one row on q̈, the last joint's acceleration to 0."""

    def __init__(self, robot):
        super().__init__(robot, "user")

    def compute(self, robot, contacts, t):
        row = np.zeros((1, robot.nv))
        row[0, -1] = 1.0
        return TaskRows(E_qdd=row, lower=[0.0], upper=[0.0])


def small_world(compiled: bool, extra=None, robot_name="talos", feet=True, **options) -> World:
    """A hand task, the COM and damping (``extra(robot)``: one more level before damping),
    on both soles when ``feet``; ur5: the tool task alone."""
    robot = dynstack.load_robot(robot_name)
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot, compiled=compiled, **options)
    if robot_name == "ur5":
        tool = robot.frames["tool"]
        target = _shifted(robot.placement(tool), [0.05, -0.02, 0.03])
        controller.push_level("tool", SE3Task(robot, tool, target, kp=20.0))
        return World(robot, controller)
    if feet:
        for contact in standing_soles(robot).values():
            controller.add_contact(contact)
    hand = robot.frames["right_hand"]
    target = _shifted(robot.placement(hand), [0.1, 0.0, 0.1])
    controller.push_level("right_hand", SE3Task(robot, hand, target, kp=30.0,
                                                mask=(1, 1, 1, 0, 0, 0)))
    controller.push_level("com", ComTask(robot, robot.com + [0.01, 0.0, 0.0], kp=10.0))
    if extra is not None:
        controller.push_level("extra", extra(robot))
    controller.push_level("damping", DampingTask(robot, kd=5.0))
    return World(robot, controller)


NOT_QUALIFYING = {
    "hqp": {"formulation": "hqp"},
    "pinv": {"formulation": "pinv", "drop_inequalities": True},
    "force_regularization_dict": {"extra": lambda robot: ForceRegularization(
        robot, reference={"left_sole": np.zeros(12)})},
    "momentum": {"extra": lambda robot: MomentumTask(robot, kd=1.0)},
    "user_task": {"extra": _UserJointTask},
    "weighted_user_task": {"extra": lambda robot: Weighted(robot, _UserJointTask(robot), 2.0)},
    "no_contact": {"feet": False},
    "ur5": {"robot_name": "ur5"},
}


TORQUE_AND_WEIGHTED = {
    "torque_limits": TorqueLimits,
    "torque_limits_scaled": lambda robot: TorqueLimits(robot, scale=0.3),
    "effort_regularization": EffortRegularization,
    "weighted_posture": lambda robot: Weighted(robot, PostureTask(robot, robot.q_ref), 2.0),
    "weighted_torque_limits": lambda robot: Weighted(robot, TorqueLimits(robot), 0.5),
    "force_regularization": ForceRegularization,
    "force_regularization_zero": lambda robot: Weighted(
        robot, ForceRegularization(robot, weight=0.1, reference="zero"), 2.0),
    "two_weighted_tasks": lambda robot: [
        Weighted(robot, EffortRegularization(robot), 3.0),
        Weighted(robot, SE3Task(robot, robot.frames["left_hand"], kp=5.0), 0.2)],
}


@pytest.mark.parametrize("solver", ["daqp", "cascade"])
def test_the_other_backends_run_compiled(solver):
    """The compiled cycle builds RED's levels whatever the backend that solves them: with
    daqp and the cascade too, the generic path's command (the cascade's iteration counts
    aside: its ProxQP may thread its products)."""
    fast, generic = small_world(True, solver=solver), small_world(False, solver=solver)
    for k, (q, v) in enumerate(standing_states(fast.robot, 3, seed=43)):
        step_and_compare(fast, generic, q, v, k * DT, f"{solver}, cycle {k}", compiled=True,
                         solver_fields=solver != "cascade")


@pytest.mark.parametrize("case", list(TORQUE_AND_WEIGHTED))
def test_torque_rows_and_weighted_tasks_run_compiled(case):
    """Rows on τ (torque limits, effort regularization), on f (force regularization with
    a constant reference) and ``Weighted`` tasks have row writers: compiled, with the
    generic path's command."""
    extra = TORQUE_AND_WEIGHTED[case]
    fast, generic = small_world(True, extra=extra), small_world(False, extra=extra)
    for k, (q, v) in enumerate(standing_states(fast.robot, 4, seed=31)):
        step_and_compare(fast, generic, q, v, k * DT, f"{case}, cycle {k}", compiled=True)


@pytest.mark.parametrize("case", list(NOT_QUALIFYING))
def test_cycles_that_do_not_qualify_run_the_generic_path(case):
    """Other formulations, tasks without row writer (a momentum task, a force
    regularization whose reference is a dict, a user task, weighted or not), no contact, a
    fixed-base robot: ``compiled`` is False and the command is the one of a
    ``compiled=False`` controller."""
    fast, generic = small_world(True, **NOT_QUALIFYING[case]), small_world(False,
                                                                           **NOT_QUALIFYING[case])
    rng = np.random.default_rng(17)
    for k in range(3):
        q, v = random_state(fast.robot, rng, joint_noise=0.02, velocity_noise=0.1)
        if fast.robot.has_free_flyer:
            q[:7] = fast.robot.q_ref[:7]
        step_and_compare(fast, generic, q, v, k * DT, f"{case}, cycle {k}", compiled=False)


def test_the_same_stack_qualifies_again_once_the_momentum_level_is_removed():
    """The path is chosen per cycle: with a MomentumTask (no row writer) the cycle is
    generic, once that level is removed the next cycle is compiled, with the same command
    as the generic path."""
    momentum = lambda robot: MomentumTask(robot, kd=1.0)  # noqa: E731
    fast, generic = small_world(True, extra=momentum), small_world(False, extra=momentum)
    (q, v), (q2, v2) = standing_states(fast.robot, 2, seed=19)
    step_and_compare(fast, generic, q, v, 0.0, "with the momentum task", compiled=False)
    for world in (fast, generic):
        world.controller.remove_level("extra")
    step_and_compare(fast, generic, q2, v2, DT, "without", compiled=True)


# -- errors ---------------------------------------------------------------------------------

class _NaNTrajectory:
    """A user trajectory whose samples are NaN (a broken reference)."""

    def sample(self, t):
        return np.full(3, np.nan), np.zeros(3), np.zeros(3)


NAN_REFERENCES = {
    "se3": ("right_hand", lambda w: setattr(
        w.tasks["right_hand"], "reference",
        pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0])))),
    "com_trajectory": ("com_xy", lambda w: setattr(w.tasks["com_xy"], "reference",
                                                   _NaNTrajectory())),
}


@pytest.mark.parametrize("case", list(NAN_REFERENCES))
def test_a_nan_reference_raises_naming_its_level(case):
    """After a good cycle, a NaN reference makes both paths raise the same exception type,
    whose message names the level of the broken task."""
    level, change = NAN_REFERENCES[case]
    fast, generic = talos_world(True), talos_world(False)
    (q, v), (q2, v2) = standing_states(fast.robot, 2, seed=23)
    step_and_compare(fast, generic, q, v, 0.0, "before")
    errors = []
    for world in (fast, generic):
        change(world)
        with pytest.raises(ValueError) as error:
            world.controller.step(q2, v2, DT)
        errors.append(error)
    assert errors[0].type is errors[1].type
    for error in errors:
        assert level in str(error.value), str(error.value)


# -- solver failures ------------------------------------------------------------------------

class FailingSolves:
    """Makes the active_set kernel report a failure on the problems ``fails(n_levels)``
    selects: ``"nan"`` a numerical failure with a NaN point, ``"cap"`` the iteration cap
    with the kernel's true point.

    The kernel is replaced in every dynstack module that holds it (``from ... import``
    aliases included), and the compiled cycle's one-call solve
    (``_cycle_kernels.red_cycle_solved``, which calls the kernel from compiled code) reports
    the same failure, so that the compiled path's retry by the backend reaches the replaced
    kernel; ``calls`` counts the solves either saw, so that a test can check that the
    compiled path went through them.
    """

    def __init__(self, monkeypatch, mode: str):
        self.mode, self.calls, self.fails = mode, 0, lambda n_levels: False
        real = _hcod_kernels.solve_hierarchy
        real_cycle = _cycle_kernels.red_cycle_solved

        parameters = list(inspect.signature(real_cycle.py_func).parameters)
        activity_index = parameters.index("activity")  # (levels + 1, m): its working sets

        def red_cycle_solved(*args):
            self.calls += 1
            out = real_cycle(*args)
            if not self.fails(len(args[activity_index]) - 1):
                return out
            failed = (_hcod_kernels.STATUS_NUMERICAL_FAILURE if self.mode == "nan"
                      else _hcod_kernels.STATUS_ITERATION_LIMIT)
            return (out[0], failed, *out[2:])

        monkeypatch.setattr(_cycle_kernels, "red_cycle_solved", red_cycle_solved)

        def solve_hierarchy(*args):
            self.calls += 1
            iterations, status, trial_failures = real(*args)
            ends, x = args[3], args[12]
            if not self.fails(len(ends) - 1):
                return iterations, status, trial_failures
            if self.mode == "nan":
                x[:] = np.nan
                return iterations, _hcod_kernels.STATUS_NUMERICAL_FAILURE, trial_failures
            return iterations, _hcod_kernels.STATUS_ITERATION_LIMIT, trial_failures

        for name, module in list(sys.modules.items()):
            if name.startswith("dynstack") and getattr(module, "solve_hierarchy", None) is real:
                monkeypatch.setattr(module, "solve_hierarchy", solve_hierarchy)


def failing_pair(monkeypatch, mode, **options):
    """Compiled and generic worlds after one good compared cycle, the failure hook, the
    states and that cycle's command; the hook fails the full stack (not the fallback's
    damping stack) until told otherwise."""
    fast, generic = talos_world(True, **options), talos_world(False, **options)
    states = standing_states(fast.robot, 4, seed=29)
    first = step_and_compare(fast, generic, *states[0], 0.0, "good cycle")
    failing = FailingSolves(monkeypatch, mode)
    full = len(first.hard_levels) + len(first.levels)
    failing.fails = lambda n_levels: n_levels == full
    return fast, generic, failing, states, first


def step_both_failing(fast, generic, failing, q, v, t, where):
    """One step of both worlds through the failure hook, compared (iterations aside: a
    failed attempt's count may be added); checks that the compiled step reached the hook.
    Returns the generic command."""
    failing.calls = 0
    command = fast.controller.step(q, v, t)
    assert failing.calls > 0, "the compiled path did not call the active_set kernel"
    expected = generic.controller.step(q, v, t)
    assert_same_command(command, expected, where, solver_fields=False)
    assert_close(command.x, expected.x, rtol=TOLERANCE, atol=TOLERANCE, what=f"{where}: x")
    return expected


@pytest.mark.parametrize("mode, fallback, status", [("nan", "damping", "NUMERICAL_FAILURE"),
                                                    ("cap", "best_point", "ITERATION_LIMIT")])
def test_a_solver_failure_falls_back_as_on_the_generic_path(monkeypatch, mode, fallback, status):
    """A failed solve of the full stack gives the generic path's fallback command (damping
    when the point is NaN, the best point when it meets the hard levels), and the next
    good cycle matches again."""
    fast, generic, failing, states, _ = failing_pair(monkeypatch, mode)
    expected = step_both_failing(fast, generic, failing, *states[1], DT, "failed")
    assert (expected.ok, expected.fallback, expected.status) == (False, fallback, status)
    failing.fails = lambda n_levels: False
    step_and_compare(fast, generic, *states[2], 2 * DT, "after the failure")


def counted_formulation_solves(monkeypatch) -> list:
    """A list that gets an entry at every ``ReducedHQP.solve`` (the backend's Python
    entry) from now on."""
    entries = []
    solve = ReducedHQP.solve

    def counted(self, *args):
        entries.append(1)
        return solve(self, *args)

    monkeypatch.setattr(ReducedHQP, "solve", counted)
    return entries


def test_active_set_cycles_solve_in_the_compiled_call(monkeypatch):
    """With active_set the compiled cycle solves in its one call: the formulation's solve
    (the backend's Python entry) is not called, and the solver time is the kernel's, inside
    the cycle's time."""
    fast, generic = talos_world(True), talos_world(False)
    states = standing_states(fast.robot, 3, seed=37)
    entries = counted_formulation_solves(monkeypatch)
    for k, (q, v) in enumerate(states):
        before = time.perf_counter()
        step_and_compare(fast, generic, q, v, k * DT, f"cycle {k}")
        elapsed = time.perf_counter() - before
        command = fast.controller._previous
        assert 0.0 < command.timings.solver < command.timings.formulation + command.timings.solver
        assert command.timings.formulation + command.timings.solver <= elapsed
    assert len(entries) == len(states)  # the generic world's solves only


def test_a_compiled_solve_not_optimal_at_once_is_solved_again_by_the_backend(monkeypatch):
    """A one-call solve that ends at the iteration cap (a warm start that must be
    abandoned, say) is solved again by the backend, whose retries give the generic path's
    command; the cycle stays compiled."""
    fast, generic = talos_world(True), talos_world(False)
    states = standing_states(fast.robot, 3, seed=41)
    step_and_compare(fast, generic, *states[0], 0.0, "first")
    real = _cycle_kernels.red_cycle_solved

    def capped(*args):
        out = real(*args)
        return (out[0], _hcod_kernels.STATUS_ITERATION_LIMIT, *out[2:])

    monkeypatch.setattr(_cycle_kernels, "red_cycle_solved", capped)
    entries = counted_formulation_solves(monkeypatch)
    for k, (q, v) in enumerate(states[1:], start=1):
        entries.clear()
        step_and_compare(fast, generic, q, v, k * DT, f"retried {k}")
        assert len(entries) == 2  # the compiled cycle's retry and the generic world's solve


def test_repeated_failures_repeat_the_previous_command(monkeypatch):
    """When the damping fallback fails too, both paths return the previous command."""
    fast, generic, failing, states, previous = failing_pair(monkeypatch, "nan")
    failing.fails = lambda n_levels: True
    expected = step_both_failing(fast, generic, failing, *states[1], DT, "failed")
    assert expected.fallback == "previous_command" and not expected.ok
    assert np.array_equal(expected.tau, previous.tau)


def test_strict_and_first_cycle_failures_raise_on_both_paths(monkeypatch):
    """strict=True raises SolverFailure on a failure; a first cycle whose fallback fails too
    raises it without strict, on both paths."""
    fast, generic, failing, states, _ = failing_pair(monkeypatch, "nan", strict=True)
    for world in (fast, generic):
        with pytest.raises(SolverFailure, match="NUMERICAL_FAILURE"):
            world.controller.step(*states[1], DT)
    failing.fails = lambda n_levels: True
    for compiled in (True, False):
        world = talos_world(compiled)
        with pytest.raises(SolverFailure, match="first cycle"):
            world.controller.step(*states[2], 0.0)


def test_a_stack_without_row_writers_is_not_described_again_every_cycle(monkeypatch):
    """The decision that a stack does not qualify is kept while the stack does not
    change: the tasks are not asked for their row writers' descriptions every cycle."""
    calls = {"n": 0}
    real = PostureTask.compiled_rows

    def counting(self, robot, contacts):
        calls["n"] += 1
        return real(self, robot, contacts)

    monkeypatch.setattr(PostureTask, "compiled_rows", counting)
    fast = small_world(True, extra=lambda robot: [
        PostureTask(robot, robot.q_ref, kp=1.0),
        ForceRegularization(robot, reference={"left_sole": np.zeros(12)})])
    first = None
    for k, (q, v) in enumerate(standing_states(fast.robot, 5, seed=37)):
        assert fast.controller.step(q, v, k * DT).compiled is False
        first = calls["n"] if first is None else first
    # one description of the posture and damping tasks (a PostureTask too), at the first
    assert first == 2 and calls["n"] == first, f"{calls['n']} descriptions in 5 cycles"
    fast.controller.remove_level("extra")
    assert fast.controller.step(q, v, 5 * DT).compiled is True


class _ShiftedMinJerk(MinJerk):
    """A MinJerk subclass with its own ``sample``: not one the compiled call may sample."""

    def sample(self, t):
        value, velocity, acceleration = super().sample(t)
        return value + 0.05, velocity, acceleration


def test_trajectories_are_sampled_in_the_compiled_call_unless_subclassed():
    """MinJerk and MinJerkSE3 references are sampled inside the compiled call, a subclass
    with its own ``sample`` by its ``sample``: both as on the generic path."""
    def extra(robot):
        joints = list(TRUNK_JOINTS[:2])
        start = np.array([robot.q[robot.model.joints[robot.model.getJointId(j)].idx_q]
                          for j in joints])
        return [PostureTask(robot, _ShiftedMinJerk([0.0, 0.01], [start, start + 0.1]),
                            kp=5.0, joints=joints),
                PostureTask(robot, MinJerk([0.0, 0.01], [start, start - 0.1]), kp=5.0,
                            joints=joints)]

    fast, generic = small_world(True, extra=extra), small_world(False, extra=extra)
    plan = None
    for k, (q, v) in enumerate(standing_states(fast.robot, 6, seed=41)):
        step_and_compare(fast, generic, q, v, k * 0.002, f"cycle {k}", compiled=True)
        plan = fast.controller._compiled_cycle
    assert len(plan.samplers) == 1  # the subclass; the MinJerk is sampled in the kernel
