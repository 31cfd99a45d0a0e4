"""The bench's section on the one control cycle, in fresh processes run alternately:

- a stack with a user's own task (:mod:`dynstack.bench.user_task`: a subclass of
  ``PostureTask`` overriding ``compute``, and a ``Task`` written from scratch) against the
  same stack of built-in tasks;
- the same stack of built-in tasks on this code against a frozen copy of an earlier
  commit (:data:`BASELINE_COMMIT`, taken from the repository's history by ``git
  archive``): :mod:`dynstack.bench.user_task` uses the public API only, so the same
  script runs on both versions;
- the waist scenario's closed loop on both versions (``fresh_run``, RED, active_set),
  this code's without the levels the baseline's waist stack lacks
  (:data:`LEVELS_NEWER_THAN_BASELINE`), so that both run the same levels.

Each figure is the best median and p90 of :data:`PAIRS` runs per side: the machine is
shared, and the runs of one pair are made one after the other, under the same load.
"""

from __future__ import annotations

import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from dynstack.bench.common import json_from_child

BASELINE_COMMIT = "3a49aed"
"""The main of before the one cycle (two cycles, a compiled one for built-in tasks)."""

PAIRS = 3
"""Alternating runs per side."""

LEVELS_NEWER_THAN_BASELINE = ("torque_limits",)
"""The waist stack's levels that :data:`BASELINE_COMMIT`'s waist stack lacks: this code's
runs drop them, so that both sides run the same levels."""

VARIANTS = ("builtin", "subclass", "scratch")


def _best(runs: list[dict]) -> dict:
    return {key: min(run[key] for run in runs) for key in ("median_us", "p90_us")}


def user_task_runs(cycles: int, pairs: int = PAIRS, log=print) -> dict:
    """{"runs": variant -> [its runs' {median_us, p90_us}], "best": variant -> best} of
    :mod:`dynstack.bench.user_task`, the variants alternating in fresh processes."""
    runs = {variant: [] for variant in VARIANTS}
    for _ in range(pairs):
        for variant in VARIANTS:
            out = json_from_child([sys.executable, "-m", "dynstack.bench.user_task",
                                   "--variant", variant, "--cycles", str(cycles)],
                                  f"user task run ({variant})")
            runs[variant].append({"median_us": out["median_us"], "p90_us": out["p90_us"]})
    log("  cycle medians per run (µs): " + "; ".join(
        f"{variant} " + ", ".join(f"{run['median_us']:.0f}" for run in runs[variant])
        for variant in VARIANTS))
    return {"kind": "user_task", "cycles": cycles, "runs": runs,
            "best": {variant: _best(runs[variant]) for variant in VARIANTS}}


def baseline_source(commit: str = BASELINE_COMMIT) -> Path | None:
    """The ``src`` folder of ``commit`` extracted from the repository's history (kept in
    ``out/baseline-<commit>`` so that its numba cache outlives the run), or None when
    this is not a git checkout holding that commit."""
    root = Path(__file__).resolve().parents[3]
    target = root / "out" / f"baseline-{commit}"
    if (target / "src" / "dynstack").is_dir():
        return target / "src"
    try:
        archive = subprocess.run(["git", "-C", str(root), "archive", commit, "src"],
                                 capture_output=True, check=True, timeout=120).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile() as file:
        file.write(archive)
        file.seek(0)
        with tarfile.open(fileobj=file) as tar:
            tar.extractall(target, filter="data")
    return target / "src"


def _stack_run(cycles: int, source: Path | None) -> dict:
    """:mod:`dynstack.bench.user_task`'s built-in stack (this file of it) run on the
    dynstack in ``source`` (None: this one), in a fresh process."""
    command = [sys.executable, str(Path(__file__).with_name("user_task.py")), "--variant",
               "builtin", "--cycles", str(cycles)]
    return json_on(command, "built-in stack", source)


def json_on(command: list[str], what: str, source: Path | None) -> dict:
    """The JSON that ``command`` prints, run in a fresh process on the dynstack in
    ``source`` (None: this one); a failure names ``what`` and the version."""
    version = "this code" if source is None else BASELINE_COMMIT
    return json_from_child(command, f"{what} ({version})",
                           pythonpath=None if source is None else str(source))


def _paired_runs(what: str, pairs: int, run, log) -> dict:
    """{"this", "baseline"} -> ``pairs`` runs ``run(side)`` each ({median_us, p90_us,
    ...}), the sides alternating; their medians logged as ``what``'s."""
    runs = {"this": [], "baseline": []}
    for _ in range(pairs):
        for side, side_runs in runs.items():
            side_runs.append(run(side))
    log(f"  {what} cycle medians per pair, this / {BASELINE_COMMIT} (µs): " + ", ".join(
        f"{a['median_us']:.0f} / {b['median_us']:.0f}"
        for a, b in zip(runs["this"], runs["baseline"])))
    return runs


