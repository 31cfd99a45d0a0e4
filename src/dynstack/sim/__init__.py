"""Simulation: integrating the commands (rigid contacts) and checking them (DESIGN.md layer 6)."""

from dynstack.sim.constrained import ConstrainedDynamics, run_with_torque_check, torque_check
from dynstack.sim.rigid import RigidContactIntegrator

__all__ = ["ConstrainedDynamics", "RigidContactIntegrator", "run_with_torque_check", "torque_check"]
