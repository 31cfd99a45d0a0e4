"""Experiment B (standing lotus, paper Sec. IV-B): the first 2 s, through the lift-off.

The horizon covers the COM shift over the left foot and the start of single support
(the right sole contact replaced by the foot task at ``LotusScenario.lift_time``).
"""

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from dynstack.scenarios import make
from dynstack.summary import EFFORT_TOLERANCE, summarize

HORIZON = 2.0  # s, past the lift-off at SHIFT_TIME = 1.5 s
DT = 2e-3  # s
ZMP_TOLERANCE = 1e-3  # m outside the support polygon


def distance_outside(point, polygon_points) -> float:
    """Distance from a 2D point to the convex hull of ``polygon_points``, 0 inside."""
    hull = polygon_points[ConvexHull(polygon_points).vertices]  # counter-clockwise
    edges = np.roll(hull, -1, axis=0) - hull
    offsets = point - hull
    if (edges[:, 0] * offsets[:, 1] - edges[:, 1] * offsets[:, 0] >= 0).all():
        return 0.0
    s = np.clip((offsets * edges).sum(axis=1) / (edges * edges).sum(axis=1), 0.0, 1.0)
    return float(np.linalg.norm(offsets - s[:, None] * edges, axis=1).min())


def test_distance_outside():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert distance_outside(np.array([0.5, 0.5]), square) == 0.0
    assert distance_outside(np.array([1.5, 0.5]), square) == pytest.approx(0.5)
    assert distance_outside(np.array([2.0, 2.0]), square) == pytest.approx(np.sqrt(2.0))


#: (robot, formulation): both formulations on Talos, RED on two other humanoids whose
#: distances the scenario measures on them (body.py)
RUNS = [("talos", "red"), ("talos", "hqp"), ("g1", "red"), ("romeo", "red")]


@pytest.fixture(scope="module", params=RUNS, ids=["-".join(run) for run in RUNS])
def run(request):
    robot, formulation = request.param
    scenario = make("lotus", robot=robot, formulation=formulation, dt=DT, duration=HORIZON)
    return scenario, scenario.run()


def test_no_nan_and_solver_ok(run):
    _, log = run
    for key in ("q", "v", "qdd", "tau", "zmp"):
        assert np.isfinite(log[key]).all(), key
    assert set(log["status"]) == {"OPTIMAL"}


def test_contact_set_changes_at_lift_off(run):
    scenario, log = run
    before = log["t"] < scenario.lift_time - 1e-9
    assert before.any() and (~before).any()
    right = log["force/right_sole"]
    assert np.isfinite(right[before]).all()
    assert np.isnan(right[~before]).all()
    assert np.isfinite(log["force/left_sole"]).all()
    assert "right_foot" in [level.name for level in scenario.controller.stack]


def test_normal_forces_nonnegative(run):
    _, log = run
    for name in ("left_sole", "right_sole"):
        normal = log[f"force/{name}"][..., 2]
        assert np.nanmin(normal) >= -1e-6, name


def test_zmp_inside_active_support_polygon(run):
    _, log = run
    worst = 0.0
    for i in range(log["t"].shape[0]):
        supports = [log[f"support/{name}"][i][:, :2] for name in ("left_sole", "right_sole")]
        polygon = np.vstack([points for points in supports if np.isfinite(points).all()])
        worst = max(worst, distance_outside(log["zmp"][i][:2], polygon))
    assert worst <= ZMP_TOLERANCE


def test_completed_phases_reach_their_goals(run):
    scenario, log = run
    t = log["t"]
    completed = [phase for phase in scenario.phases if phase.end <= HORIZON + 1e-9]
    assert [phase.name for phase in completed] == ["shift"]
    for phase in completed:
        last = np.searchsorted(t, phase.end - 1e-9) - 1
        for task, bound in phase.goals.items():
            assert np.linalg.norm(log[f"error/{task}"][last]) <= bound, (phase.name, task)


def test_torques_within_the_efforts(run):
    """The stack's first level bounds |τ| by the URDF efforts."""
    scenario, log = run
    assert scenario.controller.stack.names[0] == "torque_limits"
    summary = summarize(log)
    assert summary["effort_exceeded_cycles"] == 0
    assert summary["effort_ratio_max"] <= 1.0 + EFFORT_TOLERANCE


def test_pinv_runs_with_contacts_enforced():
    scenario = make("lotus", formulation="pinv", dt=DT, duration=HORIZON)
    log = scenario.run()
    assert "torque_limits" in summarize(log)["dropped_levels"]
    for key in ("q", "v", "qdd", "tau"):
        assert np.isfinite(log[key]).all(), key
    support = log["support/left_sole"]
    assert np.abs(support[-1] - support[0]).max() < 1e-6
