"""HQP backends on the real problems of a scenario: capture, replay, compare.

:func:`capture` runs a scenario and keeps a copy of the ``hqp.Level`` list of every
cycle (an attribute hook on the controller's ``formulation.solve``, which receives the
stacked levels; the per-level copies are made
outside the replays' timings). :func:`replay` solves the captured sequence again with
one backend: ``active_set`` cold (``warm_start=None``), ``active_set`` warm (the previous
cycle's ``active_set``), ``daqp`` (no warm start), ``cascade`` (reference);
:func:`replay_in_rounds` does it for several, in rounds (what :func:`benchmark`
times). Each backend call is timed: ``dynstack.hqp.solve_problem`` on the validated
stacked levels, what the Controller times as its solver (the input checks are part of
its formulation time, in ``build_levels``), so that the ratios compare the backends and
not their shared validation. :func:`agreement` compares the per-level violation norms of
two replays.
"""

from __future__ import annotations

import time

import numpy as np

from dynstack.bench.common import stats
from dynstack.hqp import Level, solve_problem, validate_levels

VARIANTS = (("active_set", False), ("active_set", True), ("daqp", False))


def capture(
    scenario_name: str,
    formulation: str,
    cycles: int,
    skip: int = 0,
    solver: str = "daqp",
    robot: str = "talos",
    dt: float = 1e-3,
) -> list[list[Level]]:
    """The level lists of cycles ``skip`` .. ``skip + cycles`` of the scenario's run
    (driven by ``solver``)."""
    return capture_windows(scenario_name, formulation, [(skip, cycles)], solver, robot, dt)[0]


def capture_windows(scenario_name: str, formulation: str, windows, solver: str = "daqp",
                    robot: str = "talos", dt: float = 1e-3) -> list[list[list[Level]]]:
    """The level lists of the cycles of each window (skip, cycles), in one run of the
    scenario (driven by ``solver``): one list of consecutive cycles per window."""
    from dynstack.scenarios import make

    scenario = make(scenario_name, robot=robot, formulation=formulation, solver=solver, dt=dt)
    n = min(max(skip + cycles for skip, cycles in windows), round(scenario.duration / dt))
    scenario.duration = n * dt
    formulation_object = scenario.controller.formulation
    original = formulation_object.solve
    captured: list[list[list[Level]]] = [[] for _ in windows]
    counter = [0]

    def capturing(levels, solver, warm_start=None):
        inside = [w for w, (skip, cycles) in enumerate(windows)
                  if skip <= counter[0] < skip + cycles]
        if inside:
            bounds = levels.ends.tolist()
            copy = [
                Level(levels.A[a:b].copy(), levels.lower[a:b].copy(), levels.upper[a:b].copy(),
                      name)
                for name, a, b in zip(levels.names, bounds, bounds[1:])
            ]
            for w in inside:
                captured[w].append(copy)
        counter[0] += 1
        return original(levels, solver, warm_start)

    formulation_object.solve = capturing
    scenario.run()
    return captured


def replay(problems: list[list[Level]], solver: str, warm: bool, starts=(0,)) -> dict:
    """Solve every captured problem in order; times (µs) of the backend call (validation
    outside them, module docstring), iterations, statuses and the per-level violation
    norms of every solution. ``starts``: the indices where a window of consecutive cycles
    begins (a warm start does not cross them)."""
    return replay_in_rounds(problems, [(solver, warm)], starts, rounds=1)[solver, warm]


def replay_in_rounds(problems: list[list[Level]], variants, starts=(0,),
                     rounds: int = 3) -> dict:
    """:func:`replay` of several (solver, warm) variants in ``rounds`` rounds, each round
    one pass of every variant over all the problems (so each variant runs with its own
    code and data warm, as in a control loop that uses only it); a problem's time is its
    fastest round. A burst of load from another process then no longer decides a
    variant's median, so that the ratios of one run hold. Returns
    {(solver, warm): replay result} (iterations, statuses, violations of the first
    round)."""
    results = {}
    for round_ in range(rounds):
        for variant in variants:
            solver, warm = variant
            times, iterations, statuses, violations = [], [], {}, []
            previous = None
            for index, levels in enumerate(problems):
                if index in starts:
                    previous = None
                stacked = validate_levels(levels)
                start = time.perf_counter()
                solution = solve_problem(stacked, solver=solver,
                                         warm_start=previous if warm else None)
                times.append((time.perf_counter() - start) * 1e6)
                previous = solution.active_set
                if round_ == 0:
                    iterations.append(solution.iterations)
                    status = getattr(solution.status, "name", str(solution.status))
                    statuses[status] = statuses.get(status, 0) + 1
                    violations.append([float(np.linalg.norm(w)) for w in solution.violations])
            if round_ == 0:
                results[variant] = {"solver_us": np.array(times),
                                    "iterations": np.array(iterations, float),
                                    "statuses": statuses, "violations": violations}
            else:
                np.minimum(results[variant]["solver_us"], times,
                           out=results[variant]["solver_us"])
    return results


