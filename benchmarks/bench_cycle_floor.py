"""Where a RED control cycle stands against its compiled floor (issue 4; a script, not a test).

Talos, Experiment A (waist), RED with the active-set solver. The scenario runs as
``make bench`` runs it (integration and logging between the steps); at every
``--every``-th cycle after the hands' reach the state is kept. At each kept state every
part of ``Controller.step`` is then timed *alone*, repeated ``--repeats`` times (the
median of the repeats is that state's figure; the table gives the median over states):

* ``robot_update``: ``Robot.update`` (five Pinocchio algorithms and the input checks);
* ``frames``: the first read of the frames the stack and the contacts use (four
  Pinocchio calls per frame), timed as update + reads minus update;
* ``task_rows``, ``contact_set``: the tasks' rows and the stacked contacts, frames cached;
* ``levels``: ``build_levels``, and inside it ``red kernel``, the one compiled call
  (:func:`dynstack.formulations._red_kernels.reduced_levels`);
* ``solver``: ``Formulation.solve``, warm-started as in the loop;
* ``decode``: q̈, τ, f, the per-contact split and the wrenches, CoPs and ZMP;
* ``step``: the whole ``Controller.step`` at that state, repeated.

Printed beside them: the phases of that repeated step and of the loop
(``Command.timings``). The "floor" is
what the compiled code and Pinocchio cost alone (robot_update, frames, red kernel,
solver, decode kernel): the cycle time left if every line of Python around them cost
nothing and nothing was evicted between them.

BLAS and numba are pinned to one thread (set below, before numpy is imported).

    python benchmarks/bench_cycle_floor.py [--every 20] [--repeats 30]
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "NUMBA_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from dynstack.controller import _level_rows  # noqa: E402
from dynstack.formulations import ContactSet  # noqa: E402
from dynstack.formulations import _red_kernels  # noqa: E402
from dynstack.formulations.stacking import stack_task_rows  # noqa: E402
from dynstack.log import Log  # noqa: E402
from dynstack.scenarios import make  # noqa: E402

FIRST_CYCLE = 2600
"""First kept cycle: after the reach (2 s) and its hold, on the waist rectangle."""
GOAL_US = 160.0


def _median_time(function, repeats: int) -> float:
    """Median µs of ``repeats`` calls of ``function`` (one warm-up call first)."""
    function()
    samples = np.empty(repeats)
    clock = time.perf_counter
    for i in range(repeats):
        start = clock()
        function()
        samples[i] = clock() - start
    return float(np.median(samples)) * 1e6


def _run_and_keep_states(every: int, cycles: int):
    """Run the scenario as the bench does; the (t, q, v) of every ``every``-th kept cycle
    and the loop's own timings of the kept cycles."""
    scenario = make("waist", formulation="red", solver="active_set",
                    duration=(FIRST_CYCLE + cycles) * 1e-3)
    controller, log = scenario.controller, Log(scenario.meta())
    q, v = scenario.q0.copy(), scenario.v0.copy()
    states, loop = [], []
    for i in range(FIRST_CYCLE + cycles):
        t = i * scenario.dt
        scenario.on_cycle(t)
        command = controller.step(q, v, t)
        scenario.record(log, t, q, v, command)
        if i >= FIRST_CYCLE:
            loop.append({"step": command.timings.total, "solver": command.timings.solver,
                         **command.timings.phases})
            if (i - FIRST_CYCLE) % every == 0:
                states.append((t, q.copy(), v.copy()))
        q, v = scenario.integrator.step(q, v, command.qdd, controller.contacts.values())
    loop_medians = {key: float(np.median([row[key] for row in loop])) * 1e6 for key in loop[0]}
    return scenario, states, loop_medians


