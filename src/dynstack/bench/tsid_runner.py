"""TSID side of the benchmark: the waist stack (Exp. A) in TSID, one JSON in, one JSON out.

A standalone script, run with the TSID venv's Python (``.venv-tsid``, made by
:mod:`dynstack.bench.tsid_env`); it imports nothing of dynstack::

    .venv-tsid/bin/python tsid_runner.py INPUT.json > OUTPUT.json

The input (written by :mod:`dynstack.bench.tsid_compare`) holds the URDF, the initial
state, dt, the number of cycles, the two sole contacts (frames, support points, normal,
friction, force bounds), every task with its gains, mask, TSID weight and its reference
sampled per cycle (placement, velocity, acceleration, world axes), the joint bounds and
the time at which the hand tasks switch from "reach" (position) to "hold" (whole
placement held where the hand is; an empty ``hold`` keeps the reach tasks), and
optionally ``record_states: N`` (q, v and the contact forces every N cycles, to debug)
and ``replay: true`` (after the run, a fresh formulation steps the run's states back to
back, nothing between its cycles: ``replayed_cycle_us``, the controller alone, and
``replay_qdd_difference``, the largest difference of its q̈ from the run's).

TSID solves a 2-level weighted QP: the contacts (and joint bounds) are hard (priority 0);
the tasks are one weighted sum (priority 1), weights a decade apart in the order of the
dynstack hierarchy. The state is integrated as dynstack's RigidContactIntegrator does:
semi-implicit Euler on the manifold, then the A-metric projection of v onto the contact
constraints, by the same numba kernel (``dynstack/sim/_projection_kernels.py``, loaded
by path: it imports only numpy and numba; its cache goes to the venv's
``numba-cache``), so that the two loops do the same work between their cycles.

The per-cycle time is what TSID spends on a control cycle: setting the references,
``computeProblemData`` (Pinocchio's computeAllTerms and every task and contact) and
``solver.solve``, plus reading back q̈. Printed: a JSON object with the per-cycle times
(problem data, solver, cycle, in µs), the task errors (same definitions as dynstack's:
reference − current, world axes, masked), the solver statuses and the versions.
"""

import json
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
from tsid import tsid_pywrap as tsid

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the peers' shared helpers
from peer_common import Integrator, placement_error, se3  # noqa: E402


def se3_sample(placement, velocity, acceleration):
    sample = tsid.TrajectorySample(12, 6)
    sample.pos(tsid.SE3ToVector(placement))
    sample.vel(np.asarray(velocity, dtype=float))
    sample.acc(np.asarray(acceleration, dtype=float))
    return sample


def vector_sample(value, velocity, acceleration):
    n = len(value)
    sample = tsid.TrajectorySample(n, n)
    sample.pos(np.asarray(value, dtype=float))
    sample.vel(np.asarray(velocity, dtype=float))
    sample.acc(np.asarray(acceleration, dtype=float))
    return sample


def build_robot(spec):
    model = pin.buildModelFromUrdf(spec["urdf"], pin.JointModelFreeFlyer())
    robot = tsid.RobotWrapper(model, False)
    if robot.nq != len(spec["q0"]):
        raise SystemExit(f"model has nq={robot.nq}, input q0 has {len(spec['q0'])} entries")
    return model, robot


