"""TaskRows validation (pure numpy, no robot)."""

from __future__ import annotations

import numpy as np
import pytest

from dynstack.tasks import TaskRows


def test_valid_rows():
    rows = TaskRows(E_qdd=np.eye(3), lower=[0, 1, 2], upper=[0, 1, 2])
    assert rows.n_rows == 3 and rows.is_equality
    rows.check(nv=3, na=0)
    inequality = TaskRows(
        E_tau=np.ones((1, 2)), E_f={"c": np.ones((1, 6))}, lower=[-np.inf], upper=[1.0]
    )
    assert not inequality.is_equality
    inequality.check(nv=8, na=2)


@pytest.mark.parametrize(
    "kwargs, argname",
    [
        ({"E_qdd": np.eye(3), "lower": [0, 0], "upper": [0, 0]}, "E_qdd"),
        ({"E_qdd": np.eye(2), "lower": [0, 0], "upper": [0, 0, 0]}, "upper"),
        ({"E_qdd": np.eye(2), "lower": [0, np.nan], "upper": [0, 0]}, "lower"),
        ({"E_qdd": np.eye(2), "lower": [0, 0], "upper": [np.nan, 0]}, "upper"),
        ({"E_qdd": np.eye(2), "lower": [0, 2], "upper": [1, 1]}, "lower > upper"),
        ({"E_qdd": [[np.nan, 0], [0, 1]], "lower": [0, 0], "upper": [0, 0]}, "E_qdd"),
        ({"E_tau": np.ones(2), "lower": [0, 0], "upper": [0, 0]}, "E_tau"),
        ({"E_f": {"left": np.ones((3, 6))}, "lower": [0, 0], "upper": [0, 0]}, "E_f"),
        ({"E_f": np.ones((2, 6)), "lower": [0, 0], "upper": [0, 0]}, "E_f"),
        ({"lower": [0], "upper": [0]}, "at least one"),
        ({"E_qdd": np.eye(2), "lower": [[0, 0]], "upper": [0, 0]}, "lower"),
    ],
)
def test_bad_rows_name_the_argument(kwargs, argname):
    with pytest.raises(ValueError, match=argname):
        TaskRows(**kwargs)


def test_check_against_the_robot_sizes():
    rows = TaskRows(E_qdd=np.eye(2), E_f={"c": np.ones((2, 6))}, lower=[0, 0], upper=[1, 1])
    with pytest.raises(ValueError, match="E_qdd"):
        rows.check(nv=3, na=0)

    class _Contact:
        n_forces = 9

    with pytest.raises(ValueError, match="E_f"):
        rows.check(nv=2, na=0, contacts={"c": _Contact()})
    with pytest.raises(ValueError, match="not active"):
        rows.check(nv=2, na=0, contacts={"d": _Contact()})
