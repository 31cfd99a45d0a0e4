"""Where the replay draws the contact forces: at the contact points of a point contact,
at the centre of pressure of a surface contact (whose logged force is the resultant)."""

import numpy as np
import pytest

from dynstack.replay import force_anchors
from dynstack.scenarios import make


@pytest.mark.parametrize("model", ["points", "wrench"])
def test_forces_are_drawn_where_they_act(model):
    scenario = make("waist", contact_model=model, duration=0.01)
    log = scenario.run()
    contacts = log.names("force")
    anchors = force_anchors(log, contacts)
    assert set(anchors) == set(contacts) and contacts
    for c in contacts:
        forces = np.asarray(log[f"force/{c}"])
        assert anchors[c].shape == forces.shape  # one anchor per drawn force
        if model == "points":
            np.testing.assert_array_equal(anchors[c], log[f"support/{c}"])
            continue
        cop = np.asarray(log[f"cop/{c}"])
        np.testing.assert_array_equal(anchors[c][:, 0], cop)
        corners = np.asarray(log[f"support/{c}"])[-1]  # the CoP lies inside the sole
        low, high = corners.min(axis=0), corners.max(axis=0)
        assert np.all(cop[-1, :2] >= low[:2] - 1e-9) and np.all(cop[-1, :2] <= high[:2] + 1e-9)