class WaistStack:
    """The waist stack in TSID: the formulation, its contacts, joint bounds and tasks,
    the solver, and one control cycle (:meth:`cycle`)."""

    def __init__(self, spec, model, robot, q, v):
        self.dt = float(spec["dt"])
        self.invdyn = invdyn = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
        invdyn.computeProblemData(0.0, q, v)
        data = invdyn.data()
        self.contacts = []
        for c in spec["contacts"]:
            contact = tsid.Contact6d(
                c["name"],
                robot,
                c["frame"],
                np.array(c["points"], float).T,
                np.array(c["normal"], float),
                c["mu"],
                c["f_min"],
                c["f_max"],
            )
            contact.setKp(c["kp"] * np.ones(6))
            contact.setKd(c["kd"] * np.ones(6))
            contact.setReference(robot.framePosition(data, model.getFrameId(c["frame"])))
            invdyn.addRigidContact(contact, spec["force_regularization_weight"], 1.0, 0)
            self.contacts.append(contact)
        self.bounds_kind = self._add_joint_bounds(spec.get("joint_bounds"), robot)
        self.actuation_kind = self._add_actuation_bounds(spec.get("effort_limit"), robot)
        self.tasks = []  # (spec, tsid task)
        for t in spec["tasks"]:
            if t["kind"] == "se3":
                task = tsid.TaskSE3Equality(t["name"], robot, t["frame"])
                task.useLocalFrame(bool(t.get("local_frame", False)))
                task.setKp(np.array(t["kp"], float))
                task.setKd(np.array(t["kd"], float))
                task.setMask(np.array(t["mask"], float))
            elif t["kind"] == "com":
                task = tsid.TaskComEquality(t["name"], robot)
                task.setKp(np.array(t["kp"], float))
                task.setKd(np.array(t["kd"], float))
                task.setMask(np.array(t["mask"], float))
            elif t["kind"] == "posture":
                task = tsid.TaskJointPosture(t["name"], robot)
                task.setKp(np.broadcast_to(np.asarray(t["kp"], float), robot.na).copy())
                task.setKd(np.broadcast_to(np.asarray(t["kd"], float), robot.na).copy())
                task.setReference(vector_sample(q[7:], np.zeros(robot.na), np.zeros(robot.na)))
            else:
                raise SystemExit(f"unknown task kind {t['kind']!r}")
            invdyn.addMotionTask(task, float(t["weight"]), 1, 0.0)
            self.tasks.append((t, task))
        self.solver = tsid.SolverHQuadProgFast("qp")
        self.solver.resize(invdyn.nVar, invdyn.nEq, invdyn.nIn)
        self.switched = set()  # the tasks whose mask is now the hold's (all 6 rows)

    def _add_joint_bounds(self, jb, robot):
        """The joint bounds at priority 0: TSID's kind of bounds task, "" without."""
        if not jb:
            return ""
        try:
            if jb.get("kind") == "TaskJointBounds":
                raise ValueError("velocity bounds asked")
            bounds = tsid.TaskJointPosVelAccBounds("joint_bounds", robot, self.dt, False)
            bounds.setPositionBounds(np.array(jb["q_min"]), np.array(jb["q_max"]))
            bounds.setVelocityBounds(np.array(jb["v_max"]))
            bounds.setAccelerationBounds(np.array(jb["a_max"]))
            bounds.setImposeBounds(True, True, True, False)
            kind = "TaskJointPosVelAccBounds"
        except Exception:  # noqa: BLE001 - the velocity-only bounds
            bounds = tsid.TaskJointBounds("joint_bounds", robot, self.dt)
            bounds.setVelocityBounds(-np.array(jb["v_max"]), np.array(jb["v_max"]))
            kind = "TaskJointBounds"
        self.invdyn.addMotionTask(bounds, 1.0, 0, 0.0)
        self.bounds = bounds  # TSID holds a C++ reference: the task must outlive it
        return kind

    def _add_actuation_bounds(self, effort, robot):
        """|τ| <= ``effort`` at priority 0 (TaskActuationBounds), as dynstack's first
        level; "" without (no effort given, or a TSID without that task)."""
        if not effort:
            return ""
        effort = np.array(effort, float)
        try:
            bounds = tsid.TaskActuationBounds("actuation_bounds", robot)
            bounds.setBounds(-effort, effort)
            self.invdyn.addActuationTask(bounds, 1.0, 0, 0.0)
        except Exception:  # noqa: BLE001 - an older TSID: the comparison says so
            return ""
        self.actuation_bounds = bounds  # TSID holds a C++ reference: the task must outlive it
        return "TaskActuationBounds"

    def cycle(self, i, t_now, q, v, held):
        """One control cycle at (q, v): the references of cycle i (``held``: the hold
        placements of the hand tasks once they hold), ``computeProblemData`` and the
        solve. Returns (solution, q̈, (problem data, solver, cycle) µs)."""
        start = time.perf_counter()
        for t, task in self.tasks:
            if t["kind"] == "se3":
                if t["name"] in held:
                    if t["name"] not in self.switched:
                        task.setMask(np.ones(6))
                        self.switched.add(t["name"])
                    task.setReference(se3_sample(held[t["name"]], np.zeros(6), np.zeros(6)))
                else:
                    r = t["references"][i]
                    task.setReference(se3_sample(se3(r), r["velocity"], r["acceleration"]))
            elif t["kind"] == "com":
                r = t["references"][i]
                task.setReference(vector_sample(r["value"], r["velocity"], r["acceleration"]))
        data_start = time.perf_counter()
        hqp_data = self.invdyn.computeProblemData(t_now, q, v)
        solver_start = time.perf_counter()
        solution = self.solver.solve(hqp_data)
        solver_end = time.perf_counter()
        qdd = self.invdyn.getAccelerations(solution)
        end = time.perf_counter()
        us = ((solver_start - data_start) * 1e6, (solver_end - solver_start) * 1e6,
              (end - start) * 1e6)
        return solution, qdd, us


