"""Validation of the input: ValueError naming the level and the row."""

import numpy as np
import pytest

from dynstack import hqp
from dynstack.hqp import Level, solve


def good(n=3, m=2, name="task"):
    return Level(np.ones((m, n)), -np.ones(m), np.ones(m), name=name)


@pytest.mark.parametrize("solver", ["active_set", "daqp", "cascade"])
def test_empty_level_list(solver):
    with pytest.raises(ValueError, match="empty"):
        solve([], solver=solver)


def test_nan_in_A_names_level_and_row():
    A = np.ones((3, 2))
    A[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"level 1 \('hands'\) row 2"):
        solve([good(2), Level(A, np.zeros(3), np.zeros(3), name="hands")])


def test_inf_in_A():
    A = np.ones((2, 3))
    A[0, 0] = np.inf
    with pytest.raises(ValueError, match="level 0 row 0"):
        solve([Level(A, np.zeros(2), np.zeros(2))])


def test_lower_above_upper():
    with pytest.raises(ValueError, match=r"level 0 \('contact'\) row 1: lower \(2.0\) > upper"):
        solve([Level(np.eye(2), [0.0, 2.0], [1.0, 1.0], name="contact")])


def test_column_counts_differ():
    with pytest.raises(ValueError, match=r"level 1 \('x'\): A has 4 columns, expected 3"):
        solve([good(3), good(4, name="x")])


def test_bound_shape():
    with pytest.raises(ValueError, match="expected \\(2,\\)"):
        solve([Level(np.eye(2), [0.0], [1.0, 1.0])])


def test_nan_bound_and_empty_interval():
    with pytest.raises(ValueError, match="row 0: upper is NaN"):
        solve([Level(np.eye(2), [0.0, 0.0], [np.nan, 1.0])])
    with pytest.raises(ValueError, match="row 1: bounds"):
        solve([Level(np.eye(2), [0.0, np.inf], [1.0, np.inf])])


def test_unknown_solver():
    with pytest.raises(ValueError, match="unknown"):
        solve([good()], solver="magic")


def test_solve_stacked_matches_solve_and_names_bad_rows():
    rng = np.random.default_rng(3)
    levels = [
        Level(rng.normal(size=(3, 5)), -np.ones(3), np.ones(3), name="box"),
        Level(rng.normal(size=(4, 5)), np.zeros(4), np.zeros(4), name="target"),
    ]
    A = np.vstack([level.A for level in levels])
    lower = np.concatenate([level.lower for level in levels])
    upper = np.concatenate([level.upper for level in levels])
    stacked = hqp.solve_stacked(A, lower, upper, [0, 3, 7], ("box", "target"))
    reference = hqp.solve(levels)
    np.testing.assert_allclose(stacked.x, reference.x, atol=1e-12)
    for w_stacked, w_reference in zip(stacked.violations, reference.violations):
        np.testing.assert_allclose(w_stacked, w_reference, atol=1e-12)
    A[5, 2] = np.nan
    with pytest.raises(ValueError, match=r"level 1 \('target'\) row 2"):
        hqp.solve_stacked(A, lower, upper, [0, 3, 7], ("box", "target"))
    with pytest.raises(ValueError, match="do not split"):
        hqp.solve_stacked(A, lower, upper, [0, 3, 8], ("box", "target"))
