"""Simulation: integrating the commands (rigid contacts) and checking them (DESIGN.md layer 6)."""

from dynstack.sim.rigid import RigidContactIntegrator

__all__ = ["RigidContactIntegrator"]
