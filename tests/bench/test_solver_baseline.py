"""The replay of saved problems (``dynstack.bench.replay_problems``) run as the bench runs
it, as a script in a fresh process: it gives the violations of the same problems solved
here, and the comparison of two replays' violations catches a difference."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from dynstack.bench import replay_problems
from dynstack.bench.solver_baseline import largest_violation_difference
from dynstack.hqp import Level, solve, validate_levels


def _problems(rng, count):
    """Consecutive two-level problems (an inequality level, then an equality level)."""
    base = rng.standard_normal((3, 6)), rng.standard_normal((4, 6))
    problems = []
    for _ in range(count):
        first = base[0] + 0.01 * rng.standard_normal((3, 6))
        second = base[1] + 0.01 * rng.standard_normal((4, 6))
        problems.append([Level(first, -np.ones(3) * 0.1, np.ones(3) * 0.1, "box"),
                         Level(second, np.ones(4), np.ones(4), "goal")])
    return problems


def test_the_script_replays_the_saved_problems_as_solved_here(tmp_path):
    rng = np.random.default_rng(3)
    sets = {"a/red": (_problems(rng, 6), {0, 3}), "b/hqp": (_problems(rng, 4), {0})}
    path = tmp_path / "problems.npz"
    replay_problems.save_problems(sets, path)
    loaded = replay_problems.load_problems(path)
    assert set(loaded) == set(sets) and loaded["a/red"][1] == {0, 3}
    script = Path(replay_problems.__file__)
    out = json.loads(subprocess.run([sys.executable, str(script), str(path), "--rounds", "2"],
                                    capture_output=True, text=True, check=True).stdout)
    for name, (problems, _) in sets.items():
        expected = [[float(np.linalg.norm(w)) for w in solve(levels, solver="cascade").violations]
                    for levels in problems]
        assert largest_violation_difference(out[name]["violations"], expected) < 1e-7
        assert 0 < out[name]["median_us"] <= out[name]["p90_us"]
        for saved, original in zip(loaded[name][0], problems):
            assert all(np.array_equal(a.A, b.A) and np.array_equal(a.upper, b.upper)
                       for a, b in zip(saved, original))
    validate_levels(loaded["b/hqp"][0][0])


def test_the_violation_difference_is_relative_above_one_and_absolute_below():
    assert largest_violation_difference([[2.0, 0.5]], [[2.0, 0.5]]) == 0.0
    assert np.isclose(largest_violation_difference([[4.4, 0.5]], [[4.0, 0.5]]), 0.1)
    assert np.isclose(largest_violation_difference([[2.0, 0.3]], [[2.0, 0.5]]), 0.2)
    assert largest_violation_difference([[1.0]], [[1.0, 0.0]]) == float("inf")
    assert largest_violation_difference([[1.0]], []) == float("inf")
