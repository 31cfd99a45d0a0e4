"""Softer task gains (``gain_scale`` 0.5) on one foot: the lotus hold survives forward
pushes that the scenario's own gains do not, past 0.8 of the capture-point bound with
the paper's stack and past the bound itself with the hip strategy (docs/robustness.md,
"Lotus, RED, gains × 0.5")."""

import pytest

from dynstack.sweep import Variation
from dynstack.sweep.run_one import run_variation


def _lotus_forward(force: float, gain_scale: float, stack: str) -> dict:
    row = run_variation(Variation(scenario="lotus", duration=6.5, push_start=5.0,
                                  push_force=force, push_direction=0.0,
                                  gain_scale=gain_scale, stack=stack))
    assert row["error"] is None
    return row


@pytest.mark.parametrize("stack, force, fraction", [
    # N for 0.1 s, and the fraction of the bound (30.8 N·s) it is, between the limits
    # measured with the scenario's gains and with gains × 0.5
    ("paper", 259.0, (0.80, 0.88)),   # paper stack: 0.78 | 0.88
    ("hip", 310.0, (1.0, 1.04)),      # hip strategy: 0.96 | 1.04
])
def test_soft_gains_survive_a_forward_push_the_scenario_gains_do_not(stack, force, fraction):
    soft, stiff = _lotus_forward(force, 0.5, stack), _lotus_forward(force, 1.0, stack)
    # the push is measured against the bound of the robot's own COM and sole at 5.0 s
    assert fraction[0] < soft["bound_fraction"] < fraction[1]
    assert stiff["bound_fraction"] == pytest.approx(soft["bound_fraction"], rel=2e-2)
    assert soft["survived"], soft["reason"]
    assert not stiff["survived"]
    assert stiff["reason"] == "base tilted more than 30 degrees"
