"""ContactSet's stacked diagnostics agree with the per-contact reference methods."""

from __future__ import annotations

import numpy as np

from dynstack import Contact
from dynstack.contacts import zmp
from dynstack.formulations import ContactSet


def test_wrenches_cops_and_zmp_match_the_contact_methods(robots):
    robot = robots("talos")
    robot.update(robot.q_ref, np.zeros(robot.nv))
    contacts = [Contact.from_surface(robot, name) for name in ("left_sole", "right_sole", "left_hand")]
    contact_set = ContactSet(robot, contacts)
    rng = np.random.default_rng(1)
    f = rng.standard_normal(contact_set.n_forces)
    f.reshape(-1, 3)[:, 2] += 50.0  # pushing up: every contact has a CoP
    by_contact = contact_set.split(f)
    for contact, wrench, cop in zip(contacts, contact_set.wrenches(f), contact_set.cops(f)):
        assert np.allclose(wrench, contact.wrench(robot, by_contact[contact.name]))
        assert np.allclose(cop, contact.cop(robot, by_contact[contact.name]), equal_nan=True)
    assert np.allclose(contact_set.zmp(f), zmp(robot, contacts, by_contact))
    pulling = -np.abs(f)
    assert np.isnan(contact_set.zmp(pulling)).all()
    assert np.isnan(contact_set.cops(pulling)[:2]).all()  # the soles (normal +z) are pulled


def test_stacked_rows_match_each_contact_after_an_update(robots):
    robot = robots("talos")
    rng = np.random.default_rng(2)
    q = robot.q_ref.copy()
    q[7:] += 0.05 * rng.standard_normal(robot.nv - 6)
    robot.update(q, 0.1 * rng.standard_normal(robot.nv))
    contacts = [Contact.from_surface(robot, name) for name in ("left_sole", "right_sole", "left_hand")]
    updated = ContactSet(robot, contacts, {"right_sole": 120.0})
    assert updated.c_lower.min() == -120.0
    q[7:] += 0.05
    robot.update(q, np.zeros(robot.nv))
    updated.update(robot, {"right_sole": 80.0})
    fresh = ContactSet(robot, contacts, {"right_sole": 80.0})
    for name in ("J6", "rhs6", "X", "J", "C", "c_lower", "positions", "origins"):
        np.testing.assert_array_equal(getattr(updated, name), getattr(fresh, name))
    for j, contact in enumerate(contacts):
        block = updated.force_slices[contact.name]
        np.testing.assert_allclose(updated.J[block], contact.jacobian(robot), atol=1e-14)
        np.testing.assert_allclose(updated.positions[block.start // 3 : block.stop // 3],
                                   contact.point_positions(robot), atol=1e-14)
        J6, rhs = contact.motion_rows(robot)
        np.testing.assert_array_equal(updated.J6[6 * j : 6 * j + 6], J6)
        np.testing.assert_array_equal(updated.rhs6[6 * j : 6 * j + 6], rhs)
    # the bound row: −Σ n·f ≥ −80 on the right sole only
    assert updated.c_lower.min() == -80.0
    assert updated.fits(contacts, ("right_sole",)) and not updated.fits(contacts, ())
    without_bound = ContactSet(robot, contacts)
    assert without_bound.C.shape[0] == updated.C.shape[0] - 1


def test_a_contact_whose_force_rows_change_no_longer_fits(robots):
    robot = robots("talos")
    robot.update(robot.q_ref, np.zeros(robot.nv))
    contacts = [Contact.from_surface(robot, name, friction=True) for name in ("left_sole", "right_sole")]
    previous = ContactSet(robot, contacts)
    for mu in (0.3, 0.9, 0.3, 0.9):  # rebuilt rows may land where freed ones were
        contacts[1].mu = mu
        assert not previous.fits(contacts, ())
        current = ContactSet(robot, contacts)
        mu_rows = contacts[1].force_inequality()[0]
        np.testing.assert_array_equal(current.C[-mu_rows.shape[0]:, -mu_rows.shape[1]:], mu_rows)
        previous = current
    assert previous.fits(contacts, ())
