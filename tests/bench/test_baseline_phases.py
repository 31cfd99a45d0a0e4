"""The one-cycle section's phase note: each side's figures come from its run of the best
median, and only the phases both sides report are compared."""

from dynstack.bench.one_cycle import baseline_phases_note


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
