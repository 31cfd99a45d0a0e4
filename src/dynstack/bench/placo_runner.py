"""PlaCo side of the benchmark: the waist stack (Exp. A) in PlaCo, one JSON in, one JSON out.

A standalone script, run with the PlaCo venv's Python (``.venv-placo``, made by
:mod:`dynstack.bench.placo_env`); it imports nothing of dynstack::

    .venv-placo/bin/python placo_runner.py INPUT.json > OUTPUT.json

The input is the TSID runner's (:func:`dynstack.bench.tsid_compare.make_input`), with an
optional ``placo`` entry (:data:`dynstack.bench.placo_compare.PLACO_SETTINGS`: the torque
cost, the contacts' force and moment weights, the joint limits' safe acceleration): the
same URDF, q0, dt, number of cycles, soles, tasks with their gains, masks, weights and
references sampled per cycle, joint bounds and hold switch; ``replay: true`` as in the
TSID runner (``replayed_cycle_us``, ``replay_qdd_difference``).

PlaCo's ``DynamicsSolver`` solves one QP of two levels, as TSID: hard equalities (the
soles, by a frame task of zero gains each, and the floating base's torque) and hard
inequalities (the soles' unilaterality, ZMP rectangle and friction pyramid on their
6D wrench, the joint position and velocity limits, |τ| within the input's
``effort_limit``), then one weighted sum of the soft
tasks (the same weights as TSID's), the contacts' force and moment regularisation and
PlaCo's torque regularisation ``torque_cost`` (its default, 1e-3, trades the COM and
waist tracking for smaller torques).
Every gain is set explicitly (PlaCo's default kp is 1000). The state is integrated as
the TSID runner does: dynstack's RigidContactIntegrator's equations, its projection by
the same numba kernel (``dynstack/sim/_projection_kernels.py``, loaded by path), from
``solve(False)``'s q̈.

The per-cycle time is what PlaCo spends on a control cycle: setting the references,
setting the state and ``update_kinematics`` (Pinocchio), ``solver.solve`` (every task's
update, the QP's assembly, its solve), plus reading back q̈. Printed: a JSON object with
the per-cycle times (kinematics, solver, cycle, in µs), the task errors (the TSID
runner's definitions: reference − current, world axes, masked), the statuses and the
versions.
"""

import json
import re
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import placo

sys.path.insert(0, str(Path(__file__).resolve().parent))  # the peers' shared helpers
from peer_common import Integrator, placement_error, se3  # noqa: E402

AXES = "xyz"


def placo_robot(urdf):
    """PlaCo's RobotWrapper of ``urdf`` (free-flyer base), its geometry stripped: the
    dynamics need the kinematic tree and the inertias only, and PlaCo would otherwise
    resolve every mesh of the URDF."""
    text = re.sub(r"<(visual|collision)\b.*?</\1>", "", Path(urdf).read_text(), flags=re.DOTALL)
    return placo.RobotWrapper("", placo.Flags.ignore_collisions, text)


def axes(mask):
    """PlaCo's axis string ("xz") of the 0/1 ``mask`` of three rows."""
    return "".join(a for a, keep in zip(AXES, mask) if keep)


def set_gains(task, kp, kd):
    task.kp, task.kd = float(kp), float(kd)  # kd ≥ 0: PlaCo's 2 √kp default is off


