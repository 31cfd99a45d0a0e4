"""Fixtures of the formulation tests."""

import pytest

import dynstack


@pytest.fixture(scope="session")
def robots():
    """Loaded once: loading a URDF costs tens of milliseconds."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = dynstack.load_robot(name)
        return cache[name]

    return get
