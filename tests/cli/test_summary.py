"""summary: the ZMP-outside distance against closed forms on a hand-made log, forces,
phase goals, the table."""

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from dynstack.log import Log
from dynstack.summary import (convex_hull_2d, format_table, signed_distance, summarize,
                              zmp_distances)


def rectangle(x0, x1, y0, y1, z=0.0):
    return np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])


LEFT = rectangle(-0.05, 0.05, 0.05, 0.15)
RIGHT = rectangle(-0.05, 0.05, -0.15, -0.05)
HAND = rectangle(0.4, 0.45, 0.2, 0.25, z=0.9)  # on a table: not a ground contact
NAN4 = np.full((4, 3), np.nan)

# (left active, right active, hand active, ZMP xy, expected signed distance m or None = N/A)
CYCLES = [
    (True, True, False, (0.0, 0.0), -0.05),             # centre of the hull: 5 cm from x = ±0.05
    (True, True, False, (0.08, 0.0), 0.03),             # 3 cm in front of the front edge
    (True, True, False, (0.08, 0.19), math.hypot(0.03, 0.04)),  # off the corner: 5 cm
    (True, False, False, (0.0, 0.01), 0.04),            # single support: 4 cm off the left foot
    (True, True, True, (5.0, 5.0), None),               # hand on the table: ZMP undefined
    (True, True, False, (0.05, 0.1), 0.0),              # on the edge
]


def hand_made_log(cycles=CYCLES, forces=None) -> Log:
    log = Log({"scenario": "test", "formulation": "red", "solver": "active_set", "dt": 0.01,
               "mass": 10.0, "phases": [
                   {"name": "first", "start": 0.0, "end": 0.03, "goals": {"hand": 0.01}},
                   {"name": "second", "start": 0.03, "end": 0.06, "goals": {"hand": 0.01}},
                   {"name": "third", "start": 0.06, "end": 1.0, "goals": {"hand": 0.01}}]})
    for i, (left, right, hand, zmp, _) in enumerate(cycles):
        row = {"t": 0.01 * i, "q": np.zeros(3), "v": np.zeros(2), "qdd": np.zeros(2),
               "tau": np.zeros(1),
               "com": np.zeros(3), "zmp": np.array([zmp[0], zmp[1], 0.0]),
               "formulation_time": 1e-4 * (i + 1), "solver_time": 2e-4, "iterations": 1,
               "status": "OPTIMAL" if i else "ITERATION_LIMIT", "phase": "p",
               # the hand task error: 0.02 at the end of phase 1 (fail), 0.001 at the end of phase 2
               "error/hand": np.array([0.02 if i < 3 else 0.001, 0.0])}
        contacts = (("left", left, LEFT), ("right", right, RIGHT), ("hand", hand, HAND))
        for name, active, points in contacts:
            if active:
                row[f"support/{name}"] = points
                row[f"force/{name}"] = (np.tile([0.0, 0.0, 10.0], (4, 1)) if forces is None
                                        else forces[i][name])
        log.append(**row)
    return log.finish()


def test_zmp_signed_distance_closed_form():
    distances = zmp_distances(hand_made_log())
    for distance, cycle in zip(distances, CYCLES):
        expected = cycle[-1]
        if expected is None:
            assert np.isnan(distance)
        else:
            assert distance == pytest.approx(expected, abs=1e-12)


def test_summary_zmp_outside_and_na():
    summary = summarize(hand_made_log())
    assert summary["zmp_outside_mm"] == pytest.approx(50.0, abs=1e-9)
    assert summary["zmp_na_cycles"] == 1 and summary["zmp_defined_cycles"] == 5


def test_summary_zmp_inside_is_zero_outside():
    inside = [(True, True, False, (0.01 * i, 0.0), None) for i in range(3)]
    assert summarize(hand_made_log(inside))["zmp_outside_mm"] == 0.0


def test_summary_forces_timings_statuses_goals():
    forces = [{"left": np.tile([3.0, 4.0, 10.0], (4, 1)),
               "right": np.tile([0.0, 0.0, -1.0], (4, 1)),
               "hand": np.tile([0.0, 0.0, 2.0], (4, 1))} for _ in CYCLES]
    summary = summarize(hand_made_log(forces=forces))
    assert summary["min_normal_force"] == -1.0
    assert summary["max_contact_force"] == pytest.approx(4 * math.sqrt(9 + 16 + 100))
    assert summary["formulation_us_median"] == pytest.approx(350.0)
    assert summary["solver_us_p90"] == pytest.approx(200.0)
    assert summary["statuses"] == {"ITERATION_LIMIT": 1, "OPTIMAL": 5}
    assert not summary["nan"]
    goals = {g["phase"]: g for g in summary["goals"]}
    assert goals["first"]["passed"] is False and goals["first"]["error"] == pytest.approx(0.02)
    assert goals["second"]["passed"] is True
    assert goals["third"]["passed"] is None  # the run stopped before the end of the phase
    table = format_table([summary])
    assert "goal failed" in table and "'first'" in table
    assert "1/2 (+1 n/r)" in table


def test_nan_in_state_is_reported():
    log = hand_made_log()
    log.columns["qdd"][2, 0] = np.nan
    summary = summarize(log)
    assert summary["nan"] and summary["nan_columns"] == ["qdd"]
    assert "yes" in format_table([summary]).splitlines()[2]


def test_hull_matches_scipy():
    rng = np.random.default_rng(3)
    for _ in range(20):
        points = rng.normal(size=(12, 2))
        hull = convex_hull_2d(points)
        reference = ConvexHull(points)
        assert len(hull) == len(reference.vertices)
        x, y = hull[:, 0], hull[:, 1]
        area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
        assert area == pytest.approx(reference.volume)  # positive: counter-clockwise


def test_degenerate_polygons():
    segment = convex_hull_2d([[0, 0], [1, 0], [0.5, 0]])
    assert len(segment) == 2
    assert signed_distance([0.5, 0.2], segment) == pytest.approx(0.2)
    assert signed_distance([2.0, 0.0], convex_hull_2d([[1, 0]])) == pytest.approx(1.0)


def test_torques_above_the_effort_limits_are_counted_and_reported():
    log = hand_made_log()
    log.meta["effort_limit"] = [2.0]
    log.columns["tau"][:, 0] = [0.0, 1.0, -2.0, 2.5, -6.0, 1.9]  # 2.5 and 6 are above 2
    summary = summarize(log)
    assert summary["effort_ratio_max"] == pytest.approx(3.0)
    assert summary["effort_exceeded_cycles"] == 2
    table = format_table([summary])
    assert "3.00" in table.splitlines()[2]
    assert "effort exceeded: test/red on 2/6 cycles, up to 3 × the effort limit" in table


def test_effort_limits_absent_or_unspecified_give_no_excess():
    log = hand_made_log()
    log.columns["tau"][:, 0] = 1e6
    assert summarize(log)["effort_exceeded_cycles"] == 0  # no limits in meta
    assert np.isnan(summarize(log)["effort_ratio_max"])
    log.meta["effort_limit"] = [None]  # the URDF gives none: unbounded
    summary = summarize(log)
    assert summary["effort_exceeded_cycles"] == 0 and summary["effort_ratio_max"] == 0.0
    assert "effort exceeded" not in format_table([summary])