class WaistStack:
    """The waist stack in PlaCo: the solver, its contacts, limits and tasks, and one
    control cycle (:meth:`cycle`)."""

    def __init__(self, spec, q, v):
        settings = spec.get("placo", {})
        self.robot = robot = placo_robot(spec["urdf"])
        if robot.model.nq != len(q):
            raise SystemExit(f"model has nq={robot.model.nq}, input q0 has {len(q)} entries")
        self.set_state(q, v)
        self.solver = solver = placo.DynamicsSolver(robot)
        solver.dt = float(spec["dt"])
        solver.torque_cost = float(settings.get("torque_cost", 0.0))
        self.contacts = [self._add_contact(c, settings) for c in spec["contacts"]]
        self._set_joint_bounds(spec.get("joint_bounds"), settings)
        self._set_torque_limits(spec.get("effort_limit"))
        # (spec, its PlaCo tasks: {"position", "orientation", "com" or "joints_0", ...: task})
        self.tasks = []
        for t in spec["tasks"]:
            self.tasks.append((t, self._add_task(t, q)))
        self.switched = set()

    def set_state(self, q, v):
        self.robot.state.q = q
        self.robot.state.qd = v
        self.robot.update_kinematics()

    def _add_contact(self, c, settings):
        """A sole: a hard frame task of zero gains (the sole's acceleration is zero, as
        TSID's Contact6d with its kp = kd = 0) and a planar contact on the rectangle
        spanned by the support points, centred on the frame."""
        points = np.array(c["points"], float)
        if not np.allclose(points.mean(axis=0), 0.0) or not np.allclose(c["normal"], [0, 0, 1]):
            raise SystemExit(f"contact {c['name']}: PlaCo's planar contact is a rectangle "
                             "centred on its frame, normal along its z")
        placement = self.robot.get_T_world_frame(c["frame"])
        task = self.solver.add_frame_task(c["frame"], placement)
        task.configure(c["name"], "hard", 1.0, 1.0)
        set_gains(task.position(), c["kp"], c["kd"])
        set_gains(task.orientation(), c["kp"], c["kd"])
        contact = self.solver.add_planar_contact(task)
        contact.length = float(np.ptp(points[:, 0]))
        contact.width = float(np.ptp(points[:, 1]))
        contact.mu = float(c["mu"])
        contact.weight_forces = float(settings.get("weight_forces", 0.0))
        contact.weight_moments = float(settings.get("weight_moments", 0.0))
        return contact

    def _set_joint_bounds(self, jb, settings):
        """The joint position and velocity limits of the input (hard inequalities; PlaCo
        brakes towards a position limit at ``qdd_safe``)."""
        if not jb:
            return
        names = list(self.robot.model.names)[2:]
        for name, low, high, v_max in zip(names, jb["q_min"], jb["q_max"], jb["v_max"]):
            self.robot.set_joint_limits(name, low, high)
            self.robot.set_velocity_limit(name, v_max)
            self.solver.set_qdd_safe(name, float(settings.get("qdd_safe", 1.0)))
        self.solver.enable_joint_limits(True)
        self.solver.enable_velocity_limits(True)

    def _set_torque_limits(self, effort):
        """|τ| <= ``effort`` (hard inequalities), as dynstack's first level and TSID's
        TaskActuationBounds; nothing without an ``effort``."""
        if not effort:
            return
        names = list(self.robot.model.names)[2:]
        if len(names) != len(effort):
            raise SystemExit(f"effort_limit has {len(effort)} entries for {len(names)} joints")
        for name, limit in zip(names, effort):
            self.robot.set_torque_limit(name, float(limit))
        self.solver.enable_torque_limits(True)

    def _add_task(self, t, q):
        solver, weight = self.solver, float(t["weight"])
        if t["kind"] == "se3":
            r = se3(t["references"][0])
            mask = np.array(t["mask"], bool)
            parts = {}
            if mask[:3].any():
                parts["position"] = solver.add_position_task(t["frame"], r.translation)
                parts["position"].configure(f"{t['name']}_position", "soft", weight)
                parts["position"].mask.set_axises(axes(mask[:3]), "task")
                set_gains(parts["position"], t["kp"][0], t["kd"][0])
            if mask[3:].any():
                parts["orientation"] = self._add_orientation(t, r.rotation, axes(mask[3:]))
            return parts
        if t["kind"] == "com":
            task = solver.add_com_task(np.array(t["references"][0]["value"], float))
            task.configure(t["name"], "soft", weight)
            task.mask.set_axises(axes(t["mask"]), "task")
            set_gains(task, t["kp"][0], t["kd"][0])
            return {"com": task}
        if t["kind"] == "posture":  # one joints task per distinct (kp, kd): PlaCo's are scalars
            names = list(self.robot.model.names)[2:]
            kp = np.broadcast_to(np.asarray(t["kp"], float), len(names)).tolist()
            kd = np.broadcast_to(np.asarray(t["kd"], float), len(names)).tolist()
            targets_by_gains = {}  # (kp, kd) -> {joint: its target}
            for name, value, gains in zip(names, q[7:], zip(kp, kd)):
                targets_by_gains.setdefault(gains, {})[name] = float(value)
            parts = {}
            for k, (gains, targets) in enumerate(sorted(targets_by_gains.items())):
                task = solver.add_joints_task()
                task.set_joints(targets)
                task.configure(f"{t['name']}_{k}", "soft", weight)
                set_gains(task, *gains)
                parts[f"joints_{k}"] = task
            return parts
        raise SystemExit(f"unknown task kind {t['kind']!r}")

    def _add_orientation(self, t, rotation, kept):
        task = self.solver.add_orientation_task(t["frame"], rotation)
        task.configure(f"{t['name']}_orientation", "soft", float(t["weight"]))
        task.mask.set_axises(kept, "task")
        set_gains(task, t["kp"][3], t["kd"][3])
        return task

    def _hold(self, t, parts, placement):
        """The hand task of ``t`` from its reach (position) to its hold (whole placement)."""
        if "orientation" not in parts:
            parts["orientation"] = self._add_orientation(t, placement.rotation, AXES)
        for part in ("position", "orientation"):
            parts[part].mask.set_axises(AXES, "task")
        self.switched.add(t["name"])

    def cycle(self, i, q, v, held):
        """One control cycle at (q, v): the references of cycle i (``held``: the hold
        placements of the hand tasks once they hold), the state and its kinematics, and
        the solve. Returns (result, q̈, (kinematics, solver, cycle) µs)."""
        start = time.perf_counter()
        for t, parts in self.tasks:
            if t["kind"] == "se3":
                if t["name"] in held:
                    if t["name"] not in self.switched:
                        self._hold(t, parts, held[t["name"]])
                    placement, velocity, acceleration = held[t["name"]], np.zeros(6), np.zeros(6)
                else:
                    r = t["references"][i]
                    placement, velocity, acceleration = se3(r), r["velocity"], r["acceleration"]
                if "position" in parts:
                    task = parts["position"]
                    task.target_world = placement.translation
                    task.dtarget_world = np.asarray(velocity[:3], float)
                    task.ddtarget_world = np.asarray(acceleration[:3], float)
                if "orientation" in parts:
                    task = parts["orientation"]
                    task.R_world_frame = placement.rotation
                    task.omega_world = np.asarray(velocity[3:], float)
                    task.domega_world = np.asarray(acceleration[3:], float)
            elif t["kind"] == "com":
                r, task = t["references"][i], parts["com"]
                task.target_world = np.asarray(r["value"], float)
                task.dtarget_world = np.asarray(r["velocity"], float)
                task.ddtarget_world = np.asarray(r["acceleration"], float)
        kinematics_start = time.perf_counter()
        self.set_state(q, v)
        solver_start = time.perf_counter()
        result = self.solver.solve(False)
        solver_end = time.perf_counter()
        qdd = np.array(result.qdd)
        end = time.perf_counter()
        us = ((solver_start - kinematics_start) * 1e6, (solver_end - solver_start) * 1e6,
              (end - start) * 1e6)
        return result, qdd, us


