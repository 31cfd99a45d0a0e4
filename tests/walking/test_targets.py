"""The walk's targets on synthetic logs, against matplotlib's point-in-polygon test."""

import numpy as np
import pytest
from matplotlib.path import Path

from dynstack.log import Log
from dynstack.walking.targets import walk_targets

SQUARE = np.array([[0.1, 0.1, 0.0], [0.1, -0.1, 0.0], [-0.1, -0.1, 0.0], [-0.1, 0.1, 0.0]])


def synthetic_log(zmp_xy, slip=0.0, final_base=(1.0, 0.0), status="OPTIMAL", tau=0.5):
    log = Log({"walk": {"base_final": [1.0, 0.0]}, "effort_limit": [1.0, None], "dt": 1e-3})
    n = len(zmp_xy)
    for i, (x, y) in enumerate(zmp_xy):
        q = np.zeros(7)
        q[2] = 1.0
        if i == n - 1:
            q[:2] = final_base
        log.append(t=i * 1e-3, q=q, tau=np.array([tau, 100.0]), zmp=np.array([x, y, 0.0]),
                   status=status, **{"support/sole": SQUARE, "foot_slip/sole": slip})
    return log.finish()


def test_zmp_fraction_matches_a_point_in_polygon_test():
    rng = np.random.default_rng(3)
    zmp = rng.uniform(-0.12, 0.12, size=(600, 2))
    # away from the edges by more than the tolerance (ZMP_TOLERANCE, 1 mm)
    zmp = zmp[np.abs(np.abs(zmp).max(axis=1) - 0.1) > 2e-3][:400]
    targets = walk_targets(synthetic_log(zmp))
    inside = Path(SQUARE[:, :2]).contains_points(zmp)
    assert targets["zmp_inside"] == pytest.approx(inside.mean())
    assert targets["zmp_cycles"] == 400
    # 0.5 mm outside an edge counts as inside, 1.5 mm does not
    assert walk_targets(synthetic_log(np.array([[0.1005, 0.0]])))["zmp_inside"] == 1.0
    assert walk_targets(synthetic_log(np.array([[0.1015, 0.0]])))["zmp_inside"] == 0.0
    assert not targets["met"]  # about 70 % inside


def test_each_target_can_fail():
    inside = np.zeros((50, 2))
    assert walk_targets(synthetic_log(inside))["met"]
    for options in ({"slip": 6e-3}, {"final_base": (1.06, 0.0)}, {"status": "MAX_ITER"},
                    {"tau": 1.01}):
        targets = walk_targets(synthetic_log(inside, **options))
        assert not targets["met"], options
    assert walk_targets(synthetic_log(inside, tau=1.01))["effort_exceeded_cycles"] == 50
    assert walk_targets(synthetic_log(inside, final_base=(1.03, 0.04)))["base_error"] == (
        pytest.approx(0.05))


def test_not_a_walk():
    with pytest.raises(ValueError, match="walk"):
        walk_targets(Log({}).finish())
