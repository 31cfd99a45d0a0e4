"""dynstack RED next to PlaCo on the waist stack (Exp. A): the PlaCo runner's input, its
run in the PlaCo venv, its rows, and the paired RED / PlaCo runs of the goals.

The input is the TSID runner's (:func:`dynstack.bench.tsid_compare.make_input`: the same
model, q0, dt, cycles, soles, gains, masks, weights and references sampled per cycle)
plus :data:`PLACO_SETTINGS`. The dynstack side never imports PlaCo: the runner
(:mod:`dynstack.bench.placo_runner`) is a separate script run by the PlaCo venv's
Python, and prints JSON.

The PlaCo stack: two planar contacts (hard frame tasks of zero gains on the soles,
unilateral, the ZMP in the same 5 cm × 3 cm rectangles, a friction pyramid of the same
mu on each 6D wrench), the joint position and velocity limits and |τ| within the URDF
efforts (hard, as dynstack's and TSID's), then one weighted
level with TSID's weights (:data:`dynstack.bench.tsid_compare.WEIGHTS`), the contact
wrenches' regularisation and the torque regularisation.
"""

from __future__ import annotations

import time
from pathlib import Path


from dynstack.bench.common import WARMUP_CYCLES
from dynstack.bench.tsid_compare import (FORCE_REGULARIZATION_WEIGHT, make_input,
                                         peer_row, run_peer)

PLACO_SETTINGS = {
    # PlaCo's default, 1e-3, trades the COM and waist tracking for smaller torques
    "torque_cost": 1e-5,
    "weight_forces": FORCE_REGULARIZATION_WEIGHT,  # TSID's force regularisation
    "weight_moments": FORCE_REGULARIZATION_WEIGHT,
    "qdd_safe": 1.0,  # rad/s², PlaCo's braking towards a position limit (its default)
}
RUNNER = Path(__file__).with_name("placo_runner.py")
PAIRED_RUNS = 3
"""Alternating RED / PlaCo runs behind the goals, as :data:`dynstack.bench.run.PAIRED_RUNS`."""


def make_placo_input(cycles: int, dt: float = 1e-3) -> dict:
    """The PlaCo runner's input for ``cycles`` cycles of the waist scenario (talos)."""
    spec = make_input(cycles, dt)
    spec["placo"] = dict(PLACO_SETTINGS)
    return spec


def run_placo(python: Path, spec: dict, timeout: float = 1800.0) -> dict:
    """Run the PlaCo runner on ``spec`` with the PlaCo venv's ``python``; its JSON output."""
    return run_peer(RUNNER, python, spec, "PlaCo runner", timeout)


def placo_row(output: dict, warmup: int = WARMUP_CYCLES) -> dict:
    """The bench row of a PlaCo run (``"formulation": "placo"``)."""
    row = peer_row(output, "placo", "DynamicsSolver (QP: qpmad)", "", warmup)
    row["variant"] = "same_stack"
    row["placo"] = {k: output[k] for k in ("settings", "n_var", "n_eq", "n_in", "versions")}
    return row


def placo_section(cycles: int, create_venv: bool, log) -> tuple[list, dict]:
    """Section 3's PlaCo rows: one run of the waist stack over ``cycles`` cycles (the
    waist scenario's RED run and the warm-up), then :func:`paired_runs` on the cycles
    PlaCo completes; ([], why) when the PlaCo venv cannot be made or every run failed."""
    from dynstack.bench import placo_env

    python, why = placo_env.VENV.ensure(create=create_venv, log=log)
    if python is None:
        log(f"  PlaCo: not run: {why}. The bench goes on without PlaCo rows.")
        return [], {"ran": False, "reason": why}
    start = time.perf_counter()
    try:
        output = run_placo(python, make_placo_input(cycles))
    except Exception as error:  # noqa: BLE001 - the bench goes on without PlaCo
        log(f"  PlaCo: the runner failed: {error}. No PlaCo row.")
        return [], {"ran": False, "reason": f"the runner failed: {error}"}
    row = placo_row(output)
    row["completed"] = output["cycles"] == cycles
    log(f"  ran PlaCo waist stack, {output['cycles']}/{cycles} cycles"
        + ("" if row["completed"] else
           f" (stopped at t = {output['cycles'] * 1e-3:.3f} s: the QP failed)")
        + f", in {time.perf_counter() - start:.1f} s")
    rows = [row]
    try:
        rows.append(paired_runs(python, row, log))
    except Exception as error:  # noqa: BLE001 - the goals then use the first run
        log(f"  paired RED/PlaCo runs failed: {error}. The goals use the first run.")
    return rows, {"ran": True, "venv": why, "python": str(python)}