def replayed_cycle_times(spec, visited, held_from):
    """The controller alone: a fresh WaistStack steps the run's states ``visited`` (t, q,
    v, the run's q̈) back to back, as the TSID runner's replay. Returns (the cycle times
    in µs; the largest difference between a replayed q̈ and the run's)."""
    stack = WaistStack(spec, np.array(spec["q0"], float), np.array(spec["v0"], float))
    hold_time = spec.get("hold", {}).get("time")
    cycle_us, difference = [], 0.0
    for i, (t_now, q, v, qdd_run) in enumerate(visited):
        held = held_from if hold_time is not None and t_now >= hold_time else {}
        _, qdd, us = stack.cycle(i, q, v, held)
        cycle_us.append(us[2])
        difference = max(difference, float(np.max(np.abs(qdd - qdd_run))))
    return cycle_us, difference


def task_errors(tasks, references, held, hold_names, i, data, frame_ids, com):
    """Each tracked task's error at the start of cycle i, as {label: norm}."""
    out = {}
    for t in tasks:
        if t["kind"] == "se3":
            if t["name"] in held:
                label, ref, mask = hold_names[t["name"]], held[t["name"]], np.ones(6, bool)
            else:
                label, ref = t["name"], se3(references[t["name"]][i])
                mask = np.array(t["mask"], bool)
            e = placement_error(ref, data.oMf[frame_ids[t["name"]]])
            out[label] = float(np.linalg.norm(e[mask]))
        elif t["kind"] == "com":
            ref = np.array(references[t["name"]][i]["value"], float)
            out[t["name"]] = float(abs(np.array(t["row"], float) @ (ref - com)))
    return out


