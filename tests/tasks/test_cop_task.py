"""CoPTask rows against the contact's centre of pressure (Contact.cop), and in a solve."""

from __future__ import annotations

import numpy as np
import pytest
from shared_references import random_state

from dynstack import Contact, Controller
from dynstack.tasks import ComTask, CoPTask, ForceRegularization, PostureTask


def soles(robot):
    return {name: Contact.from_surface(robot, name) for name in ("left_sole", "right_sole")}


@pytest.mark.parametrize("reference", [None, "offset"])
def test_rows_are_the_load_times_the_cop_offset_along_the_tangents(robot, reference):
    """E_f f = w (Σ n·f_i) T (cop(f) − p_ref) for any point forces f."""
    rng = np.random.default_rng(31)
    robot.update(*random_state(robot, rng))
    contacts = soles(robot)
    left = contacts["left_sole"]
    centre = left.point_positions(robot).mean(axis=0)
    target = centre + [0.02, -0.01, 0.3] if reference == "offset" else centre
    task = CoPTask(robot, "left_sole", reference=None if reference is None else target,
                   weight=2.5)
    rows = task.compute(robot, contacts, 0.0)
    assert rows.E_qdd is None and rows.E_tau is None and rows.is_equality
    assert not rows.E_f["right_sole"].any()
    for _ in range(5):
        f = rng.normal(size=left.n_forces) + np.tile(left.normal * 50.0, left.n_points)
        load = (f.reshape(-1, 3) @ left.normal).sum()
        expected = 2.5 * load * left.tangents @ (left.cop(robot, f) - target)
        np.testing.assert_allclose(rows.E_f["left_sole"] @ f, expected, rtol=1e-10, atol=1e-9)


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_the_solved_forces_put_the_cop_at_the_reference(robot, formulation):
    """Under the CoP level the force regularisation shares the load (the rows are
    homogeneous in f: an unloaded foot would meet them too)."""
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot, formulation=formulation)
    for contact in soles(robot).values():
        controller.add_contact(contact)
    left = controller.contacts["left_sole"]
    points = left.point_positions(robot)
    centre = points.mean(axis=0)
    target = centre + 0.4 * (points[0] - centre)  # towards a corner, inside the sole
    controller.push_level("cop", CoPTask(robot, "left_sole", reference=target))
    controller.push_level("com", ComTask(robot, kp=10.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=1.0, kd=2.0))
    controller.push_level("forces", ForceRegularization(robot))  # both feet loaded
    command = controller.step(robot.q_ref, np.zeros(robot.nv), 0.0)
    assert command.ok
    cop = command.cops["left_sole"]
    np.testing.assert_allclose(left.tangents @ (cop - target), 0.0, atol=1e-7)
    assert (command.forces["left_sole"] @ left.normal).sum() > 0.1 * robot.mass * 9.81


def test_an_inactive_contact_is_named(robot):
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot)
    controller.add_contact(soles(robot)["right_sole"])
    controller.push_level("cop", CoPTask(robot, "left_sole"))
    with pytest.raises(ValueError, match="cop_left_sole.*'left_sole' is not active"):
        controller.step(robot.q_ref, np.zeros(robot.nv), 0.0)
    with pytest.raises(ValueError, match="weight"):
        CoPTask(robot, "left_sole", weight=0.0)
