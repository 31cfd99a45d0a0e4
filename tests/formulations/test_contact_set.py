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
