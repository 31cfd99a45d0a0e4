"""How the cost of a cycle grows: with the robot, the number of levels, the contacts.

A generic stack built from a robot's roles (so that every humanoid of the catalogue
runs it): both soles in contact (full sole rectangles),

    joint limits ≺ right hand ≺ left hand ≺ COM ≺ waist ≺ damping

the hands and the COM's ground projection held where they are (a COM held at its
height would contradict the waist below it), the waist going down WAIST_DROP in
WAIST_TIME (minimum jerk) so that the problem changes every cycle; integrated with the
rigid-contact integrator like the scenarios. Three sweeps:

* robots: simple_humanoid, g1, talos, romeo, icub, full stack;
* levels (talos): the first k levels of the stack, k = 1..6;
* contacts (talos): left sole; both soles; both soles + right hand; + left hand.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.bench.common import WARMUP_CYCLES, stats

ROBOTS = ("simple_humanoid", "g1", "talos", "romeo", "icub")
LEVELS = ("joint_limits", "right_hand", "left_hand", "com", "waist", "damping")
CONTACT_SETS = (
    ("left_sole",),
    ("left_sole", "right_sole"),
    ("left_sole", "right_sole", "right_hand"),
    ("left_sole", "right_sole", "right_hand", "left_hand"),
)
WAIST_DROP = 0.03  # m
WAIST_TIME = 1.0  # s


def build(
    robot_name: str,
    formulation: str,
    solver: str,
    levels=LEVELS,
    contacts=("left_sole", "right_sole"),
    dt: float = 1e-3,
):
    """(robot, controller) with the generic stack."""
    from dynstack import Contact, Controller, load_robot
    from dynstack.tasks import ComTask, DampingTask, JointLimits, SE3Task
    from dynstack.tasks.trajectories import MinJerkSE3

    robot = load_robot(robot_name)
    robot.update(robot.q_ref, np.zeros(robot.nv))
    options = {"drop_inequalities": True} if formulation == "pinv" else {}
    controller = Controller(robot, formulation=formulation, solver=solver, **options)
    for surface in contacts:
        controller.add_contact(Contact.from_surface(robot, surface))
    waist = robot.frames["waist"]
    start = robot.placement(waist)
    end = pin.SE3(start.rotation, start.translation - np.array([0.0, 0.0, WAIST_DROP]))
    makers = {
        "joint_limits": lambda: JointLimits(robot, dt=dt),
        "right_hand": lambda: SE3Task(
            robot, robot.frames["right_hand"], kp=50.0, name="right_hand"
        ),
        "left_hand": lambda: SE3Task(robot, robot.frames["left_hand"], kp=50.0, name="left_hand"),
        "com": lambda: ComTask(robot, reference=robot.com.copy(), kp=10.0, mask=(1, 1, 0),
                               name="com"),
        "waist": lambda: SE3Task(
            robot,
            waist,
            reference=MinJerkSE3([0.0, WAIST_TIME], [start, end]),
            kp=50.0,
            mask=(0, 0, 1, 1, 1, 1),
            name="waist",
        ),
        "damping": lambda: DampingTask(robot, kd=10.0),
    }
    for name in levels:
        if name in ("right_hand", "left_hand") and name in contacts:
            continue  # the hand is in contact: no task on it
        controller.push_level(name, makers[name]())
    return robot, controller


def measure(
    robot_name: str,
    formulation: str,
    solver: str,
    cycles: int,
    dt: float = 1e-3,
    warmup: int = WARMUP_CYCLES,
    **build_options,
) -> dict:
    from dynstack.sim import RigidContactIntegrator

    robot, controller = build(robot_name, formulation, solver, dt=dt, **build_options)
    integrator = RigidContactIntegrator(robot, dt)
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    formulation_us, solver_us, iterations, statuses, errors = [], [], [], {}, []
    tracked = [
        task
        for level in controller.stack
        for task in level.tasks
        if level.name not in ("joint_limits", "damping")
    ]
    for i in range(cycles + warmup):
        command = controller.step(q, v, i * dt)
        if i >= warmup:
            formulation_us.append(command.timings.formulation * 1e6)
            solver_us.append(command.timings.solver * 1e6)
            iterations.append(command.iterations)
            statuses[command.status] = statuses.get(command.status, 0) + 1
            norms = [np.linalg.norm(task.error(robot, i * dt)) for task in tracked]
            errors.append(max(norms) if norms else np.nan)
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
    formulation_us, solver_us = np.array(formulation_us), np.array(solver_us)
    return {
        "scenario": "growth",
        "robot": robot_name,
        "formulation": formulation,
        "solver": solver if formulation != "pinv" else "pinv",
        "warm": solver == "active_set" and formulation != "pinv",
        "cycles": cycles,
        "formulation_us": stats(formulation_us),
        "solver_us": stats(solver_us),
        "cycle_us": stats(formulation_us + solver_us),
        "iterations": stats(iterations),
        "max_task_error": stats(errors),
        "statuses": statuses,
        "nv": robot.nv,
        "levels": len(controller.stack),
        "contacts": len(controller.contacts),
        "contact_names": list(controller.contacts),
    }


def sweeps(
    formulations, solver: str, cycles: int, robots=ROBOTS, levels=True, contacts=True, log=print
) -> list[dict]:
    """Rows of the three sweeps (``sweep``: robot, levels or contacts)."""
    rows = []

    def add(make_row, sweep, robot="talos", formulation=""):
        try:
            row = make_row()
        except Exception as error:  # noqa: BLE001 - one case failing must not stop the bench
            log(
                f"  growth {sweep:<8} {robot:<16} {formulation:<4} FAILED: "
                f"{type(error).__name__}: {error}"
            )
            return
        row["sweep"] = sweep
        rows.append(row)
        log(
            f"  growth {sweep:<8} {row['robot']:<16} {row['formulation']:<4} "
            f"levels {row['levels']} contacts {row['contacts']}: cycle median "
            f"{row['cycle_us']['median']:7.0f} µs (solver {row['solver_us']['median']:6.0f})"
        )

    for formulation in formulations:
        for robot in robots:
            add(
                lambda robot=robot, formulation=formulation: measure(
                    robot, formulation, solver, cycles
                ),
                "robot",
                robot,
                formulation,
            )
        if levels:
            for k in range(1, len(LEVELS) + 1):
                add(
                    lambda formulation=formulation, k=k: measure(
                        "talos", formulation, solver, cycles, levels=LEVELS[:k]
                    ),
                    "levels",
                    "talos",
                    formulation,
                )
        if contacts:
            for contact_set in CONTACT_SETS:
                add(
                    lambda formulation=formulation, contact_set=contact_set: measure(
                        "talos", formulation, solver, cycles, contacts=contact_set
                    ),
                    "contacts",
                    "talos",
                    formulation,
                )
    return rows
