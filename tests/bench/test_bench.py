"""The benchmark machinery on tiny runs: JSON schema, finite positive figures, replay
agreement between backends, and the TSID and PlaCo runners when their venvs exist."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from dynstack.bench import backends, placo_env, tsid_env
from dynstack.bench.run import main

TINY = {
    "paper_cycles": {"waist": 20},
    "paper_solvers": ("active_set",),
    "backend_captures": [("waist", [(30, 2), (40, 2)])],
    "growth_cycles": 3,
    "growth_formulations": ("red",),
    "growth_levels": False,
    "growth_contacts": False,
    "one_cycle_cycles": 5,
    "one_cycle_pairs": 1,
    "one_cycle_baseline": False,
    "task_cost_cycles": 5,
}
ROW_KEYS = {
    "scenario",
    "robot",
    "formulation",
    "solver",
    "warm",
    "cycles",
    "formulation_us",
    "solver_us",
    "cycle_us",
    "iterations",
    "max_task_error",
}
STAT_KEYS = {"median", "p90"}


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    path = tmp_path_factory.mktemp("bench") / "bench.json"
    main(json_path=path, config=TINY, create_tsid_venv=False, log=lambda *a: None)
    return json.loads(path.read_text())


def test_machine_description(result):
    machine = result["machine"]
    assert {"cpu", "cores", "blas_threads", "date"} <= set(machine)
    assert machine["blas_threads"] == 1
    assert machine["cores"] >= 1 and machine["cpu"]


def test_rows_have_the_schema_and_finite_positive_times(result):
    cases = result["cases"]
    paper = [r for r in cases if r["kind"] == "paper"]
    assert {(r["scenario"], r["formulation"]) for r in paper} == {
        ("waist", "pinv"),
        ("waist", "hqp"),
        ("waist", "red"),
    }
    assert [r["weighting"] for r in paper if r["formulation"] == "pinv"] == ["paper"]  # eq. (14)
    assert any(r["kind"] == "backend_replay" for r in cases)
    assert any(r["kind"] == "growth" for r in cases)
    for row in cases:
        if row["kind"] == "paired_tsid":  # the pairs of runs behind the TSID goals
            assert len(row["runs"]["red"]) == len(row["runs"]["tsid"]) > 0
            continue
        if row["kind"] == "paired_placo":  # the pairs of runs behind the PlaCo goals
            assert len(row["runs"]["red"]) == len(row["runs"]["placo"]) > 0
            continue
        if row["kind"] == "task_cost":  # one more level on the five-level stack
            assert all(0 < value for value in (*row["rows_us"], *row["cycle_us"]))
            assert row["cycle_us"][0] > row["rows_us"][0]
            continue
        if row["kind"] == "user_task":  # fresh runs of a stack with a user's task
            assert set(row["best"]) == {"builtin", "subclass", "scratch"}
            assert all(0 < best["median_us"] <= best["p90_us"] for best in row["best"].values())
            continue
        assert "error" not in row, row.get("error")
        assert ROW_KEYS <= set(row), ROW_KEYS - set(row)
        assert row["cycles"] > 0
        for key in ("solver_us", "cycle_us"):
            assert STAT_KEYS <= set(row[key])
            assert all(math.isfinite(row[key][k]) and row[key][k] > 0 for k in STAT_KEYS), row
        assert all(
            math.isfinite(row["formulation_us"][k]) and row["formulation_us"][k] >= 0
            for k in STAT_KEYS
        )
        if row["formulation"] not in ("tsid", "placo"):  # the peers report no iterations
            assert all(math.isfinite(row["iterations"][k]) for k in STAT_KEYS)
        assert all(
            math.isfinite(row["max_task_error"][k]) and row["max_task_error"][k] >= 0
            for k in STAT_KEYS
        )
    for row in paper:
        assert row["cycles"] == 20


def test_the_red_cycle_is_also_timed_alone_on_the_same_states(result):
    """The waist RED row carries the replay of its states back to back (the controller
    alone), with as many cycles as the loop's figures."""
    red = next(r for r in result["cases"] if r["kind"] == "paper"
               and (r["formulation"], r["solver"]) == ("red", "active_set"))
    replayed = red["replayed"]
    assert replayed["cycles"] == red["cycles"] == 20
    for key in ("formulation_us", "solver_us", "cycle_us"):
        assert all(math.isfinite(replayed[key][k]) and replayed[key][k] > 0 for k in STAT_KEYS)


