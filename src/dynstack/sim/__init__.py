"""Simulation: integrating the commands (rigid contacts) and checking them (DESIGN.md layer 6).

A simulator knows no scenario: the world it builds is an :class:`Environment` (the
floor, static boxes) that the scenario declares. ``dynstack.sim.mujoco``
(``run_in_mujoco``, ``build_mujoco_model``) drives MuJoCo with the controller's torques;
it is imported on first use, so ``import dynstack.sim`` does not import mujoco."""

from dynstack.sim.constrained import ConstrainedDynamics, run_with_torque_check, torque_check
from dynstack.sim.environment import Environment, EnvironmentBox
from dynstack.sim.rigid import RigidContactIntegrator

__all__ = ["ConstrainedDynamics", "Environment", "EnvironmentBox", "RigidContactIntegrator",
           "run_with_torque_check", "torque_check"]


_MUJOCO_NAMES = ("run_in_mujoco", "build_mujoco_model")


def __getattr__(name):
    if name in _MUJOCO_NAMES:
        from dynstack.sim import mujoco as _mujoco

        return getattr(_mujoco, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
