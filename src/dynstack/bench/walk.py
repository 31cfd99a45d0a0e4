"""The walk's control cycle against the waist's, and the walk with every backend.

``walk_section(cycles, pairs, log)``: RED/active_set runs of the waist and of the walk,
alternating, ``pairs`` times (the same machine, the same load, one after the other);
the ratio of their cycle medians, best pair and every pair; then one walk each with
hqp/active_set, red/daqp and hqp/daqp. ``cycles``: cycles per run (None: the whole
motion) after the warm-up.
"""

from __future__ import annotations

import time

from dynstack.bench.paper import run_case

#: the backends the walk also runs with, besides RED with active_set
WALK_VARIANTS = (("hqp", "active_set"), ("red", "daqp"), ("hqp", "daqp"))
#: the cost goal: the walk's RED cycle median over the waist's
WALK_COST_GOAL = 1.2


def _run(scenario: str, formulation: str, solver: str, cycles: int | None, log) -> dict:
    began = time.perf_counter()
    try:
        row, _ = run_case(scenario, formulation, solver, cycles if cycles is not None else 10**9)
    except Exception as error:  # noqa: BLE001 - one case failing must not stop the bench
        row = {"scenario": scenario, "robot": "talos", "formulation": formulation,
               "solver": solver, "error": f"{type(error).__name__}: {error}"}
    row["kind"] = "walk"
    log(f"  ran {scenario}/{formulation}/{solver} in {time.perf_counter() - began:.1f} s")
    return row


def walk_section(cycles: int | None, pairs: int, log=print) -> tuple[list, dict]:
    """(rows, ratio): the runs (module docstring) and {"walk_over_waist": best ratio of
    the RED cycle medians, "pairs": every pair's (walk, waist, ratio), "goal": the goal}."""
    rows, pairs_seen = [], []
    for _ in range(max(1, pairs)):
        waist = _run("waist", "red", "active_set", cycles, log)
        walk = _run("walk", "red", "active_set", cycles, log)
        rows += [waist, walk]
        if "error" not in waist and "error" not in walk:
            w, k = walk["cycle_us"]["median"], waist["cycle_us"]["median"]
            pairs_seen.append((w, k, w / k))
    for formulation, solver in WALK_VARIANTS:
        rows.append(_run("walk", formulation, solver, cycles, log))
    best = min((p[2] for p in pairs_seen), default=float("nan"))
    return rows, {"walk_over_waist": best, "pairs": pairs_seen, "goal": WALK_COST_GOAL}
