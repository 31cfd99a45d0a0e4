"""dynstack: whole-body inverse dynamics of humanoid robots as a strict hierarchy of tasks.

Implements Mansard, "A Dedicated Solver for Fast Operational-Space Inverse Dynamics"
(ICRA 2012): projected pseudo-inverses (``pinv``, Sec. II-B), the explicit hierarchical
QP on (q̈, τ, f) (``hqp``, Sec. II-C) and the reduced HQP on (u, ψ) (``red``, Sec. III).

The public names are imported lazily so that ``import dynstack.hqp`` (the solver, which
knows nothing of robots) does not pay for Pinocchio.
"""

from importlib import import_module

__version__ = "0.1.0"

_PUBLIC = {
    "load_robot": "dynstack.robot",
    "robot_names": "dynstack.robot",
    "Robot": "dynstack.robot",
    "Contact": "dynstack.contacts",
    "Controller": "dynstack.controller",
    "Command": "dynstack.command",
    "Stack": "dynstack.stack",
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'dynstack' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value