def replayed_cycle_times(spec, model, robot, visited, held_from):
    """The controller alone: a fresh WaistStack steps the run's states ``visited`` (t, q,
    v, the run's q̈) back to back, nothing between its cycles, the hand tasks holding
    ``held_from``'s placements from the cycle they did in the run. Returns (the cycle
    times in µs, as dynstack's ``bench.paper.replayed_times``; the largest difference
    between a replayed q̈ and the run's, which shows that the replay did the same work)."""
    q0 = np.array(spec["q0"], float)
    stack = WaistStack(spec, model, robot, q0, np.array(spec["v0"], float))
    hold_time = spec.get("hold", {}).get("time")
    cycle_us, difference = [], 0.0
    for i, (t_now, q, v, qdd_run) in enumerate(visited):
        held = held_from if hold_time is not None and t_now >= hold_time else {}
        _, qdd, us = stack.cycle(i, t_now, q, v, held)
        cycle_us.append(us[2])
        difference = max(difference, float(np.max(np.abs(qdd - qdd_run))))
    return cycle_us, difference


def main(path):
    with open(path) as handle:
        spec = json.load(handle)
    model, robot = build_robot(spec)
    dt, cycles = float(spec["dt"]), int(spec["cycles"])
    q, v = np.array(spec["q0"], float), np.array(spec["v0"], float)
    stack = WaistStack(spec, model, robot, q, v)
    tasks, contacts, invdyn = stack.tasks, stack.contacts, stack.invdyn

    hold_time = spec.get("hold", {}).get("time")
    hold_names = spec.get("hold", {}).get("tasks", {})
    held = {}  # task name -> held placement
    frame_ids = {t["name"]: model.getFrameId(t["frame"]) for t, _ in tasks if t["kind"] == "se3"}
    integrator = Integrator(model, [c["frame"] for c in spec["contacts"]], dt)
    pin_data = model.createData()

    times = {"problem_data_us": [], "solver_us": [], "cycle_us": []}
    states = []  # (t, q) every "record_states" cycles, when asked
    visited = []  # (t, q, v) of every cycle, for the replay
    errors = {}
    worst = []  # per cycle, the largest error norm over the tasks tracked in that cycle
    statuses = {}
    for i in range(cycles):
        t_now = i * dt
        # task errors of the state at the start of the cycle (as dynstack logs them)
        pin.forwardKinematics(model, pin_data, q)
        pin.updateFramePlacements(model, pin_data)
        com = pin.centerOfMass(model, pin_data, q)
        if hold_time is not None and t_now >= hold_time and not held:
            for name in hold_names:
                held[name] = pin.SE3(pin_data.oMf[frame_ids[name]])
        cycle_errors = []
        for t, _ in tasks:
            if t["kind"] == "se3":
                if t["name"] in held:
                    label, ref = hold_names[t["name"]], held[t["name"]]
                else:
                    label, ref = t["name"], se3(t["references"][i])
                e = placement_error(ref, pin_data.oMf[frame_ids[t["name"]]])
                mask = np.array(t["mask"], bool) if t["name"] not in held else np.ones(6, bool)
                cycle_errors.append(float(np.linalg.norm(e[mask])))
                errors.setdefault(label, []).append(cycle_errors[-1])
            elif t["kind"] == "com":
                ref = np.array(t["references"][i]["value"], float)
                row = np.array(t["row"], float)
                cycle_errors.append(float(abs(row @ (ref - com))))
                errors.setdefault(t["name"], []).append(cycle_errors[-1])
        worst.append(max(cycle_errors, default=float("nan")))

        solution, qdd, us = stack.cycle(i, t_now, q, v, held)
        for key, value in zip(("problem_data_us", "solver_us", "cycle_us"), us):
            times[key].append(value)
        statuses[str(solution.status)] = statuses.get(str(solution.status), 0) + 1
        if solution.status != 0 or not np.all(np.isfinite(qdd)):
            break
        if spec.get("record_states") and i % int(spec["record_states"]) == 0:
            forces = [invdyn.getContactForce(c.name, solution).tolist() for c in contacts]
            states.append({"t": t_now, "q": q.tolist(), "v": v.tolist(), "forces": forces})
        if spec.get("replay"):
            visited.append((t_now, q, v, np.array(qdd)))
        q, v = integrator.step(q, v, qdd)

    replayed, difference = (replayed_cycle_times(spec, model, robot, visited, held)
                            if visited else (None, None))
    from importlib import metadata

    json.dump(
        {
            "cycles": len(times["cycle_us"]),
            "times": times,
            "replayed_cycle_us": replayed,
            "replay_qdd_difference": difference,
            "errors": errors,
            "max_task_error": worst,
            "states": states,
            "statuses": statuses,
            "joint_bounds": stack.bounds_kind,
            "actuation_bounds": stack.actuation_kind,
            "n_var": invdyn.nVar,
            "n_eq": invdyn.nEq,
            "n_in": invdyn.nIn,
            "versions": {p: metadata.version(p) for p in ("tsid", "pin", "numpy")},
            "python": sys.version.split()[0],
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main(sys.argv[1])
