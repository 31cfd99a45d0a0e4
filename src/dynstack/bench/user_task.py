"""The cycle of a stack with a user's own task against the same stack of built-in tasks.

A script, not a test: one closed-loop run (Talos, RED, active_set, 1 kHz, the rigid
integrator) of a five-level stack that is none of the scenarios, in this process, and
prints its cycle times as JSON (wall clock, the thread's CPU time, which a loaded host
inflates less, and the medians of ``Command.timings``' phases and solver time). Variants
of the posture level:

- ``builtin``: ``PostureTask``;
- ``subclass``: a subclass of ``PostureTask`` that overrides ``compute`` and calls
  ``super()`` (the first extension a user writes);
- ``scratch``: the posture as a ``Task`` written from scratch on the public API
  (``compute`` returning ``TaskRows``).

It uses the public API only, so the same script times any version of dynstack (set
PYTHONPATH to its ``src``): run it alternately in fresh processes to compare them.

    python -m dynstack.bench.user_task --variant subclass --cycles 3000
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from dynstack import Contact, Controller, load_robot
from dynstack.sim import RigidContactIntegrator
from dynstack.tasks import ComTask, JointLimits, PostureTask, SE3Task, Task, TaskRows


class MyPosture(PostureTask):
    """A user's subclass: the built-in rows, through its own ``compute``."""

    def compute(self, robot, contacts, t):
        return super().compute(robot, contacts, t)


class ScratchPosture(Task):
    """The posture q̈_j = kp (q_ref − q_j) − kd v_j on every actuated joint, from scratch."""

    def __init__(self, robot, kp=1.0, kd=2.0):
        super().__init__(robot, "scratch_posture")
        self.kp, self.kd = kp, kd
        self.q_ref = robot.q_ref[7:].copy()
        self.E = np.zeros((robot.na, robot.nv))
        self.E[:, 6:] = np.eye(robot.na)

    def compute(self, robot, contacts, t):
        desired = self.kp * (self.q_ref - robot.q[7:]) - self.kd * robot.v[6:]
        return TaskRows(E_qdd=self.E, lower=desired, upper=desired)


def make_controller(robot, variant: str) -> Controller:
    controller = Controller(robot, formulation="red", solver="active_set")
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole, friction=True))
    frames = robot.frames
    controller.push_level("joint_limits", JointLimits(robot, dt=1e-3))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy(), kp=30.0))
    hands = []
    for side, dz in (("left_hand", 0.05), ("right_hand", -0.03)):
        target = robot.placement(frames[side])
        target.translation[2] += dz
        hands.append(SE3Task(robot, frames[side], reference=target, kp=50.0,
                             mask=(1, 1, 1, 0, 0, 0)))
    controller.push_level("hands", hands)
    chest = robot.placement(frames["chest"])
    controller.push_level("chest", SE3Task(robot, frames["chest"], reference=chest, kp=20.0,
                                           mask=(0, 0, 0, 1, 1, 1)))
    posture = {"builtin": lambda: PostureTask(robot, robot.q_ref, kp=1.0, kd=2.0),
               "subclass": lambda: MyPosture(robot, robot.q_ref, kp=1.0, kd=2.0),
               "scratch": lambda: ScratchPosture(robot, kp=1.0, kd=2.0)}[variant]()
    controller.push_level("posture", posture)
    return controller


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", choices=("builtin", "subclass", "scratch"),
                        default="builtin")
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=50)
    args = parser.parse_args()
    robot = load_robot("talos")
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    robot.update(q, v)
    controller = make_controller(robot, args.variant)
    simulator = RigidContactIntegrator(robot, dt=1e-3)
    times, cpu_times, statuses, phases = [], [], set(), {}
    for i in range(args.cycles + args.warmup):
        start, cpu_start = time.perf_counter(), time.thread_time()
        command = controller.step(q, v, i * 1e-3)
        elapsed, cpu = time.perf_counter() - start, time.thread_time() - cpu_start
        if i >= args.warmup:
            times.append(elapsed)
            cpu_times.append(cpu)
            for name, seconds in (*command.timings.phases.items(),
                                  ("solver", command.timings.solver)):
                phases.setdefault(name, []).append(seconds)
        statuses.add(command.status)
        q, v = simulator.step(q, v, command.qdd, controller.contacts.values())
    times_us = np.array(times) * 1e6
    print(json.dumps({"variant": args.variant, "median_us": float(np.median(times_us)),
                      "p90_us": float(np.percentile(times_us, 90)),
                      "cpu_median_us": float(np.median(cpu_times)) * 1e6,
                      "phases_median_us": {name: float(np.median(values)) * 1e6
                                           for name, values in phases.items()},
                      "statuses": sorted(statuses), "final_qdd_norm":
                      float(np.linalg.norm(command.qdd))}))


if __name__ == "__main__":
    main()