def _parts_at(controller, t, q, v, repeats: int) -> dict:
    """Every part of the step at (t, q, v), timed alone (module docstring)."""
    robot, formulation, stack = controller.robot, controller.formulation, controller.stack
    contacts = list(controller.contacts.values())
    frames = list(dict.fromkeys(
        [frame for level in stack for task in level.tasks for frame in task.frames]
        + [contact.frame for contact in contacts]))
    names = [level.name for level in stack]
    controller.step(q, v, t)  # the warm start of this state
    parts = {"robot_update": _median_time(lambda: robot.update(q, v), repeats)}

    def update_and_read_frames():
        robot.update(q, v)
        for frame in frames:
            robot.frame_motion(frame)

    parts["frames"] = _median_time(update_and_read_frames, repeats) - parts["robot_update"]
    rows = [_level_rows(level, robot, controller.contacts, t) for level in stack]
    parts["task_rows"] = _median_time(
        lambda: [_level_rows(level, robot, controller.contacts, t) for level in stack], repeats)
    contact_set = ContactSet(robot, contacts, None, previous=controller._contact_set)
    parts["contact_set"] = _median_time(
        lambda: ContactSet(robot, contacts, None, previous=contact_set), repeats)
    parts["levels"] = _median_time(
        lambda: formulation.build_levels(robot, contact_set, rows, names, False, False), repeats)
    _, E, lower, upper = stack_task_rows(rows, robot.nv)
    problem, levels = formulation.build_levels(robot, contact_set, rows, names, False, False)
    parts["red kernel"] = _median_time(lambda: _red_kernels.reduced_levels(
        robot.A, robot.parent_dof, robot.b, contact_set.J6, contact_set.rhs6, contact_set.J,
        contact_set.C, contact_set.c_lower, E, np.zeros((0, robot.na)),
        np.zeros((0, contact_set.n_forces)), lower, upper, formulation.rank_threshold,
        levels.ends), repeats)
    warm = controller._warm
    parts["solver"] = _median_time(lambda: formulation.solve(levels, controller.solver, warm),
                                   repeats)
    x = formulation.solve(levels, controller.solver, warm).x

    def decode():
        _, _, f = formulation.decode(problem, x)
        contact_set.split(f)
        contact_set.diagnostics(f)

    parts["decode"] = _median_time(decode, repeats)
    info, maps = problem.info, problem.maps
    parts["decode kernel"] = _median_time(lambda: _red_kernels.decode_command(
        maps.qdd.matrix, maps.qdd.offset, info["A"], info["b"], contact_set.J,
        maps.forces.matrix, maps.forces.offset, x, info["na"]), repeats)
    repeated = [controller.step(q, v, t).timings for _ in range(repeats)]
    parts["step"] = float(np.median([timings.total for timings in repeated])) * 1e6
    phases = {"solver": [timings.solver for timings in repeated]}
    for timings in repeated:
        for phase, seconds in timings.phases.items():
            phases.setdefault(phase, []).append(seconds)
    return parts, {phase: float(np.median(values)) * 1e6 for phase, values in phases.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=2000, help="kept cycles after the reach")
    parser.add_argument("--every", type=int, default=20, help="time the parts at every N-th")
    parser.add_argument("--repeats", type=int, default=30, help="calls per part and state")
    args = parser.parse_args()
    print("BLAS and numba pinned to one thread (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1)")
    scenario, states, loop = _run_and_keep_states(args.every, args.cycles)
    measured = [_parts_at(scenario.controller, t, q, v, args.repeats) for t, q, v in states]
    alone = {key: float(np.median([parts[key] for parts, _ in measured])) for key in measured[0][0]}
    repeated = {key: float(np.median([phases[key] for _, phases in measured]))
                for key in measured[0][1]}
    repeated["step"] = alone["step"]
    print(f"Talos waist, RED + active_set: {args.cycles} loop cycles from cycle {FIRST_CYCLE}, "
          f"parts timed alone at {len(states)} of their states ({args.repeats} calls each)\n")
    phase_of = {"robot_update": "robot_update", "task_rows": "task_rows",
                "contact_set": "contacts", "levels": "levels", "solver": "solver",
                "decode": "decode", "step": "step"}
    print("µs; the step's phases include the first read of the frames they use")
    print(f"{'part':<16}{'alone':>8}{'in the step repeated':>22}{'in the loop':>13}")
    for key in ("robot_update", "frames", "task_rows", "contact_set", "levels", "red kernel",
                "solver", "decode", "decode kernel", "step"):
        phase = phase_of.get(key)
        shown = (f"{repeated[phase]:>22.1f}{loop[phase]:>13.1f}" if phase else "")
        print(f"{key:<16}{alone[key]:>8.1f}{shown}")
    parts_sum = sum(alone[k] for k in ("robot_update", "frames", "task_rows", "contact_set",
                                       "levels", "solver", "decode"))
    floor = sum(alone[k] for k in ("robot_update", "frames", "red kernel", "solver",
                                   "decode kernel"))
    print(f"\nsum of the parts alone             {parts_sum:7.1f} µs")
    print(f"the step alone (repeated at a state) {alone['step']:7.1f} µs")
    print(f"the step in the loop (median)      {loop['step']:7.1f} µs")
    print(f"floor: Pinocchio + compiled calls  {floor:7.1f} µs "
          f"(solver call with its Python wrapper; goal {GOAL_US:.0f} µs in the loop)")
    print(f"step repeated / sum of its parts   {alone['step'] / parts_sum:7.2f}")
    print(f"step in the loop / step repeated   {loop['step'] / alone['step']:7.2f}")


if __name__ == "__main__":
    main()