def paired_runs(python, placo_run: dict, log) -> dict:
    """The row of :data:`PAIRED_RUNS` alternating fresh-process runs of RED (active_set)
    and PlaCo on the cycles PlaCo's run completes, as
    :func:`dynstack.bench.run.paired_section` for TSID: each run's cycle median and p90 in
    the closed loop ("runs", "best") and of its controller alone on the run's states
    ("alone", "best_alone")."""
    from dynstack.bench.fresh_run import run_in_fresh_process

    cycles = placo_run["cycles"]
    spec = make_placo_input(placo_run["cycles_run"])
    spec["replay"] = True
    runs = {"red": [], "placo": []}
    alone = {"red": [], "placo": []}
    for _ in range(PAIRED_RUNS):
        red = run_in_fresh_process("waist", "red", "active_set", cycles, replay=True)
        placo = placo_row(run_placo(python, spec))
        runs["red"].append(red["cycle_us"])
        alone["red"].append(red["replayed_cycle_us"])
        runs["placo"].append(placo["cycle_us"])
        alone["placo"].append(placo["replayed_cycle_us"])

    def best_of(per_side):
        return {who: {key: min(run[key] for run in per_side[who]) for key in ("median", "p90")}
                for who in per_side}

    for label, per_side in (("in the loop", runs), ("controllers alone", alone)):
        log(f"  paired runs on the first {cycles} cycles, {label}, RED / PlaCo cycle medians "
            "(µs): " + ", ".join(f"{r['median']:.0f} / {p['median']:.0f}"
                                  for r, p in zip(per_side["red"], per_side["placo"])))
    return {"kind": "paired_placo", "cycles": cycles, "runs": runs, "best": best_of(runs),
            "alone": alone, "best_alone": best_of(alone)}


def placo_goals(rows, load_warning) -> list[tuple]:
    """The goal lines of RED against PlaCo, as (name, value, target, detail): the paired
    runs' best medians, else the first runs'."""
    paired = next((r for r in rows if r.get("kind") == "paired_placo"), None)
    if paired:
        best, alone, n = paired["best"], paired["best_alone"], paired["cycles"]
        return [
            ("RED cycle median / PlaCo cycle median (waist stack)",
             best["red"]["median"] / best["placo"]["median"], 0.6,
             (f"{best['red']['median']:.0f} µs vs {best['placo']['median']:.0f} µs: the best "
              f"of {PAIRED_RUNS} alternating runs each (fresh processes), on the {n} cycles "
              f"PlaCo completes{load_warning(paired['runs']['placo'], 'PlaCo')}")),
            ("RED cycle median / PlaCo cycle median, the controllers alone (waist stack)",
             alone["red"]["median"] / alone["placo"]["median"], 0.6,
             (f"{alone['red']['median']:.0f} µs vs {alone['placo']['median']:.0f} µs: each "
              "controller stepped through the states of its own run back to back; the best of "
              f"the {PAIRED_RUNS} paired runs")),
        ]
    placo = next((r for r in rows if r.get("kind") == "placo" and "error" not in r), None)
    red = next((r for r in rows if r.get("kind") == "paper" and "error" not in r
                and (r["scenario"], r["formulation"], r["solver"]) == ("waist", "red",
                                                                       "active_set")), None)
    if placo and red:
        return [("RED cycle median / PlaCo cycle median (waist stack)",
                 red["cycle_us"]["median"] / placo["cycle_us"]["median"], 0.6,
                 f"{red['cycle_us']['median']:.0f} µs vs {placo['cycle_us']['median']:.0f} µs")]
    return []
