"""The pressure margin (``f_min``): every corner of the active soles keeps a load."""

import numpy as np
import pytest

from dynstack.scenarios import make
from dynstack.sim.mujoco import run_in_mujoco
from dynstack.sweep import Variation
from dynstack.sweep.run_one import adapt_scenario, build_run


def test_margin_comes_half_a_second_before_the_push():
    early, *_ = build_run(Variation(f_min=10.0, push_start=0.3))
    assert [c.f_min for c in early.controller.contacts.values()] == [10.0, 10.0]
    late, *_ = build_run(Variation(f_min=10.0, push_start=1.0))
    late.on_cycle(0.499)
    assert [c.f_min for c in late.controller.contacts.values()] == [0.0, 0.0]
    late.on_cycle(0.5)
    assert [c.f_min for c in late.controller.contacts.values()] == [10.0, 10.0]
    with pytest.raises(ValueError, match="f_min"):
        build_run(Variation(f_min=-1.0))
    wrench = make("waist", contact_model="wrench")
    with pytest.raises(ValueError, match="surface contacts"):
        adapt_scenario(wrench, f_min=10.0)


def _normal_forces(f_min: float) -> np.ndarray:
    """(cycles, 8) normal forces of the soles' corners the controller commanded in MuJoCo,
    the waist on its full soles pushed sideways."""
    scenario, push, settings, _ = build_run(Variation(
        support="sole", f_min=f_min, push_force=250.0, push_direction=90.0,
        push_start=0.1, push_duration=0.1, duration=0.3))
    log = run_in_mujoco(scenario, settings=settings, push=push)
    forces = [np.asarray(log[f"force/{n}"])[..., 2] for n in ("left_sole", "right_sole")]
    return np.concatenate(forces, axis=1)


def test_every_commanded_corner_force_keeps_the_margin():
    free, kept = _normal_forces(0.0), _normal_forces(10.0)
    # without the margin the push unloads corners (the pressure at the soles' edge) ...
    assert free.min() < 1.0
    # ... with it none goes below 10 N, and the weight is still carried
    assert kept.min() >= 10.0 - 1e-6
    weight = 9.81 * build_run(Variation())[0].robot.mass
    assert kept[-1].sum() == pytest.approx(weight, rel=0.05)
