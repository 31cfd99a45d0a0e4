"""The bench's replayed HQP problems on this code against a frozen commit.

Section 2 captures the level lists of the scenarios' cycles; here they are saved
(:func:`dynstack.bench.replay_problems.save_problems`) and replayed with ``active_set``,
warm-started, by :mod:`dynstack.bench.replay_problems` in fresh processes, alternately on
this code and on :data:`dynstack.bench.one_cycle.BASELINE_COMMIT` (its ``src`` from the
repository's history): the solver's speed against the commit before its split by stage,
and the level violations the two give on the same problems.
"""

from __future__ import annotations

import sys
from pathlib import Path

from dynstack.bench.one_cycle import BASELINE_COMMIT, baseline_source, json_on
from dynstack.bench.replay_problems import save_problems

PAIRS = 5
"""Alternating runs per side."""

SPEED_TARGET = 1.05
"""This code's replay median / the baseline's."""

VIOLATION_TARGET = 1e-12
"""The largest difference of a level's violation norm between the two, relative to
max(1, the baseline's norm)."""


def _replay(path: Path, rounds: int, source: Path | None) -> dict:
    command = [sys.executable, str(Path(__file__).with_name("replay_problems.py")), str(path),
               "--rounds", str(rounds)]
    return json_on(command, "replayed problems", source)


def largest_violation_difference(this: list[list[float]], baseline: list[list[float]]) -> float:
    """max over solves and levels of |this − baseline| / max(1, |baseline|) of the
    per-level violation norms (inf when the solves or their levels differ in number)."""
    if len(this) != len(baseline) or any(len(a) != len(b) for a, b in zip(this, baseline)):
        return float("inf")
    return max((abs(a - b) / max(1.0, abs(b)) for solve_a, solve_b in zip(this, baseline)
                for a, b in zip(solve_a, solve_b)), default=0.0)


def baseline_replays(problem_sets: dict, path: Path, pairs: int = PAIRS, rounds: int = 5,
                     log=print) -> dict | None:
    """The row {"kind": "solver_baseline", "sets": name -> {"this", "baseline": medians
    (µs) per run, "violation_difference"}} of the problem sets {name: (problems, window
    starts)} replayed alternately on this code and on the baseline; None without the
    baseline's source."""
    source = baseline_source()
    if source is None:
        log(f"  no baseline: commit {BASELINE_COMMIT} is not in this checkout's history")
        return None
    path.parent.mkdir(parents=True, exist_ok=True)
    save_problems(problem_sets, path)
    _replay(path, 1, source)  # its first run compiles (or loads) its kernels
    runs = {"this": [], "baseline": []}
    for _ in range(pairs):
        for side, where in (("this", None), ("baseline", source)):
            runs[side].append(_replay(path, rounds, where))
    sets = {}
    for name in problem_sets:
        sets[name] = {side: [run[name]["median_us"] for run in runs[side]] for side in runs}
        sets[name]["violation_difference"] = largest_violation_difference(
            runs["this"][0][name]["violations"], runs["baseline"][0][name]["violations"])
        log(f"  replayed {name} (active_set warm), medians per pair this / {BASELINE_COMMIT} "
            "(µs): " + ", ".join(f"{a:.1f} / {b:.1f}" for a, b in
                                 zip(sets[name]["this"], sets[name]["baseline"]))
            + f"; violations differ by {sets[name]['violation_difference']:.1e}")
    return {"kind": "solver_baseline", "commit": BASELINE_COMMIT, "pairs": pairs,
            "rounds": rounds, "sets": sets}


def solver_baseline_goals(rows: list[dict]) -> list[tuple]:
    """(goal, value, target, detail) of the solver-baseline row, per problem set."""
    row = next((r for r in rows if r.get("kind") == "solver_baseline"), None)
    if row is None:
        return []
    out = []
    for name, figures in row["sets"].items():
        this, then = min(figures["this"]), min(figures["baseline"])
        out.append((
            f"replayed {name} problems (active_set, warm) / the same on {row['commit']}",
            this / then, SPEED_TARGET,
            f"{this:.1f} µs vs {then:.1f} µs: the best median of {row['pairs']} alternating "
            f"runs each (fresh processes; a problem's time its fastest of {row['rounds']} "
            "rounds)"))
        out.append((
            f"replayed {name} problems: level violations against {row['commit']} (largest "
            "difference, relative to max(1, norm))",
            figures["violation_difference"], VIOLATION_TARGET,
            "every level of every solve of the first run of each side"))
    return out
