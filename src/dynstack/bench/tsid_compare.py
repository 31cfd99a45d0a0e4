"""dynstack RED next to TSID on the waist stack (Exp. A): the input of the TSID runner,
its run in the TSID venv, and its rows.

The input is made from a built :class:`WaistScenario`, so both sides share the model
(same URDF, same position limits), q0, dt, the number of cycles, the support rectangles,
the gains and the references (every trajectory sampled here at every cycle). The
dynstack side never imports TSID: the runner (:mod:`dynstack.bench.tsid_runner`) is a
separate script run by the TSID venv's Python, and prints JSON.

The TSID stack: two Contact6d soles on the same 5 cm × 3 cm rectangles (hard, priority
0, with TSID's friction pyramid, mu as dynstack's contact), the joint bounds
(TaskJointPosVelAccBounds, priority 0), |τ| within the URDF efforts as dynstack's first
level (TaskActuationBounds, priority 0), then one weighted level: right hand (1e4),
left hand (1e3), COM (1e2, one row, the normal of the feet segment), waist (1e1),
damping as a posture task towards q0 with dynstack's per-joint gains (1e-1);
force regularisation 1e-5.
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path

import numpy as np

from dynstack.bench.common import WARMUP_CYCLES, json_from_child, stats

WEIGHTS = {
    "right_hand_reach": 1e4,
    "left_hand_reach": 1e3,
    "com": 1e2,
    "waist": 1e1,
    "damping": 1e-1,
}
FORCE_REGULARIZATION_WEIGHT = 1e-5
MAX_NORMAL_FORCE = 1e4  # N, TSID needs one; far above Talos' weight
ACCELERATION_BOUND = 1e3  # rad/s², TaskJointPosVelAccBounds needs one; never reached here
MAX_EFFORT = 1e6  # N·m, TaskActuationBounds' bound of a joint without a URDF effort
RUNNER = Path(__file__).with_name("tsid_runner.py")


def _se3_entry(placement, velocity, acceleration) -> dict:
    return {
        "translation": placement.translation.tolist(),
        "rotation": placement.rotation.tolist(),
        "velocity": np.asarray(velocity).tolist(),
        "acceleration": np.asarray(acceleration).tolist(),
    }


def make_input(cycles: int, dt: float = 1e-3) -> dict:
    """The TSID runner's input for ``cycles`` cycles of the waist scenario (talos)."""
    from dynstack.scenarios import make
    from dynstack.scenarios.waist import REACH_TIME

    scenario = make("waist", formulation="red", dt=dt)
    robot, controller = scenario.robot, scenario.controller
    times = [i * dt for i in range(cycles)]
    contacts = [
        {
            "name": c.name,
            "frame": c.frame,
            "points": np.asarray(c.points).tolist(),
            "normal": np.asarray(c.normal).tolist(),
            "mu": float(c.mu),
            "f_min": float(c.f_min),
            "f_max": MAX_NORMAL_FORCE,
            "kp": float(np.max(c.kp)),
            "kd": float(np.max(c.kd)),
        }
        for c in controller.contacts.values()
    ]
    tasks = []
    for side in ("right_hand", "left_hand"):
        task = scenario.reach_tasks[side]
        tasks.append(
            {
                "kind": "se3",
                "name": task.name,
                "frame": task.frame,
                "kp": task.kp.tolist(),
                "kd": task.kd.tolist(),
                "mask": task.mask.astype(float).tolist(),
                "weight": WEIGHTS[task.name],
                "references": [_se3_entry(*task.reference.sample(t)) for t in times],
            }
        )
    com = controller.stack["com"].tasks[0]
    row = np.asarray(com.rows, float).reshape(-1, 3)[0]
    axis = int(np.argmax(np.abs(row)))
    if not np.isclose(abs(row[axis]), 1.0):
        raise ValueError(
            f"the COM row {row} is not along a world axis: TSID's mask cannot express it"
        )
    com_refs = []
    for t in times:
        value, velocity, acceleration = com.reference.sample(t)
        com_refs.append(
            {
                "value": np.asarray(value).tolist(),
                "velocity": np.asarray(velocity).tolist(),
                "acceleration": np.asarray(acceleration).tolist(),
            }
        )
    kp_c = float(np.max(com.kp))
    kd_c = float(np.max(com.kd))
    tasks.append(
        {
            "kind": "com",
            "name": com.name,
            "kp": [kp_c] * 3,
            "kd": [kd_c] * 3,
            "mask": np.eye(3)[axis].tolist(),
            "row": row.tolist(),
            "weight": WEIGHTS["com"],
            "references": com_refs,
        }
    )
    waist = controller.stack["waist"].tasks[0]
    tasks.append(
        {
            "kind": "se3",
            "name": waist.name,
            "frame": waist.frame,
            "kp": waist.kp.tolist(),
            "kd": waist.kd.tolist(),
            "mask": waist.mask.astype(float).tolist(),
            "weight": WEIGHTS["waist"],
            "references": [_se3_entry(*waist.reference.sample(t)) for t in times],
        }
    )
    damping = controller.stack["damping"].tasks[0]
    tasks.append(
        {
            "kind": "posture",
            "name": damping.name,
            "kp": damping.kp.tolist(),  # one per actuated joint, towards q0 (= q_ref)
            "kd": damping.kd.tolist(),
            "weight": WEIGHTS["damping"],
        }
    )
    limits = controller.stack["joint_limits"].tasks[0]
    velocity = np.where(np.isfinite(robot.velocity_limit), robot.velocity_limit, 1e3)
    return {
        "urdf": str(robot.urdf_path),
        "dt": dt,
        "cycles": cycles,
        "q0": scenario.q0.tolist(),
        "v0": scenario.v0.tolist(),
        "contacts": contacts,
        "tasks": tasks,
        "joint_bounds": {
            "q_min": robot.lower_position_limit.tolist(),
            "q_max": robot.upper_position_limit.tolist(),
            "v_max": velocity.tolist(),
            "a_max": [ACCELERATION_BOUND] * robot.na,
            "dynstack_horizon_s": float(limits.horizon),
        },
        "effort_limit": np.where(np.isfinite(robot.effort_limit), robot.effort_limit,
                                 MAX_EFFORT).tolist(),
        "hold": {
            "time": REACH_TIME,
            "tasks": {"right_hand_reach": "right_hand", "left_hand_reach": "left_hand"},
        },
        "force_regularization_weight": FORCE_REGULARIZATION_WEIGHT,
    }


