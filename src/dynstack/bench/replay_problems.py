"""Saved HQP problems, replayed with the ``active_set`` backend warm-started.

A script, not a test: it loads the problems :func:`save_problems` wrote (the level lists
that section 2 of the bench captured from the scenarios), replays each set with
``dynstack.bench.backends.replay_in_rounds`` (each problem's fastest of ``--rounds``
rounds, the warm start reset where a window of consecutive cycles begins) and prints, per
set, the median and p90 of the solve times (µs) and the per-level violation norms of
every solution, as JSON. It uses what dynstack has had since before the solver's split
(``hqp.Level``, ``replay_in_rounds``), so the same script times a frozen commit (set
PYTHONPATH to its ``src``): :mod:`dynstack.bench.solver_baseline` runs both alternately.

    python -m dynstack.bench.replay_problems problems.npz --rounds 5
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from dynstack.bench.backends import replay_in_rounds
from dynstack.hqp import Level


def save_problems(problem_sets: dict[str, tuple[list[list[Level]], set[int]]], path) -> None:
    """Write {name: (problems, the indices where a window starts)} to the npz ``path``."""
    arrays = {"names": np.array(list(problem_sets))}
    for j, (problems, starts) in enumerate(problem_sets.values()):
        arrays[f"{j}/starts"] = np.array(sorted(starts), dtype=np.int64)
        arrays[f"{j}/levels"] = np.array([len(levels) for levels in problems], dtype=np.int64)
        for i, levels in enumerate(problems):
            for k, level in enumerate(levels):
                for part in ("A", "lower", "upper"):
                    arrays[f"{j}/{i}/{k}/{part}"] = getattr(level, part)
    np.savez(path, **arrays)


def load_problems(path) -> dict[str, tuple[list[list[Level]], set[int]]]:
    """What :func:`save_problems` wrote to ``path``."""
    with np.load(path) as data:
        out = {}
        for j, name in enumerate(data["names"].tolist()):
            problems = [[Level(data[f"{j}/{i}/{k}/A"], data[f"{j}/{i}/{k}/lower"],
                               data[f"{j}/{i}/{k}/upper"], str(k)) for k in range(n_levels)]
                        for i, n_levels in enumerate(data[f"{j}/levels"].tolist())]
            out[name] = (problems, set(data[f"{j}/starts"].tolist()))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("problems")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    out = {}
    for name, (problems, starts) in load_problems(args.problems).items():
        result = replay_in_rounds(problems, [("active_set", True)], starts,
                                  rounds=args.rounds)["active_set", True]
        out[name] = {"median_us": float(np.median(result["solver_us"])),
                     "p90_us": float(np.percentile(result["solver_us"], 90)),
                     "violations": result["violations"]}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
