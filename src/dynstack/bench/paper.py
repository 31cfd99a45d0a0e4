"""The paper's cost comparison (Sec. IV): per scenario and formulation, the formulation
and solver time of every control cycle, from the run log's ``formulation_time`` and
``solver_time`` columns (the controller's own split: solver = the HQP or
pseudo-inverse call; formulation = the rest of the cycle, Pinocchio included).

PINV runs as the paper's (Sec. II-B, eq. 14): ``weighting="paper"``, W = S A⁻¹ N Sᵀ
(:data:`PINV_OPTIONS`), with its inequalities dropped (the scenarios' default for pinv)."""

from __future__ import annotations

import numpy as np

from dynstack.bench.common import WARMUP_CYCLES, stats
from dynstack.command import PHASES


PINV_OPTIONS = {"weighting": "paper"}
"""The formulation options of PINV in the paper comparison (eq. 14's weighting)."""


def formulation_options(formulation: str, options: dict) -> dict:
    """``options`` with :data:`PINV_OPTIONS` under them for pinv (an explicit option wins)."""
    return {**PINV_OPTIONS, **options} if formulation == "pinv" else dict(options)


def _hook_active_tasks(scenario) -> list:
    """Record, per cycle, the names of the tasks in the stack (attribute hook on
    ``scenario.record``, outside the timed part of the cycle)."""
    active: list = []
    record = scenario.record

    def recording(log, t, q, v, command):
        record(log, t, q, v, command)
        active.append({task.name for level in scenario.controller.stack for task in level.tasks})

    scenario.record = recording
    return active


def task_error_figures(log, active: list | None, keep: slice) -> tuple[dict, np.ndarray]:
    """Per task, stats of ||error|| over the cycles where the task was in the stack; and
    the per-cycle max over the active tasks (the ``max_task_error`` samples)."""
    names = log.names("error")
    n = len(log)
    per_task, worst = {}, np.full(n, np.nan)
    for name in names:
        norms = np.linalg.norm(np.atleast_2d(log[f"error/{name}"].reshape(n, -1)), axis=1)
        mask = np.ones(n, bool) if active is None else np.array([name in a for a in active])
        norms = np.where(mask, norms, np.nan)
        if np.isfinite(norms[keep]).any():
            per_task[name] = stats(norms[keep])
        worst = np.fmax(worst, norms)
    return per_task, worst[keep]


def row_from_log(log, active=None, warm: bool = True, warmup: int = WARMUP_CYCLES) -> dict:
    meta = log.meta
    keep = slice(min(warmup, max(len(log) - 1, 0)), None)
    formulation_us = log["formulation_time"][keep] * 1e6
    solver_us = log["solver_time"][keep] * 1e6
    statuses, counts = np.unique(log["status"][keep], return_counts=True)
    per_task, worst = task_error_figures(log, active, keep)
    solver = meta["solver"]
    return {
        "scenario": meta["scenario"],
        "robot": meta["robot"],
        "formulation": meta["formulation"],
        "solver": solver,
        "warm": bool(warm and solver == "active_set"),
        "cycles": int(formulation_us.size),
        "dt": meta["dt"],
        "formulation_us": stats(formulation_us),
        "solver_us": stats(solver_us),
        "cycle_us": stats(formulation_us + solver_us),
        "phases_us": {
            name: stats(log[f"time/{name}"][keep] * 1e6) for name in PHASES if name in log.names("time")
        },
        "iterations": stats(log["iterations"][keep]),
        "max_task_error": stats(worst),
        "task_errors": per_task,
        "statuses": {str(s): int(c) for s, c in zip(statuses, counts)},
    }


