"""``dynstack bench``: every figure of the benchmark suite, measured in one run.

Sections (each prints its table as it goes; ``--json`` writes every row):

1. the paper's comparison (Sec. IV): scenario × formulation × HQP backend;
2. HQP backends replayed on the problems captured from the scenarios, and those problems
   replayed on this code against a frozen earlier commit
   (:mod:`dynstack.bench.solver_baseline`);
3. TSID and PlaCo on the same Talos stack as the waist scenario, next to dynstack RED;
4. growth of the cycle cost with the robot, the levels and the contacts;
5. the one control cycle: a stack with a user's own task against the same stack of
   built-in tasks, that stack against a frozen earlier commit, and what one more
   level of each newer task costs (:mod:`dynstack.bench.task_cost`);
6. the walk's RED cycle against the waist's, and the walk with hqp and daqp
   (:mod:`dynstack.bench.walk`; when the config has ``walk_pairs``);

then the goals, each said met or MISSED.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

from dynstack.bench.common import machine, pin_blas
from dynstack.bench.one_cycle import baseline_phases_note

FORMULATIONS = ("pinv", "hqp", "red")
FULL = {
    "paper_cycles": {"waist": None, "lotus": 2000, "arm_step": 2000},  # None: whole scenario
    "paper_solvers": ("active_set", "daqp"),
    # scenario, windows (skip, cycles) of one run, spread over the whole motion: the problems
    # change along it (waist: 3-row hand tasks in the reach, warm active_set 43 µs; 6-row
    # ones after it, 64-72 µs; inequality rows active around t = 5 s, 129 µs)
    "backend_captures": [("waist", [(skip, 100) for skip in (1000, 3000, 5000, 7000, 9000)]),
                         ("lotus", [(skip, 100) for skip in (1000, 3500, 6000, 8500, 10500)])],
    "growth_cycles": 200,
    "growth_formulations": ("red", "hqp", "pinv"),
    "growth_levels": True,
    "growth_contacts": True,
    "profile": [("red", "active_set", 300), ("red", "daqp", 300)],
    "solver_baseline_pairs": 5,
    "one_cycle_cycles": 3000,
    "one_cycle_pairs": 3,
    "task_cost_cycles": 2000,
    "walk_cycles": None,  # the whole walk (and the whole waist motion)
    "walk_pairs": 2,
}
QUICK = {
    "paper_cycles": {"waist": 150},
    "paper_solvers": ("active_set",),
    "backend_captures": [("waist", [(100, 15), (300, 15)])],
    "growth_cycles": 15,
    "growth_formulations": ("red",),
    "growth_levels": False,
    "growth_contacts": False,
    "profile": [],
    "solver_baseline_pairs": 1,
    "one_cycle_cycles": 100,
    "one_cycle_pairs": 1,
    "task_cost_cycles": 100,
    "walk_cycles": 150,
    "walk_pairs": 1,
}


def _fmt(value, digits=0):
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}"


def print_rows(rows, log=print) -> None:
    log(
        f"  {'scenario':<9}{'formulation':<12}{'solver':<12}{'warm':<5}{'cycles':>7}"
        f"{'form med':>10}{'p90':>8}{'solv med':>10}{'p90':>8}{'cycle med':>10}{'p90':>8}"
        f"{'iter':>6}{'max err med':>12}"
    )
    for r in rows:
        if "error" in r:
            log(f"  {r['scenario']:<9}{r['formulation']:<12}{r['solver']:<12} FAILED: {r['error']}")
            continue
        log(
            f"  {r['scenario']:<9}{r['formulation']:<12}{r['solver'][:11]:<12}"
            f"{'yes' if r['warm'] else 'no':<5}{r['cycles']:>7}"
            f"{_fmt(r['formulation_us']['median']):>10}{_fmt(r['formulation_us']['p90']):>8}"
            f"{_fmt(r['solver_us']['median']):>10}{_fmt(r['solver_us']['p90']):>8}"
            f"{_fmt(r['cycle_us']['median']):>10}{_fmt(r['cycle_us']['p90']):>8}"
            f"{_fmt(r['iterations']['median']):>6}{_fmt(r['max_task_error']['median'], 4):>12}"
        )


def paper_section(config, log) -> tuple[list, list]:
    from dynstack.bench.paper import ratios, replayed_times, run_case

    rows = []
    waist_red_log = None
    for scenario, cycles in config["paper_cycles"].items():
        for formulation in FORMULATIONS:
            solvers = ("pinv",) if formulation == "pinv" else config["paper_solvers"]
            for solver in solvers:
                start = time.perf_counter()
                try:
                    n = cycles if cycles is not None else 10**9
                    row, run_log = run_case(scenario, formulation, solver, n)
                    if (scenario, formulation, solver) == ("waist", "red", "active_set"):
                        waist_red_log = run_log
                except Exception as error:  # noqa: BLE001 - one case failing must not stop the bench
                    row = {
                        "scenario": scenario,
                        "robot": "talos",
                        "formulation": formulation,
                        "solver": solver,
                        "error": f"{type(error).__name__}: {error}",
                    }
                rows.append(row)
                log(
                    f"  ran {scenario}/{formulation}/{solver} in "
                    f"{time.perf_counter() - start:.1f} s"
                )
    paper_ratios = ratios(rows)
    if waist_red_log is not None:
        # the same states stepped back to back: the controller alone, caches warm
        start = time.perf_counter()
        red = next(r for r in rows if (r["scenario"], r["formulation"], r["solver"])
                   == ("waist", "red", "active_set") and "error" not in r)
        red["replayed"] = replayed_times(waist_red_log)
        log(f"  replayed the states of waist/red/active_set back to back in "
            f"{time.perf_counter() - start:.1f} s")
    return rows, paper_ratios


VARIANTS = ("same_stack", "hands_position_hold")
"""TSID runs: the waist stack as dynstack runs it (hands held in 6D after the reach), and
a relaxed one where the hands keep their position-only reach task (TSID loses the
6D-hold stack, see docs/benchmarks.md)."""


def tsid_section(paper_rows, create_venv: bool, log) -> tuple[list, dict]:
    from dynstack.bench import tsid_env
    from dynstack.bench.common import WARMUP_CYCLES
    from dynstack.bench.tsid_compare import make_input, run_tsid, tsid_row

    python, why = tsid_env.VENV.ensure(create=create_venv, log=log)
    if python is None:
        log(f"  TSID: not run: {why}. The bench goes on without TSID rows.")
        return [], {"ran": False, "reason": why}
    waist = [
        r
        for r in paper_rows
        if r["scenario"] == "waist" and r["formulation"] == "red" and "error" not in r
    ]
    cycles = (waist[0]["cycles"] if waist else 150) + WARMUP_CYCLES
    spec = make_input(cycles)
    rows = []
    for variant in VARIANTS:
        start = time.perf_counter()
        this = dict(spec)
        if variant == "hands_position_hold":
            this["hold"] = {}  # the reach tasks (position only) keep their final target
        try:
            output = run_tsid(python, this)
        except Exception as error:  # noqa: BLE001
            log(f"  TSID ({variant}): the runner failed: {error}. No TSID row for it.")
            continue
        row = tsid_row(output)
        row["variant"] = variant
        row["completed"] = output["cycles"] == cycles
        rows.append(row)
        log(
            f"  ran TSID waist stack ({variant}), {output['cycles']}/{cycles} cycles"
            + (
                ""
                if row["completed"]
                else f" (stopped at t = {output['cycles'] * 1e-3:.3f} s: "
                f"solver status {[k for k in output['statuses'] if k != '0']})"
            )
            + f", in {time.perf_counter() - start:.1f} s"
        )
    if not rows:
        return [], {"ran": False, "reason": "every TSID run failed"}
    same_stack = [r for r in rows if r["variant"] == "same_stack"]
    if same_stack:
        try:
            rows.append(paired_section(python, same_stack[0], log))
        except Exception as error:  # noqa: BLE001 - the goals then use the first runs
            log(f"  paired RED/TSID runs failed: {error}. The goals use the first runs.")
    return rows, {"ran": True, "venv": why, "python": str(python)}


def placo_section(red_rows, create_venv: bool, log) -> tuple[list, dict]:
    """PlaCo's rows next to TSID's: :func:`dynstack.bench.placo_compare.placo_section` on
    the cycles of the waist RED run (and the warm-up)."""
    from dynstack.bench.common import WARMUP_CYCLES
    from dynstack.bench.placo_compare import placo_section as run_placo_section

    cycles = (red_rows[0]["cycles"] if red_rows else 150) + WARMUP_CYCLES
    return run_placo_section(cycles, create_venv, log)


PAIRED_RUNS = 3
"""RED's waist cycle and TSID's same-stack run, each on the cycles TSID completes, are run
alternately this many times, and the goals compare each one's best median and p90: the
machine is shared, a load that slows a whole run is common, and the two are otherwise run
minutes apart (TSID's median was 154, 217 and 274 µs in three runs of the bench). Each
run is a fresh process on both sides (:mod:`dynstack.bench.fresh_run` for RED), which
then times its controller alone on the run's states (RED:
:func:`dynstack.bench.paper.replayed_times`; TSID: the runner's ``replay``)."""


def paired_section(python, tsid_same_stack: dict, log) -> dict:
    """The row of :data:`PAIRED_RUNS` alternating runs of RED (active_set) and
    TSID on the cycles TSID's same-stack run completes: each run's cycle median and p90
    in the closed loop ("runs", "best") and of its controller alone on the states of the
    run ("alone", "best_alone")."""
    from dynstack.bench.fresh_run import run_in_fresh_process
    from dynstack.bench.tsid_compare import make_input, run_tsid, tsid_row

    cycles = tsid_same_stack["cycles"]
    spec = make_input(tsid_same_stack["cycles_run"])
    spec["replay"] = True
    runs = {"red": [], "tsid": []}
    alone = {"red": [], "tsid": []}
    for _ in range(PAIRED_RUNS):
        red = run_in_fresh_process("waist", "red", "active_set", cycles, replay=True)
        tsid = tsid_row(run_tsid(python, spec))
        runs["red"].append(red["cycle_us"])
        alone["red"].append(red["replayed_cycle_us"])
        runs["tsid"].append(tsid["cycle_us"])
        alone["tsid"].append(tsid["replayed_cycle_us"])

    def best_of(per_side):
        return {who: {key: min(run[key] for run in per_side[who]) for key in ("median", "p90")}
                for who in per_side}

    for label, per_side in (("in the loop", runs), ("controllers alone", alone)):
        log(f"  paired runs on the first {cycles} cycles, {label}, RED / TSID cycle medians "
            "(µs): " + ", ".join(f"{r['median']:.0f} / {t['median']:.0f}"
                                  for r, t in zip(per_side["red"], per_side["tsid"])))
    return {"kind": "paired_tsid", "cycles": cycles, "runs": runs, "best": best_of(runs),
            "alone": alone, "best_alone": best_of(alone)}


RED_CYCLE_TARGET_US = 160.0
"""Issue 4's whole-cycle target for RED on this machine (µs, median, waist stack)."""

LOAD_SPREAD = 1.25
"""TSID's paired medians spreading wider than this (largest / smallest) mark a loaded host:
the goals' ratios then pair RED and TSID runs made under different loads."""


def _load_warning(peer_runs, peer: str = "TSID") -> str:
    """A warning for the goals' detail when the peer's paired medians spread (a loaded host)."""
    medians = [run["median"] for run in peer_runs]
    if len(medians) < 2 or max(medians) <= LOAD_SPREAD * min(medians):
        return ""
    return (f" ({peer}'s medians spread {min(medians):.0f}–{max(medians):.0f} µs: the host "
            "was loaded, re-run before quoting this ratio)")


def goals(rows, ratio_rows) -> list[dict]:
    """The goals of issue 6 on this run (ratios of one run)."""
    out = []

    def find(**keys):
        for r in rows:
            if "error" not in r and all(r.get(k) == v for k, v in keys.items()):
                return r
        return None

    def add(name, value, target, detail):
        met = value <= target if math.isfinite(value) else None
        out.append({"goal": name, "value": value, "target": target, "met": met, "detail": detail})

    tsid = find(formulation="tsid", variant="same_stack")
    red = find(scenario="waist", formulation="red", solver="active_set", kind="paper")
    paired = find(kind="paired_tsid")
    if paired:
        best, n = paired["best"], paired["cycles"]
        warning = _load_warning(paired["runs"]["tsid"])
        add(
            "RED cycle median in the closed loop (waist stack), µs",
            best["red"]["median"],
            RED_CYCLE_TARGET_US,
            f"the best of {PAIRED_RUNS} runs (fresh processes), on the {n} cycles TSID "
            "completes; issue 4's target, 0.6 × TSID 1.7.1's 262 µs first measured here",
        )
        for statistic, target in (("median", 0.6), ("p90", 1.0)):
            add(
                f"RED cycle {statistic} / TSID cycle {statistic} (waist stack)",
                best["red"][statistic] / best["tsid"][statistic],
                target,
                f"{best['red'][statistic]:.0f} µs vs {best['tsid'][statistic]:.0f} µs: the "
                f"best of {PAIRED_RUNS} alternating runs each (fresh processes), on the {n} "
                f"cycles TSID completes{warning}",
            )
        if "best_alone" in paired:
            alone = paired["best_alone"]
            add(
                "RED cycle median / TSID cycle median, the controllers alone (waist stack)",
                alone["red"]["median"] / alone["tsid"]["median"],
                0.6,
                f"{alone['red']['median']:.0f} µs vs {alone['tsid']['median']:.0f} µs: each "
                f"controller stepped through the states of its own run back to back, nothing "
                f"between its cycles; the best of the {PAIRED_RUNS} paired runs",
            )
    elif tsid and red:
        add(
            "RED cycle median / TSID cycle median (waist stack)",
            red["cycle_us"]["median"] / tsid["cycle_us"]["median"],
            0.6,
            f"{red['cycle_us']['median']:.0f} µs vs {tsid['cycle_us']['median']:.0f} µs",
        )
        add(
            "RED cycle p90 / TSID cycle p90 (waist stack)",
            red["cycle_us"]["p90"] / tsid["cycle_us"]["p90"],
            1.0,
            f"{red['cycle_us']['p90']:.0f} µs vs {tsid['cycle_us']['p90']:.0f} µs",
        )
    from dynstack.bench.placo_compare import placo_goals

    for goal in placo_goals(rows, _load_warning):
        add(*goal)
    from dynstack.bench.one_cycle import one_cycle_goals

    for goal in one_cycle_goals(rows):
        add(*goal)
    from dynstack.bench.solver_baseline import solver_baseline_goals

    for goal in solver_baseline_goals(rows):
        add(*goal)
    from dynstack.bench.task_cost import task_cost_goals

    for goal in task_cost_goals(rows):
        add(*goal)
    for entry in ratio_rows:
        if entry["scenario"] == "waist":
            add(
                f"RED solver / explicit-HQP solver (waist, {entry['solver']})",
                entry["red_solver_over_hqp_solver"],
                0.25,
                "medians, same backend" + (
                    "; RED's solve timed inside its one compiled call, HQP's with the backend's "
                    "Python entry (`Formulation.solve`) around its kernel"
                    if entry["solver"] == "active_set" else ""),
            )
    for scenario in ("waist", "lotus"):
        as_warm = find(kind="backend_replay", scenario=scenario, formulation="red",
                       solver="active_set", warm=True)
        dq = find(kind="backend_replay", scenario=scenario, formulation="red", solver="daqp")
        if as_warm and dq:
            add(
                f"active_set (warm) / daqp on the RED problems ({scenario})",
                as_warm["solver_us"]["median"] / dq["solver_us"]["median"],
                0.7,
                f"medians, {as_warm['solver_us']['median']:.1f} µs "
                f"vs {dq['solver_us']['median']:.1f} µs",
            )
    for formulation in ("red", "hqp"):
        as_cold, as_warm = (
            find(kind="backend_replay", scenario="waist", formulation=formulation,
                 solver="active_set", warm=warm)
            for warm in (False, True)
        )
        if as_cold and as_warm:
            add(
                f"active_set warm / cold on the {formulation.upper()} problems (waist)",
                as_warm["solver_us"]["median"] / as_cold["solver_us"]["median"],
                0.5,
                "medians",
            )
            subset = as_warm.get("where_cold_iterates", {})
            if subset.get("problems"):
                add(
                    f"active_set warm / cold on the {formulation.upper()} problems where cold "
                    "iterates (waist)",
                    subset["warm_us"] / subset["cold_us"],
                    0.5,
                    f"{subset['problems']} problems, medians; iterations cold "
                    f"{subset['cold_iterations']:.0f}, warm {subset['warm_iterations']:.0f}",
                )
    return out


def time_notes(rows, profiles) -> list[str]:
    """Markdown lines: where the time of a RED cycle goes, next to TSID's."""
    notes = []
    red = next(
        (
            r
            for r in rows
            if r.get("kind") == "paper"
            and r["scenario"] == "waist"
            and r["formulation"] == "red"
            and r["solver"] == "active_set"
            and "error" not in r
        ),
        None,
    )
    tsid = next((r for r in rows if r.get("kind") == "tsid"), None)
    user = next((r for r in rows if r.get("kind") == "user_task"), None)
    if user:
        best = user["best"]
        notes.append(
            "- A stack with a task of one's own (the posture level of "
            "`dynstack.bench.user_task`): cycle medians "
            + ", ".join(f"{variant} {best[variant]['median_us']:.0f} µs"
                        for variant in ("builtin", "subclass", "scratch"))
            + " (the best of the alternating fresh runs): every stack runs the one cycle.")
    phases = baseline_phases_note(rows)
    if phases:
        notes.append(phases)
    if red and red.get("replayed"):
        replayed = red["replayed"]["cycle_us"]
        notes.append(
            f"- Waist stack, RED with active_set, the controller alone: its cycles on the "
            f"run's states, stepped back to back (no integration or logging between them), "
            f"take {replayed['median']:.0f} µs median ({replayed['p90']:.0f} p90), against "
            f"{red['cycle_us']['median']:.0f} ({red['cycle_us']['p90']:.0f}) in the closed "
            f"loop: {red['cycle_us']['median'] - replayed['median']:.0f} µs of the loop's "
            f"median is the cost of the caches that the work between its cycles leaves cold."
        )
    if red and tsid:
        notes.append(
            f"- Waist stack, medians: dynstack RED spends {red['formulation_us']['median']:.0f} µs "
            f"outside the solver and {red['solver_us']['median']:.0f} µs in it; TSID spends "
            f"{tsid['formulation_us']['median']:.0f} µs in `computeProblemData` (C++, Pinocchio "
            f"included) and {tsid['solver_us']['median']:.0f} µs in eiquadprog-fast."
        )
    if red and red.get("phases_us"):
        parts = ", ".join(f"{name} {figures['median']:.0f}" for name, figures in red["phases_us"].items())
        notes.append(
            f"- Waist stack, RED with active_set, the formulation time by phase "
            f"(`Command.timings.phases`, medians in µs): {parts}; solver "
            f"{red['solver_us']['median']:.0f}."
        )
    for entry in profiles:
        if entry.get("ran"):
            shares = ", ".join(
                f"{name} {100 * share:.0f} %" for name, share in entry["shares"].items()
            )
            notes.append(
                f"- py-spy profile of `Controller.step`, {entry['formulation']} with "
                f"{entry['solver']} ({entry['samples']} samples): {shares}."
            )
        elif entry:
            notes.append(
                f"- no profile for {entry.get('formulation')}/{entry.get('solver')}: "
                f"{entry.get('reason')}"
            )
    return notes


def main(
    quick: bool = False,
    json_path=None,
    docs: bool = False,
    create_tsid_venv: bool = True,
    log=print,
    config: dict | None = None,
) -> dict:
    """Run the whole benchmark; return the result object (also written to ``json_path``)."""
    blas_threads = pin_blas()
    config = dict(config or (QUICK if quick else FULL))
    began = time.perf_counter()
    info = machine(blas_threads)
    log(
        f"dynstack bench ({'quick' if quick else 'full'}) on {info['cpu']}, "
        f"{info['cores']} cores, {info['date']}"
    )
    log(f"BLAS threads: {blas_threads} (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1 and threadpoolctl)")

    paper_rows, ratio_rows = _paper_step(config, log)
    backend_rows = _backend_step(config, log)
    tsid_rows, tsid_info, placo_rows, placo_info = _peer_step(paper_rows, create_tsid_venv, log)
    growth_rows = _growth_step(config, log)
    one_cycle_rows = _one_cycle_step(config, log)
    walk_rows, walk_ratio = _walk_step(config, log)

    for kind, group in (("paper", paper_rows), ("tsid", tsid_rows), ("placo", placo_rows),
                        ("growth", growth_rows)):
        for r in group:
            r.setdefault("kind", kind)
    rows = (paper_rows + backend_rows + tsid_rows + placo_rows + growth_rows + one_cycle_rows
            + walk_rows)
    goal_rows = goals(rows, ratio_rows)

    profiles = _profile_step(config, log)
    notes = time_notes(rows, profiles)
    _log_goals(goal_rows, log)

    result = {
        "machine": info,
        "quick": quick,
        "config": {k: v for k, v in config.items()},
        "cases": rows,
        "ratios": ratio_rows,
        "goals": goal_rows,
        "tsid": tsid_info,
        "placo": placo_info,
        "profiles": profiles,
        "walk": walk_ratio,
        "notes": notes,
        "elapsed_s": time.perf_counter() - began,
    }
    log(f"\nbench done in {result['elapsed_s']:.0f} s")
    _write_outputs(result, json_path, docs, log)
    return result


def _paper_step(config, log) -> tuple[list, list]:
    """Step 1: the paper's comparison, its table and its ratios logged; (rows, ratios)."""
    log("\n1. The paper's comparison (Sec. IV), µs per cycle")
    paper_rows, ratio_rows = paper_section(config, log)
    print_rows(paper_rows, log)
    for entry in ratio_rows:
        log(
            f"  {entry['scenario']}/{entry['solver']}: HQP solver / PINV solver = "
            f"{_fmt(entry['hqp_solver_over_pinv_solver'], 2)} (paper ≈ 1.3); RED solver / HQP "
            f"solver = {_fmt(entry['red_solver_over_hqp_solver'], 2)} (paper ≈ 0.25); "
            f"formulation / solver: RED {_fmt(entry['red_formulation_over_red_solver'], 2)}, "
            f"PINV {_fmt(entry['pinv_formulation_over_pinv_solver'], 2)} (paper ≈ 1), "
            f"HQP {_fmt(entry['hqp_formulation_over_hqp_solver'], 2)} (paper ≈ 0)"
        )
    return paper_rows, ratio_rows


def _backend_step(config, log) -> list:
    """Step 2: the HQP backends on the captured problems, their agreement logged; the rows."""
    log("\n2. HQP backends on the captured problems, µs per solve")
    from dynstack.bench.backends import benchmark

    backend_rows, captured = [], {}
    for scenario, windows in config["backend_captures"]:
        try:
            backend_rows += benchmark(scenario, windows, log=log, keep=captured)
        except Exception as error:  # noqa: BLE001
            log(f"  backends on {scenario}: FAILED: {type(error).__name__}: {error}")
    for r in backend_rows:
        a = r.get("agreement_vs_cascade", {})
        d = r.get("agreement_vs_daqp")
        log(
            f"  {r['scenario']}/{r['formulation']} {r['solver']} {'warm' if r['warm'] else 'cold'}: "
            f"level violations vs cascade max diff {a.get('max_abs', float('nan')):.1e}"
            + (
                f", vs daqp {d['max_abs']:.1e} on {d['levels_compared']}/{d['levels']} comparable "
                f"levels"
                if d
                else ""
            )
        )
    if config.get("solver_baseline_pairs") and captured:
        from dynstack.bench.solver_baseline import baseline_replays

        with tempfile.TemporaryDirectory() as folder:
            row = baseline_replays(captured, Path(folder) / "problems.npz",
                                   config["solver_baseline_pairs"], log=log)
        if row is not None:
            backend_rows.append(row)
    return backend_rows


def _peer_step(paper_rows, create_tsid_venv: bool, log) -> tuple[list, dict, list, dict]:
    """Step 3: TSID and PlaCo next to the waist RED rows, logged; (TSID rows, TSID info,
    PlaCo rows, PlaCo info)."""
    log("\n3. TSID and PlaCo on the waist stack, next to dynstack RED")
    tsid_rows, tsid_info = tsid_section(paper_rows, create_tsid_venv, log)
    red_rows = [
        r
        for r in paper_rows
        if r["scenario"] == "waist" and r["formulation"] == "red" and "error" not in r
    ]
    tsid_runs = [r for r in tsid_rows if r.get("kind") != "paired_tsid"]
    placo_rows, placo_info = placo_section(red_rows, create_tsid_venv, log)
    peer_runs = tsid_runs + [r for r in placo_rows if r.get("kind") != "paired_placo"]
    print_rows(red_rows + peer_runs, log)
    for r in red_rows + peer_runs:
        errors = ", ".join(f"{k} {v['max'] * 1e3:.2f}" for k, v in sorted(r["task_errors"].items()))
        log(
            f"  {r['formulation']}/{r.get('variant', r['solver'])} max task errors (×1e-3): {errors}"
        )
    return tsid_rows, tsid_info, placo_rows, placo_info


def _growth_step(config, log) -> list:
    """Step 4: the sweeps of the cycle cost's growth; their rows."""
    log("\n4. Growth of the cycle cost")
    from dynstack.bench.growth import sweeps

    return sweeps(
        config["growth_formulations"],
        "active_set",
        config["growth_cycles"],
        levels=config["growth_levels"],
        contacts=config["growth_contacts"],
        log=log,
    )


def _one_cycle_step(config, log) -> list:
    """Step 5: the user's task, the frozen commit's stack (if asked) and the cost of one more
    level of each newer task, logged; their rows."""
    log("\n5. The one control cycle: a user's task, and the stack against a frozen commit")
    from dynstack.bench.one_cycle import baseline_runs, user_task_runs, waist_baseline_runs

    one_cycle_rows = [user_task_runs(config["one_cycle_cycles"], config["one_cycle_pairs"], log)]
    if config.get("one_cycle_baseline", True):
        for runs in (baseline_runs, waist_baseline_runs):
            baseline = runs(config["one_cycle_cycles"], config["one_cycle_pairs"], log)
            if baseline is not None:
                one_cycle_rows.append(baseline)
    from dynstack.bench.task_cost import task_cost

    cost_rows = task_cost(config["task_cost_cycles"])
    one_cycle_rows += cost_rows
    for row in cost_rows:
        log(f"  one more level, {row['task']}: task rows {row['rows_us'][1]:.1f} µs vs "
            f"{row['rows_us'][0]:.1f} µs, cycle {row['cycle_us'][1]:.0f} vs "
            f"{row['cycle_us'][0]:.0f} µs (medians)")
    return one_cycle_rows


def _walk_step(config, log) -> tuple[list, dict | None]:
    """Step 6 (when the config has ``walk_pairs``): the walk against the waist, logged;
    (rows, ratio), else ([], None)."""
    walk_rows, walk_ratio = [], None
    if config.get("walk_pairs"):
        log("\n6. The walk: RED cycle against the waist's (alternating runs), hqp and daqp")
        from dynstack.bench.walk import walk_section

        walk_rows, walk_ratio = walk_section(config.get("walk_cycles"), config["walk_pairs"],
                                             log)
        print_rows(walk_rows, log)
        verdict = ("met" if walk_ratio["walk_over_waist"] <= walk_ratio["goal"] else "MISSED")
        log(f"  walk / waist RED cycle median: {_fmt(walk_ratio['walk_over_waist'], 2)} (goal "
            f"≤ {walk_ratio['goal']}) {verdict}; pairs (walk, waist, ratio): "
            + ", ".join(f"({w:.0f}, {k:.0f}, {r:.2f})" for w, k, r in walk_ratio["pairs"]))
    return walk_rows, walk_ratio


def _profile_step(config, log) -> list:
    """Step 7 (when the config has ``profile``): py-spy profiles of ``Controller.step``."""
    profiles = []
    if config.get("profile"):
        log("\n7. Where the time goes (py-spy, samples inside Controller.step)")
        from dynstack.bench.profile import profile

        for formulation, solver, cycles in config["profile"]:
            entry = {"formulation": formulation, "solver": solver,
                     **profile(formulation, solver, cycles)}
            profiles.append(entry)
            if not entry["ran"]:
                log(f"  {formulation}/{solver}: no profile: {entry.get('reason')}")
                continue
            log(
                f"  {formulation}/{solver} ({entry['samples']} samples): "
                + ", ".join(f"{name} {100 * share:.0f}%" for name, share in entry["shares"].items())
            )
    return profiles


def _log_goals(goal_rows, log) -> None:
    """Log each goal with its value and verdict."""
    log("\nGoals of issue 6 (ratios of this run)")
    for g in goal_rows:
        verdict = {True: "met", False: "MISSED", None: "not measured"}[g["met"]]
        log(
            f"  {g['goal']}: {_fmt(g['value'], 2)} (goal ≤ {g['target']}) {verdict} — {g['detail']}"
        )


def _write_outputs(result, json_path, docs: bool, log) -> None:
    """Write the result to ``json_path`` (if given) and, with ``docs``, the docs pages."""
    if json_path:
        path = Path(json_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(result, indent=1, default=_json_default, allow_nan=True))
        log(f"wrote {path}")
    if docs:
        from dynstack.bench.report import write_docs

        for path in write_docs(result):
            log(f"wrote {path}")


def _json_default(value):
    try:
        return value.tolist()
    except AttributeError:
        return str(value)