def test_the_peers_damping_level_has_dynstacks_gains_joint_by_joint():
    """The waist stack's damping level pulls the trunk and neck to q_ref (kp 25) and only
    damps the other joints: the peers' posture task gets the same gains per joint."""
    from dynstack.bench.tsid_compare import make_input
    from dynstack.scenarios import make

    spec = make_input(3)
    posture = next(t for t in spec["tasks"] if t["kind"] == "posture")
    damping = make("waist", robot="talos").controller.stack["damping"].tasks[0]
    np.testing.assert_array_equal(posture["kp"], damping.kp)
    np.testing.assert_array_equal(posture["kd"], damping.kd)
    assert len(set(posture["kp"])) == 2  # not one gain for every joint


def test_a_fresh_process_runs_the_case_and_reports_its_cycles():
    """The paired runs' RED side: run_case in a process of its own, its stats as JSON."""
    from dynstack.bench.fresh_run import run_in_fresh_process

    out = run_in_fresh_process("waist", "red", "active_set", 5, replay=True)
    assert out["cycles"] == 5
    for key in ("cycle_us", "replayed_cycle_us"):
        assert all(math.isfinite(out[key][k]) and out[key][k] > 0 for k in STAT_KEYS)


def test_a_run_without_a_level_drops_it_from_the_stack_and_the_log():
    """The waist baseline's runs of this code: run_case without the levels the baseline
    lacks runs the rest of the stack."""
    from dynstack.bench.paper import run_case

    _, full = run_case("waist", "red", "active_set", 2, warmup=0)
    _, reduced = run_case("waist", "red", "active_set", 2, warmup=0,
                          without_levels=("torque_limits",))
    assert "violation/torque_limits" in full.keys()
    assert "violation/torque_limits" not in reduced.keys()
    assert "violation/joint_limits" in reduced.keys()


def test_a_fresh_run_refuses_an_unknown_option():
    from dynstack.bench.fresh_run import main

    with pytest.raises(SystemExit, match="unknown argument 'without-torque_limits'"):
        main(["waist", "red", "active_set", "2", "without-torque_limits"])


def test_ratios_and_goals_are_reported(result):
    entry = next(e for e in result["ratios"] if e["scenario"] == "waist")
    assert entry["red_solver_over_hqp_solver"] > 0
    assert entry["hqp_solver_over_pinv_solver"] > 0
    names = [g["goal"] for g in result["goals"]]
    assert any("RED solver / explicit-HQP solver" in n for n in names)
    assert any("warm / cold" in n for n in names)
    assert any("user's task (subclass)" in n for n in names)
    assert any("user's task (scratch)" in n for n in names)
    for goal in result["goals"]:
        assert goal["met"] in (True, False, None)


def test_the_report_shows_the_peers_or_why_not(result, tmp_path):
    """Section 3 of the markdown holds PlaCo's row and its paired runs when the PlaCo venv
    ran, else the reason it did not."""
    from dynstack.bench.report import markdown

    text = markdown(result, {}, tmp_path)
    section = text.split("## 3. TSID and PlaCo on the same stack")[1].split("## 4.")[0]
    if result["placo"]["ran"]:
        assert "| placo | same_stack |" in section
        assert "RED (active_set) and PlaCo side by side, in the loop" in section
        names = [g["goal"] for g in result["goals"]]
        assert "RED cycle median / PlaCo cycle median (waist stack)" in names
    else:
        assert f"PlaCo was not run: {result['placo']['reason']}" in section


@pytest.fixture(scope="module")
def red_problems():
    return backends.capture("waist", "red", cycles=6, skip=40)


def test_capture_keeps_the_level_lists(red_problems):
    assert len(red_problems) == 6
    assert all(len(levels) == len(red_problems[0]) for levels in red_problems)
    assert red_problems[0][0].A.shape[1] == red_problems[-1][0].A.shape[1]


