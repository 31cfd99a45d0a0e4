"""Shared fixtures of the robot tests: catalogue robots are built once per session."""

import pytest

from dynstack.robot import load_robot


@pytest.fixture(scope="session")
def robots():
    """Cache name -> Robot, filled on demand (loading a URDF takes tens of ms)."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = load_robot(name)
        return cache[name]

    return get
