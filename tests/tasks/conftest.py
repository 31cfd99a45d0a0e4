"""Fixtures of the task tests: the robots (talos, g1) and their Pinocchio references."""

from __future__ import annotations

import pytest
from task_references import Reference

from dynstack.robot import load_robot, robot_names

ROBOTS = ("talos", "g1")


@pytest.fixture(scope="module", params=ROBOTS)
def robot(request):
    if request.param not in robot_names():
        pytest.skip(f"{request.param} is not in the robot catalogue yet")
    return load_robot(request.param)


@pytest.fixture(scope="module")
def reference(robot):
    return Reference(robot.model)