FEASIBLE = 1e-6
"""A level whose violation norm is below this is taken as met."""


def agreement(a: dict, b: dict, problems=None) -> dict:
    """Largest difference of per-level violation norms between two replays, absolute
    and relative to 1 + the norm, over all problems and levels.

    With ``problems``, only the levels where the two answers must agree whatever the
    row scaling are compared (DAQP minimises a row-normalised violation): levels met by
    both replays, or whose rows have equal norms. ``compared`` counts the levels kept.
    """
    worst_abs = worst_rel = 0.0
    compared = total = 0
    for index, (va, vb) in enumerate(zip(a["violations"], b["violations"])):
        for k, (x, y) in enumerate(zip(va, vb)):
            total += 1
            if (
                problems is not None
                and max(x, y) > FEASIBLE
                and not equal_norm_rows([problems[index][k]])
            ):
                continue
            compared += 1
            worst_abs = max(worst_abs, abs(x - y))
            worst_rel = max(worst_rel, abs(x - y) / (1.0 + max(x, y)))
    return {
        "max_abs": worst_abs,
        "max_rel": worst_rel,
        "levels_compared": compared,
        "levels": total,
    }


def where_cold_iterates(cold: dict, warm: dict) -> dict:
    """Cold and warm medians on the problems where the cold start changes its active set
    (elsewhere both do the same work: the warm start has nothing to save)."""
    mask = cold["iterations"] > 0
    if not mask.any():
        return {"problems": 0}
    return {
        "problems": int(mask.sum()),
        "cold_us": float(np.median(cold["solver_us"][mask])),
        "warm_us": float(np.median(warm["solver_us"][mask])),
        "cold_iterations": float(np.median(cold["iterations"][mask])),
        "warm_iterations": float(np.median(warm["iterations"][mask])),
    }


def equal_norm_rows(levels: list[Level]) -> bool:
    """True when every level's rows have equal norms (DAQP's row normalisation then does
    not change the answer of an infeasible level)."""
    for level in levels:
        norms = np.linalg.norm(level.A, axis=1)
        if norms.size and np.ptp(norms) > 1e-9 * max(1.0, norms.max()):
            return False
    return True


def benchmark(
    scenario_name: str,
    windows,
    formulations=("red", "hqp"),
    variants=VARIANTS,
    reference: str = "cascade",
    log=print,
    keep: dict | None = None,
) -> list[dict]:
    """Rows (the bench JSON schema, ``formulation_us`` zero) of every backend variant on
    the problems of the ``windows`` (skip, cycles) of one run, with the agreement to the
    ``reference`` replay; ``keep`` (if given) gets {"scenario/formulation": (problems, the
    indices where a window starts)}."""
    rows = []
    for formulation in formulations:
        captured = [window for window in capture_windows(scenario_name, formulation, windows)
                    if window]
        problems = [levels for window in captured for levels in window]
        if not problems:
            continue
        starts = set(np.cumsum([0] + [len(window) for window in captured[:-1]]).tolist())
        if keep is not None:
            keep[f"{scenario_name}/{formulation}"] = (problems, starts)
        results = replay_in_rounds(problems, variants, starts)
        ref = replay(problems, reference, False, starts) if reference else None
        shape = problems[0]
        for (solver, warm), result in results.items():
            solver_us = result["solver_us"]
            row = {
                "scenario": scenario_name,
                "robot": "talos",
                "formulation": formulation,
                "solver": solver,
                "warm": warm,
                "cycles": len(problems),
                "formulation_us": stats(np.zeros_like(solver_us)),
                "solver_us": stats(solver_us),
                "cycle_us": stats(solver_us),
                "iterations": stats(result["iterations"]),
                # no motion in a replay: the largest level violation norm of each solve
                "max_task_error": stats([max(v) for v in result["violations"]]),
                "max_task_error_is": "largest level violation norm of the solve",
                "statuses": result["statuses"],
                "kind": "backend_replay",
                "windows_s": [[skip * 1e-3, (skip + cycles) * 1e-3] for skip, cycles in windows],
                "problem": {
                    "n_x": int(shape[0].A.shape[1]),
                    "levels": len(shape),
                    "rows": int(sum(lv.A.shape[0] for lv in shape)),
                },
            }
            if ref is not None:
                # daqp's row normalisation: compare it only where the answers must agree
                row["agreement_vs_" + reference] = agreement(
                    result, ref, problems if solver == "daqp" else None
                )
            if (solver, warm) != ("daqp", False) and ("daqp", False) in results:
                row["agreement_vs_daqp"] = agreement(result, results["daqp", False], problems)
            if (solver, warm) == ("active_set", True) and ("active_set", False) in results:
                row["where_cold_iterates"] = where_cold_iterates(results["active_set", False], result)
            rows.append(row)
            log(
                f"  backends {scenario_name}/{formulation:<4} {solver:<10} "
                f"{'warm' if warm else 'cold':<4} median {row['solver_us']['median']:8.1f} µs "
                f"p90 {row['solver_us']['p90']:8.1f} µs  iterations {row['iterations']['median']:.0f}"
            )
    return rows