def test_windows_of_one_run_are_the_cycles_of_single_captures(red_problems):
    """Overlapping windows, one of them the red_problems window (cycles 40..45)."""
    first, second = backends.capture_windows("waist", "red", [(38, 4), (40, 6)])
    assert len(first) == 4 and len(second) == 6
    for captured, alone in zip(second, red_problems):
        for level, expected in zip(captured, alone):
            np.testing.assert_array_equal(level.A, expected.A)
            np.testing.assert_array_equal(level.lower, expected.lower)
    np.testing.assert_array_equal(first[2][0].A, second[0][0].A)  # cycle 40 in both


def test_active_set_replays_agree_with_the_cascade(red_problems):
    reference = backends.replay(red_problems, "cascade", False)
    for warm in (False, True):
        replay = backends.replay(red_problems, "active_set", warm)
        assert backends.agreement(replay, reference)["max_abs"] < 1e-6


def test_replay_in_rounds_is_each_variant_replayed_alone(red_problems):
    """In rounds, each variant gives the iterations, statuses and violations of its replay
    alone (its own warm-start chain, restarted at the window starts); one time per
    problem, the fastest round."""
    variants = [("active_set", False), ("active_set", True), ("daqp", False)]
    together = backends.replay_in_rounds(red_problems, variants, starts={0, 3}, rounds=2)
    for solver, warm in variants:
        alone = backends.replay(red_problems, solver, warm, starts={0, 3})
        result = together[solver, warm]
        np.testing.assert_array_equal(result["iterations"], alone["iterations"])
        assert result["statuses"] == alone["statuses"]
        np.testing.assert_allclose(result["violations"], alone["violations"], atol=1e-12)
        assert result["solver_us"].shape == (len(red_problems),)
        assert np.all(np.isfinite(result["solver_us"])) and np.all(result["solver_us"] > 0)


def test_daqp_agrees_on_comparable_levels(red_problems):
    """daqp minimises a row-normalised violation: it must agree where the level is met
    by both answers or its rows have equal norms."""
    active = backends.replay(red_problems, "active_set", False)
    daqp = backends.replay(red_problems, "daqp", False)
    agreement = backends.agreement(active, daqp, red_problems)
    assert agreement["levels_compared"] > 0
    assert agreement["max_abs"] < 1e-4


def test_equal_norm_rows():
    from dynstack.hqp import Level

    equal = Level(np.array([[1.0, 0.0], [0.0, 2.0]]) / [[1.0], [2.0]], np.zeros(2), np.zeros(2))
    unequal = Level(np.array([[1.0, 0.0], [0.0, 2.0]]), np.zeros(2), np.zeros(2))
    assert backends.equal_norm_rows([equal])
    assert not backends.equal_norm_rows([unequal])


TSID_PYTHON = tsid_env.VENV.python()


@pytest.mark.skipif(
    not tsid_env.VENV.works(TSID_PYTHON), reason=".venv-tsid is missing (made by `dynstack bench`)"
)
def test_tsid_runner_tracks_the_waist_stack():
    from dynstack.bench.tsid_compare import make_input, run_tsid, tsid_row

    output = run_tsid(TSID_PYTHON, make_input(30))
    assert output["cycles"] == 30
    row = tsid_row(output, warmup=5)
    assert row["formulation"] == "tsid" and row["ok"]
    assert row["cycle_us"]["median"] > 0 and row["solver_us"]["median"] > 0
    assert {"right_hand_reach", "left_hand_reach", "com", "waist"} <= set(row["task_errors"])
    assert row["max_task_error"]["max"] < 0.02  # the hands, COM and waist start on their references
    assert row["replayed_cycle_us"] is None  # no replay unless asked


@pytest.mark.skipif(
    not tsid_env.VENV.works(TSID_PYTHON), reason=".venv-tsid is missing (made by `dynstack bench`)"
)
def test_tsid_replay_steps_the_runs_states_to_the_same_accelerations():
    """The controller alone: a fresh TSID formulation on the run's states gives the run's
    q̈ (the same work), across the switch of the hand tasks to their hold placements."""
    from dynstack.bench.tsid_compare import make_input, run_tsid, tsid_row

    spec = make_input(40)
    spec["hold"]["time"] = 0.02  # the hold switch inside the 40 cycles
    spec["replay"] = True
    output = run_tsid(TSID_PYTHON, spec)
    assert len(output["replayed_cycle_us"]) == output["cycles"] == 40
    assert output["replay_qdd_difference"] < 1e-9
    row = tsid_row(output, warmup=5)
    assert row["replayed_cycle_us"]["median"] > 0


