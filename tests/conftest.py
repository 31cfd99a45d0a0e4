"""Fixtures shared by the test packages."""

from __future__ import annotations

import pytest

from dynstack.robot import load_robot

FINITE_DIFFERENCE_ROBOTS = ("talos", "g1")
"""The robots whose task and contact rows are checked against finite differences."""


@pytest.fixture(scope="module", params=FINITE_DIFFERENCE_ROBOTS)
def robot(request):
    return load_robot(request.param)
