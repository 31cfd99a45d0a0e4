"""ForceRegularization rows."""

from __future__ import annotations

import numpy as np
import pytest
from shared_references import assert_close, standing_soles

from dynstack.tasks import ForceRegularization



def test_default_reference_shares_the_weight(robot):
    contacts = standing_soles(robot)
    rows = ForceRegularization(robot, weight=2.0).compute(robot, contacts, 0.0)
    n_forces = sum(c.n_forces for c in contacts.values())
    assert rows.E_qdd is None and rows.E_tau is None and set(rows.E_f) == set(contacts)
    stacked = np.hstack([rows.E_f[name] for name in contacts])
    assert_close(stacked, 2.0 * np.eye(n_forces))
    forces = rows.lower.reshape(-1, 3) / 2.0
    assert_close(
        forces.sum(axis=0), -robot.mass * robot.gravity, what="the reference carries the weight"
    )
    assert_close(forces, np.tile(forces[0], (len(forces), 1)), what="equal shares")
    assert rows.is_equality


def test_zero_and_explicit_references(robot):
    contacts = standing_soles(robot)
    zero = ForceRegularization(robot, reference="zero").compute(robot, contacts, 0.0)
    assert_close(zero.lower, np.zeros(zero.n_rows))
    left = np.arange(contacts["left_sole"].n_forces, dtype=float)
    rows = ForceRegularization(robot, reference={"left_sole": left}).compute(robot, contacts, 0.0)
    assert_close(rows.lower[: left.size], left)
    with pytest.raises(ValueError, match="left_sole"):
        ForceRegularization(robot, reference={"left_sole": left[:3]}).compute(robot, contacts, 0.0)
    with pytest.raises(ValueError, match="weight"):
        ForceRegularization(robot, weight=0.0)
    with pytest.raises(ValueError, match="reference"):
        ForceRegularization(robot, reference=3.0)


def test_changing_the_weight_or_the_contact_set_rebuilds_the_rows(robot):
    contacts = standing_soles(robot)
    task = ForceRegularization(robot, weight=1.0)
    task.compute(robot, contacts, 0.0)
    task.weight = 3.0
    rows = task.compute(robot, contacts, 0.0)
    assert_close(rows.E_f["left_sole"][:3, :3], 3.0 * np.eye(3))
    single = task.compute(robot, {"right_sole": contacts["right_sole"]}, 0.0)
    assert set(single.E_f) == {"right_sole"} and single.n_rows == contacts["right_sole"].n_forces
    assert_close(single.lower.reshape(-1, 3).sum(axis=0) / 3.0, -robot.mass * robot.gravity)


def test_targets_follow_the_weight_the_reference_and_the_contacts_between_calls(robot):
    contacts = standing_soles(robot)
    task = ForceRegularization(robot, weight=1.0)
    shared = task.compute(robot, contacts, 0.0).lower.copy()
    task.weight = 3.0
    np.testing.assert_array_equal(task.compute(robot, contacts, 0.0).lower, 3.0 * shared)
    task.reference = "zero"
    np.testing.assert_array_equal(task.compute(robot, contacts, 0.0).lower, 0.0)
    task.reference = None
    one_foot = {"left_sole": contacts["left_sole"]}
    alone = task.compute(robot, one_foot, 0.0).lower
    assert_close(alone.reshape(-1, 3).sum(axis=0) / 3.0, -robot.mass * robot.gravity)
    explicit = {"left_sole": np.ones(contacts["left_sole"].n_forces)}
    task.reference = explicit
    np.testing.assert_array_equal(task.compute(robot, one_foot, 0.0).lower, 3.0)
    explicit["left_sole"] = 2.0 * explicit["left_sole"]  # a dict reference is read every call
    np.testing.assert_array_equal(task.compute(robot, one_foot, 0.0).lower, 6.0)
