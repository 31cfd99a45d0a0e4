"""The one-cycle section's phase note: each side's figures come from its run of the best
median, and only the phases both sides report are compared."""

import pytest

from dynstack.bench.one_cycle import baseline_phases_note, one_cycle_goals


def _run(median, **phases):
    return {"median_us": median, "p90_us": median + 10.0, "phases_median_us": phases}


def test_the_phase_note_reads_each_sides_run_of_the_best_median():
    row = {"kind": "baseline", "commit": "abc1234", "runs": {
        "this": [_run(210.0, task_rows=40.0, solver=70.0), _run(200.0, task_rows=33.0, solver=66.0)],
        "baseline": [_run(170.0, task_rows=11.0, solver=60.0, extra=1.0),
                     _run(180.0, task_rows=14.0, solver=63.0, extra=2.0)]}}
    note = baseline_phases_note([{"kind": "user_task"}, row])
    assert "this code / abc1234" in note
    assert note.endswith("task_rows 33 / 11, solver 66 / 60.")


def test_no_note_without_a_baseline_row():
    assert baseline_phases_note([{"kind": "user_task"}]) is None


def test_the_waist_goal_divides_the_best_medians_and_names_the_removed_levels():
    row = {"kind": "waist_baseline", "commit": "abc1234", "cycles": 3000,
           "without": ["torque_limits"],
           "runs": {"this": [{}, {}], "baseline": [{}, {}]},
           "best": {"this": {"median_us": 230.0, "p90_us": 260.0},
                    "baseline": {"median_us": 200.0, "p90_us": 240.0}}}
    (goal, value, target, detail), = one_cycle_goals([row])
    assert goal.startswith("waist stack's cycle median / the same on abc1234")
    assert value == pytest.approx(1.15) and target == 1.10
    assert "without torque_limits" in detail and "230 µs vs 200 µs" in detail


def test_paired_runs_alternate_the_sides_and_log_each_pair():
    from dynstack.bench.one_cycle import BASELINE_COMMIT, _paired_runs

    order, logged = [], []

    def run(side):
        order.append(side)
        return {"median_us": 100.0 + len(order), "p90_us": 0.0}

    runs = _paired_runs("some stack", 2, run, logged.append)
    assert order == ["this", "baseline", "this", "baseline"]
    assert [r["median_us"] for r in runs["this"]] == [101.0, 103.0]
    assert logged == [f"  some stack cycle medians per pair, this / {BASELINE_COMMIT} (µs): "
                      "101 / 102, 103 / 104"]
