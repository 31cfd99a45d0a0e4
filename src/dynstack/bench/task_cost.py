"""What one more task costs on the one cycle: the bench's five-level built-in stack
(:mod:`dynstack.bench.user_task`) against the same stack with one more level holding the
task, both controllers stepped alternately, cycle by cycle, in this process, along the
states of the first one's closed loop (Talos, RED, active_set, 1 kHz, the rigid
integrator). Per task: the medians of the task rows phase (``Timings.phases
["task_rows"]``: what the task's own rows cost) and of the whole cycle (which adds the
level's share of the levels and of the solve), with and without it.
"""

from __future__ import annotations

import time

import numpy as np

from dynstack import load_robot
from dynstack.bench.user_task import make_controller
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import CoPTask, RelativeSE3Task, SE3Task, SelfCollisionAvoidance

TASK_COST_GOAL_US = 10.0
"""Largest task rows cost of one new task per cycle at the waist stack's sizes (µs)."""


def new_tasks(robot) -> dict:
    """name -> a factory of the task each extra level holds."""
    frames = robot.frames
    return {
        "relative SE3 (right hand in left hand)": lambda: RelativeSE3Task(
            robot, frames["right_hand"], frames["left_hand"], kp=20.0, mask=(1, 1, 1, 0, 0, 0)),
        "SE3 in local axes (head rotation)": lambda: SE3Task(
            robot, frames["head"], kp=20.0, mask=(0, 0, 0, 1, 1, 0), local=True),
        "CoP of the left sole (at its centre)": lambda: CoPTask(robot, "left_sole"),
        "self-collision, right gripper / torso (mesh hulls; influence 1 m: a distance every "
        "cycle)": lambda: SelfCollisionAvoidance(
            robot, [(frames["right_hand"], frames["chest"])], influence=1.0),
        "self-collision, right gripper / torso (mesh hulls; the default influence, 0.1 m: the "
        "hand is farther)": lambda: SelfCollisionAvoidance(
            robot, [(frames["right_hand"], frames["chest"])]),
    }


def task_cost(cycles: int, warmup: int = 50) -> list[dict]:
    """One row per new task: {task, rows_us: (without, with), cycle_us: (without, with)}
    medians over ``cycles`` cycles after ``warmup``."""
    rows = []
    robot = load_robot("talos")
    for name, factory in new_tasks(robot).items():
        robot.update(robot.q_ref, np.zeros(robot.nv))
        plain = make_controller(robot, "builtin")
        extended = make_controller(robot, "builtin")
        extended.insert_level("new task", factory(), after="hands")
        simulator = RigidContactIntegrator(robot, dt=1e-3)
        q, v = robot.q_ref.copy(), np.zeros(robot.nv)
        samples = {"plain": ([], []), "extended": ([], [])}
        for i in range(cycles + warmup):
            order = [("plain", plain), ("extended", extended)]
            if i % 2:
                order.reverse()
            commands = {}
            for side, controller in order:
                start = time.perf_counter()
                commands[side] = controller.step(q, v, i * 1e-3)
                elapsed = time.perf_counter() - start
                if i >= warmup:
                    samples[side][0].append(commands[side].timings.phases["task_rows"])
                    samples[side][1].append(elapsed)
            q, v = simulator.step(q, v, commands["plain"].qdd, plain.contacts.values())
        medians = {side: [float(np.median(s)) * 1e6 for s in pair]
                   for side, pair in samples.items()}
        rows.append({"kind": "task_cost", "task": name, "cycles": cycles,
                     "rows_us": (medians["plain"][0], medians["extended"][0]),
                     "cycle_us": (medians["plain"][1], medians["extended"][1])})
    return rows


def task_cost_goals(rows: list[dict]) -> list[tuple]:
    """(goal, value, target, detail) of the task cost rows."""
    out = []
    for row in rows:
        if row.get("kind") != "task_cost":
            continue
        without, with_task = row["rows_us"]
        cycle_without, cycle_with = row["cycle_us"]
        out.append((
            f"task rows cost of one more level, {row['task']} (µs per cycle)",
            with_task - without, TASK_COST_GOAL_US,
            f"task rows {with_task:.1f} µs vs {without:.1f} µs; whole cycle {cycle_with:.0f} "
            f"vs {cycle_without:.0f} µs; medians of {row['cycles']} cycles, both controllers "
            "stepped alternately in one process"))
    return out


def main() -> None:
    for row in task_cost(2000):
        for goal, value, target, detail in task_cost_goals([row]):
            print(f"{goal}: {value:.1f} (goal ≤ {target}) — {detail}")


if __name__ == "__main__":
    main()