def main(path):
    with open(path) as handle:
        spec = json.load(handle)
    model = pin.buildModelFromUrdf(spec["urdf"], pin.JointModelFreeFlyer())
    dt, cycles = float(spec["dt"]), int(spec["cycles"])
    q, v = np.array(spec["q0"], float), np.array(spec["v0"], float)
    stack = WaistStack(spec, q, v)
    specs = [t for t, _ in stack.tasks]
    references = {t["name"]: t.get("references") for t in specs}

    hold_time = spec.get("hold", {}).get("time")
    hold_names = spec.get("hold", {}).get("tasks", {})
    held = {}  # task name -> held placement
    frame_ids = {t["name"]: model.getFrameId(t["frame"]) for t in specs if t["kind"] == "se3"}
    integrator = Integrator(model, [c["frame"] for c in spec["contacts"]], dt)
    data = model.createData()

    times = {"problem_data_us": [], "solver_us": [], "cycle_us": []}
    visited = []  # (t, q, v, q̈) of every cycle, for the replay
    errors, worst, statuses = {}, [], {}
    for i in range(cycles):
        t_now = i * dt
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q)
        if hold_time is not None and t_now >= hold_time and not held:
            for name in hold_names:
                held[name] = pin.SE3(data.oMf[frame_ids[name]])
        cycle_errors = task_errors(specs, references, held, hold_names, i, data, frame_ids, com)
        for label, value in cycle_errors.items():
            errors.setdefault(label, []).append(value)
        worst.append(max(cycle_errors.values(), default=float("nan")))

        result, qdd, us = stack.cycle(i, q, v, held)
        for key, value in zip(("problem_data_us", "solver_us", "cycle_us"), us):
            times[key].append(value)
        status = "0" if result.success else "failed"
        statuses[status] = statuses.get(status, 0) + 1
        if not result.success or not np.all(np.isfinite(qdd)):
            break
        if spec.get("replay"):
            visited.append((t_now, q, v, qdd))
        q, v = integrator.step(q, v, qdd)

    replayed, difference = (replayed_cycle_times(spec, visited, held)
                            if visited else (None, None))
    from importlib import metadata

    problem = stack.solver.problem
    json.dump(
        {
            "cycles": len(times["cycle_us"]),
            "times": times,
            "replayed_cycle_us": replayed,
            "replay_qdd_difference": difference,
            "errors": errors,
            "max_task_error": worst,
            "statuses": statuses,
            "settings": {"torque_cost": stack.solver.torque_cost,
                         "weight_forces": stack.contacts[0].weight_forces,
                         "weight_moments": stack.contacts[0].weight_moments},
            "n_var": int(problem.n_variables),
            "n_eq": int(problem.n_equalities),
            "n_in": int(problem.n_inequalities),
            "versions": {p: metadata.version(p) for p in ("placo", "pin", "numpy")},
            "python": sys.version.split()[0],
        },
        sys.stdout,
    )


if __name__ == "__main__":
    main(sys.argv[1])