PLACO_PYTHON = placo_env.VENV.python()


@pytest.mark.skipif(
    not placo_env.VENV.works(PLACO_PYTHON), reason=".venv-placo is missing (made by `dynstack bench`)"
)
def test_placo_runner_tracks_the_waist_stack():
    """PlaCo on the TSID runner's input: every cycle solved, the tasks on their references,
    and its replay (the controller alone) doing the run's work, across the hold switch."""
    from dynstack.bench.placo_compare import make_placo_input, placo_row, run_placo

    spec = make_placo_input(40)
    spec["hold"]["time"] = 0.02  # the hold switch inside the 40 cycles
    spec["replay"] = True
    output = run_placo(PLACO_PYTHON, spec)
    assert output["cycles"] == 40
    row = placo_row(output, warmup=5)
    assert row["formulation"] == "placo" and row["ok"]
    assert row["cycle_us"]["median"] > 0 and row["solver_us"]["median"] > 0
    assert {"right_hand_reach", "left_hand_reach", "right_hand", "left_hand", "com",
            "waist"} <= set(row["task_errors"])
    assert row["max_task_error"]["max"] < 0.02  # the hands, COM and waist start on their references
    assert output["settings"]["torque_cost"] == pytest.approx(1e-5)  # not PlaCo's 1e-3
    assert len(output["replayed_cycle_us"]) == 40
    assert output["replay_qdd_difference"] < 1e-9


@pytest.mark.skipif(
    not placo_env.VENV.works(PLACO_PYTHON), reason=".venv-placo is missing (made by `dynstack bench`)"
)
def test_placo_bounds_the_torques_as_the_other_stacks():
    """The same stack as dynstack's and TSID's: |τ| within the efforts, two inequality rows
    per actuated joint more than without them."""
    from dynstack.bench.placo_compare import make_placo_input, run_placo

    spec = make_placo_input(3)
    bounded = run_placo(PLACO_PYTHON, spec)
    na = len(spec["effort_limit"])
    spec["effort_limit"] = None
    free = run_placo(PLACO_PYTHON, spec)
    assert bounded["n_in"] == free["n_in"] + 2 * na
    assert bounded["statuses"] == free["statuses"] == {"0": 3}


def test_placo_goals_compare_the_best_of_the_paired_runs():
    """With paired RED / PlaCo runs, the RED/PlaCo goals are the ratios of each one's best
    median; without them, of the first runs."""
    from dynstack.bench.run import goals

    def run(median, p90):
        return {"median": median, "p90": p90}

    paired = {"kind": "paired_placo", "cycles": 100,
              "runs": {"red": [run(250.0, 400.0), run(230.0, 380.0)],
                       "placo": [run(600.0, 900.0), run(500.0, 800.0)]},
              "best": {"red": run(230.0, 380.0), "placo": run(500.0, 800.0)},
              "best_alone": {"red": run(110.0, 150.0), "placo": run(400.0, 600.0)}}
    first_runs = [
        {"kind": "paper", "scenario": "waist", "formulation": "red", "solver": "active_set",
         "cycle_us": run(250.0, 400.0)},
        {"kind": "placo", "formulation": "placo", "variant": "same_stack",
         "cycle_us": run(1000.0, 1500.0)},
    ]
    by_name = {g["goal"]: g for g in goals(first_runs + [paired], [])}
    median = by_name["RED cycle median / PlaCo cycle median (waist stack)"]
    assert median["value"] == pytest.approx(230.0 / 500.0) and median["met"] is True
    alone = by_name["RED cycle median / PlaCo cycle median, the controllers alone (waist stack)"]
    assert alone["value"] == pytest.approx(110.0 / 400.0) and alone["met"] is True
    assert "loaded" not in median["detail"]
    without = {g["goal"]: g for g in goals(first_runs, [])}
    assert without["RED cycle median / PlaCo cycle median (waist stack)"]["value"] == 0.25
    loaded = dict(paired, runs={"red": paired["runs"]["red"],
                                "placo": [run(500.0, 800.0), run(700.0, 900.0)]})
    flagged = {g["goal"]: g for g in goals(first_runs + [loaded], [])}
    assert "PlaCo's medians spread 500–700 µs: the host was loaded" in flagged[
        "RED cycle median / PlaCo cycle median (waist stack)"]["detail"]