def run_peer(runner: Path, python: Path, spec: dict, what: str,
             timeout: float = 1800.0) -> dict:
    """Run a peer's ``runner`` on ``spec`` with its venv's ``python``; its JSON output."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "input.json"
        path.write_text(json.dumps(spec))
        return json_from_child([str(python), str(runner), str(path)], what, timeout,
                               keep_pythonpath=False)


def run_tsid(python: Path, spec: dict, timeout: float = 1800.0) -> dict:
    """Run the TSID runner on ``spec`` with the TSID venv's ``python``; its JSON output."""
    return run_peer(RUNNER, python, spec, "TSID runner", timeout)


def peer_row(output: dict, formulation: str, solver: str, status_label: str = "",
             warmup: int = WARMUP_CYCLES) -> dict:
    """The bench row of a peer's run (TSID's or PlaCo's runner output): its times after
    ``warmup``, task errors and statuses (a status k other than "0" is shown as
    ``status_label + k``)."""
    times = {k: np.asarray(v, float) for k, v in output["times"].items()}
    n = times["cycle_us"].size
    keep = slice(min(warmup, max(n - 1, 0)), None)
    worst = np.asarray(output["max_task_error"], float)
    # errors of the reach tasks start at cycle 0, those of the hold tasks at the switch
    per_task = {}
    for name, e in output["errors"].items():
        e = np.asarray(e, float)
        per_task[name] = stats(
            e[warmup:] if name.endswith("_reach") or name in ("com", "waist") else e
        )
    return {
        "scenario": "waist",
        "robot": "talos",
        "formulation": formulation,
        "solver": solver,
        "warm": False,
        "cycles": int(times["cycle_us"][keep].size),
        "dt": None,
        "cycles_run": int(n),
        "formulation_us": stats(times["problem_data_us"][keep]),
        "solver_us": stats(times["solver_us"][keep]),
        "cycle_us": stats(times["cycle_us"][keep]),
        "replayed_cycle_us": (None if output.get("replayed_cycle_us") is None
                              else stats(np.asarray(output["replayed_cycle_us"])[keep])),
        "iterations": stats([np.nan]),
        "max_task_error": stats(worst[keep]),
        "task_errors": per_task,
        "statuses": {
            ("OPTIMAL" if k == "0" else f"{status_label}{k}"): v
            for k, v in output["statuses"].items()
        },
        "ok": set(output["statuses"]) <= {"0"},
        "weights": WEIGHTS,
    }


def tsid_row(output: dict, warmup: int = WARMUP_CYCLES) -> dict:
    """The bench row of a TSID run (``"formulation": "tsid"``)."""
    row = peer_row(output, "tsid", "eiquadprog-fast (SolverHQuadProgFast)", "status ", warmup)
    row["tsid"] = {k: output.get(k) for k in ("joint_bounds", "actuation_bounds", "n_var",
                                              "n_eq", "n_in", "versions")}
    return row