def _no_baseline(log) -> None:
    log(f"  no baseline: commit {BASELINE_COMMIT} is not in this checkout's history")


def baseline_runs(cycles: int, pairs: int = PAIRS, log=print) -> dict | None:
    """{"runs": {"this", "baseline"} -> [{median_us, p90_us, phases_median_us}], "best"}
    of the built-in stack on this code and on :data:`BASELINE_COMMIT`, alternating in
    fresh processes (after one run of the baseline that compiles its kernels); None
    without the baseline's source."""
    source = baseline_source()
    if source is None:
        return _no_baseline(log)
    _stack_run(50, source)  # its first run compiles its kernels

    def run(side):
        out = _stack_run(cycles, None if side == "this" else source)
        return {key: out[key] for key in ("median_us", "p90_us", "phases_median_us")}

    runs = _paired_runs("built-in stack", pairs, run, log)
    return {"kind": "baseline", "commit": BASELINE_COMMIT, "cycles": cycles, "runs": runs,
            "best": {side: _best(runs[side]) for side in runs}}


def waist_baseline_runs(cycles: int, pairs: int = PAIRS, log=print) -> dict | None:
    """{"runs": {"this", "baseline"} -> [{median_us, p90_us}], "best"} of the waist
    scenario's closed loop (RED, active_set) on this code, without
    :data:`LEVELS_NEWER_THAN_BASELINE`, and on :data:`BASELINE_COMMIT`, alternating in
    fresh processes; None without the baseline's source."""
    from dynstack.bench.fresh_run import run_in_fresh_process

    source = baseline_source()
    if source is None:
        return _no_baseline(log)
    options = {"this": {"without_levels": LEVELS_NEWER_THAN_BASELINE},
               "baseline": {"pythonpath": str(source)}}

    def run(side):
        stats = run_in_fresh_process("waist", "red", "active_set", cycles,
                                     **options[side])["cycle_us"]
        return {"median_us": stats["median"], "p90_us": stats["p90"]}

    runs = _paired_runs("waist stack", pairs, run, log)
    return {"kind": "waist_baseline", "commit": BASELINE_COMMIT, "cycles": cycles,
            "without": list(LEVELS_NEWER_THAN_BASELINE), "runs": runs,
            "best": {side: _best(runs[side]) for side in runs}}


def baseline_phases_note(rows: list[dict]) -> str | None:
    """A markdown line: the built-in stack's phases on this code and on the baseline, from
    each side's run of the best median (None without a baseline row)."""
    baseline = next((r for r in rows if r.get("kind") == "baseline"), None)
    if baseline is None:
        return None
    this, then = (min(baseline["runs"][side], key=lambda run: run["median_us"])["phases_median_us"]
                  for side in ("this", "baseline"))
    parts = ", ".join(f"{name} {this[name]:.0f} / {then[name]:.0f}"
                      for name in this if name in then)
    return (f"- The built-in stack of `dynstack.bench.user_task` by phase, this code / "
            f"{baseline['commit']} (`Command.timings`, medians in µs, each side's run of the "
            f"best median): {parts}.")


def one_cycle_goals(rows: list[dict]) -> list[tuple]:
    """(goal, value, target, detail) of the one cycle's rows."""
    out = []
    user = next((r for r in rows if r.get("kind") == "user_task"), None)
    if user:
        best = user["best"]
        for variant, what in (("subclass", "a subclass of PostureTask overriding compute"),
                              ("scratch", "a Task written from scratch")):
            out.append((
                f"cycle median with a user's task ({variant}) / with built-in tasks only",
                best[variant]["median_us"] / best["builtin"]["median_us"], 1.25,
                f"{best[variant]['median_us']:.0f} µs vs {best['builtin']['median_us']:.0f} "
                f"µs, the posture level {what}; the best of {len(user['runs']['builtin'])} "
                f"alternating runs each (fresh processes), {user['cycles']} cycles"))
    baseline = next((r for r in rows if r.get("kind") == "baseline"), None)
    if baseline:
        out.append(_baseline_goal(baseline, "built-in stack's cycle median", "RED, active_set",
                                  ""))
    waist = next((r for r in rows if r.get("kind") == "waist_baseline"), None)
    if waist:
        out.append(_baseline_goal(
            waist, "waist stack's cycle median", "RED, active_set, closed loop",
            f"the waist scenario without {', '.join(waist['without'])} (levels "
            f"{waist['commit']}'s lacks), "))
    return out


def _baseline_goal(row: dict, what: str, how: str, detail: str) -> tuple:
    """The (goal, value, target, detail) of a row of runs against the baseline commit."""
    this, then = row["best"]["this"]["median_us"], row["best"]["baseline"]["median_us"]
    return (f"{what} / the same on {row['commit']} ({how})", this / then, 1.10,
            f"{this:.0f} µs vs {then:.0f} µs: {detail}the best of {len(row['runs']['this'])} "
            f"alternating runs each (fresh processes), {row['cycles']} cycles")
