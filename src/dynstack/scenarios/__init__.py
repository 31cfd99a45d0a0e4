"""The paper's three experiments (Sec. IV), one file each, on any humanoid whose roles
and sole surfaces are given (distances are fractions of sizes measured on it, body.py).

``make(name, robot="talos", formulation="red", solver=..., dt=...) -> Scenario``;
``scenario.run(progress=...) -> Log``.
"""

from __future__ import annotations

from importlib import import_module

from dynstack.scenarios.base import Phase, Scenario

SCENARIOS = {
    "waist": "dynstack.scenarios.waist:WaistScenario",
    "lotus": "dynstack.scenarios.lotus:LotusScenario",
    "arm_step": "dynstack.scenarios.arm_step:ArmStepScenario",
    "walk": "dynstack.scenarios.walk:WalkScenario",
}


def scenario_names() -> list[str]:
    return list(SCENARIOS)


def make(name: str, **options) -> Scenario:
    """The scenario ``name`` (one of :func:`scenario_names`) built with ``options``."""
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; expected one of {scenario_names()}")
    module, cls = SCENARIOS[name].split(":")
    return getattr(import_module(module), cls)(**options)


__all__ = ["Phase", "Scenario", "make", "scenario_names", "SCENARIOS"]
