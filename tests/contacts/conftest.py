"""Fixtures of the contact tests: the robots (talos, g1)."""

from __future__ import annotations

import pytest

from dynstack.robot import load_robot, robot_names

ROBOTS = ("talos", "g1")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    if request.param not in robot_names():
        pytest.skip(f"{request.param} is not in the robot catalogue yet")
    return load_robot(request.param)
