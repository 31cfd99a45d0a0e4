"""Fixtures of the task tests: the Pinocchio references of the robot (see tests/conftest.py)."""

from __future__ import annotations

import pytest
from task_references import Reference


@pytest.fixture(scope="module")
def reference(robot):
    return Reference(robot.model)