def test_where_cold_iterates_keeps_only_the_iterating_problems():
    from dynstack.bench.backends import where_cold_iterates

    cold = {"iterations": np.array([0.0, 3.0, 0.0, 5.0]), "solver_us": np.array([10.0, 40.0, 12.0, 60.0])}
    warm = {"iterations": np.array([0.0, 0.0, 1.0, 1.0]), "solver_us": np.array([11.0, 15.0, 13.0, 25.0])}
    subset = where_cold_iterates(cold, warm)
    assert subset["problems"] == 2
    assert subset["cold_us"] == 50.0 and subset["warm_us"] == 20.0
    assert subset["cold_iterations"] == 4.0 and subset["warm_iterations"] == 0.5
    assert where_cold_iterates({"iterations": np.zeros(2), "solver_us": np.ones(2)}, warm) == {"problems": 0}


def test_active_set_over_daqp_goal_per_scenario():
    from dynstack.bench.run import goals

    def replay_row(scenario, solver, warm, median):
        return {"kind": "backend_replay", "scenario": scenario, "formulation": "red",
                "solver": solver, "warm": warm, "solver_us": {"median": median, "p90": median}}

    rows = [replay_row("waist", "active_set", True, 40.0), replay_row("waist", "daqp", False, 80.0),
            replay_row("lotus", "active_set", True, 45.0), replay_row("lotus", "daqp", False, 60.0)]
    by_name = {g["goal"]: g for g in goals(rows, [])}
    waist = by_name["active_set (warm) / daqp on the RED problems (waist)"]
    lotus = by_name["active_set (warm) / daqp on the RED problems (lotus)"]
    assert waist["value"] == pytest.approx(0.5) and waist["met"] is True
    assert lotus["value"] == pytest.approx(0.75) and lotus["met"] is False


def test_tsid_goals_compare_the_best_of_the_paired_runs():
    """With paired runs, the RED/TSID goals are the ratios of each one's best median and
    p90 (not of the first runs, minutes apart)."""
    from dynstack.bench.run import goals

    def run(median, p90):
        return {"median": median, "p90": p90}

    paired = {"kind": "paired_tsid", "cycles": 100,
              "runs": {"red": [run(250.0, 400.0), run(230.0, 380.0)],
                       "tsid": [run(300.0, 500.0), run(240.0, 450.0)]},
              "best": {"red": run(230.0, 380.0), "tsid": run(240.0, 450.0)},
              "best_alone": {"red": run(110.0, 150.0), "tsid": run(200.0, 300.0)}}
    first_runs = [
        {"kind": "paper", "scenario": "waist", "formulation": "red", "solver": "active_set",
         "cycle_us": run(250.0, 400.0)},
        {"kind": "tsid", "formulation": "tsid", "variant": "same_stack",
         "cycle_us": run(500.0, 900.0)},
    ]
    by_name = {g["goal"]: g for g in goals(first_runs + [paired], [])}
    median = by_name["RED cycle median / TSID cycle median (waist stack)"]
    p90 = by_name["RED cycle p90 / TSID cycle p90 (waist stack)"]
    assert median["value"] == pytest.approx(230.0 / 240.0) and median["met"] is False
    assert p90["value"] == pytest.approx(380.0 / 450.0) and p90["met"] is True
    alone = by_name["RED cycle median / TSID cycle median, the controllers alone (waist stack)"]
    assert alone["value"] == pytest.approx(110.0 / 200.0) and alone["met"] is True
    absolute = by_name["RED cycle median in the closed loop (waist stack), µs"]
    assert absolute["value"] == 230.0 and absolute["met"] is False  # the best RED median
    assert "loaded" not in median["detail"]  # 240–300 µs: within the spread allowed
    without = {g["goal"]: g for g in goals(first_runs, [])}
    assert without["RED cycle median / TSID cycle median (waist stack)"]["value"] == 0.5
    loaded = dict(paired, runs={"red": paired["runs"]["red"],
                                "tsid": [run(389.0, 700.0), run(489.0, 800.0)]})
    flagged = {g["goal"]: g for g in goals(first_runs + [loaded], [])}
    assert "389–489 µs: the host was loaded" in flagged[
        "RED cycle median / TSID cycle median (waist stack)"]["detail"]