def run_case(
    scenario_name: str,
    formulation: str,
    solver: str,
    cycles: int,
    robot: str = "talos",
    dt: float = 1e-3,
    warmup: int = WARMUP_CYCLES,
    without_levels: tuple[str, ...] = (),
    **controller_options,
):
    """Run ``cycles`` (+ warm-up) cycles of a scenario, its levels ``without_levels``
    removed; return (row, log). ``controller_options`` go to the Controller (e.g.
    ``warm_start=False``); pinv gets :data:`PINV_OPTIONS` unless they say otherwise."""
    from dynstack.scenarios import make

    controller_options = formulation_options(formulation, controller_options)
    scenario = make(
        scenario_name,
        robot=robot,
        formulation=formulation,
        solver=solver if formulation != "pinv" else "active_set",
        dt=dt,
        **controller_options,
    )
    for name in without_levels:
        scenario.controller.remove_level(name)
    n = min(cycles + warmup, round(scenario.duration / dt))
    scenario.duration = n * dt
    active = _hook_active_tasks(scenario)
    log = scenario.run()
    row = row_from_log(log, active, warm=scenario.controller.warm_start, warmup=warmup)
    if formulation == "pinv":
        row["weighting"] = scenario.controller.formulation.weighting
    return row, log


def replayed_times(log, warmup: int = WARMUP_CYCLES, without_levels: tuple[str, ...] = (),
                   **controller_options) -> dict:
    """The controller alone: a fresh scenario's controller (its levels
    ``without_levels`` removed, as in the run) steps the logged states (t, q,
    v) of ``log`` back to back, with nothing between its cycles but the scenario's
    ``on_cycle`` (no integration, no logging), so that its code and data stay in the
    caches. Returns the stats (µs) of formulation, solver and cycle after ``warmup``
    cycles, to read next to the closed loop's: the difference is what the work between
    the loop's cycles costs the controller. The hold references that ``on_cycle`` takes
    from the robot are those of the previous replayed state, one cycle older than in the
    run: the commands may differ slightly, not the work."""
    from dynstack.scenarios import make

    meta = log.meta
    controller_options = formulation_options(meta["formulation"], controller_options)
    scenario = make(meta["scenario"], robot=meta["robot"], formulation=meta["formulation"],
                    solver=meta["solver"], dt=meta["dt"], **controller_options)
    controller = scenario.controller
    for name in without_levels:
        controller.remove_level(name)
    formulation_s, solver_s = [], []
    for t, q, v in zip(log["t"], log["q"], log["v"]):
        scenario.on_cycle(float(t))
        timings = controller.step(q, v, float(t)).timings
        formulation_s.append(timings.formulation)
        solver_s.append(timings.solver)
    keep = slice(min(warmup, max(len(formulation_s) - 1, 0)), None)
    formulation_us = np.array(formulation_s)[keep] * 1e6
    solver_us = np.array(solver_s)[keep] * 1e6
    return {"cycles": int(formulation_us.size), "formulation_us": stats(formulation_us),
            "solver_us": stats(solver_us), "cycle_us": stats(formulation_us + solver_us)}


def ratios(rows: list[dict]) -> list[dict]:
    """The paper's ratios per scenario and backend, from the median times."""
    out = []
    by = {(r["scenario"], r["formulation"], r["solver"]): r for r in rows if "error" not in r}
    scenarios = list(dict.fromkeys(r["scenario"] for r in rows))
    backends = list(dict.fromkeys(r["solver"] for r in rows if r["formulation"] != "pinv"))
    for scenario in scenarios:
        pinv = by.get((scenario, "pinv", "pinv"))
        for backend in backends:
            hqp, red = by.get((scenario, "hqp", backend)), by.get((scenario, "red", backend))
            entry = {"scenario": scenario, "solver": backend}

            def ratio(a, b, key="solver_us"):
                return a[key]["median"] / b[key]["median"] if a and b else float("nan")

            entry["hqp_solver_over_pinv_solver"] = ratio(hqp, pinv)
            entry["red_solver_over_hqp_solver"] = ratio(red, hqp)
            entry["red_formulation_over_red_solver"] = (
                red["formulation_us"]["median"] / red["solver_us"]["median"]
                if red
                else float("nan")
            )
            entry["pinv_formulation_over_pinv_solver"] = (
                pinv["formulation_us"]["median"] / pinv["solver_us"]["median"]
                if pinv
                else float("nan")
            )
            entry["hqp_formulation_over_hqp_solver"] = (
                hqp["formulation_us"]["median"] / hqp["solver_us"]["median"]
                if hqp
                else float("nan")
            )
            out.append(entry)
    return out
