"""RED's fused levels (one compiled pass) equal the generic path: build, then stack_levels."""

from __future__ import annotations

import numpy as np
import pytest
from formulation_cases import random_state, seven_level_controller

from dynstack.formulations import ContactSet, Formulation
from dynstack.formulations import base
from dynstack.formulations.red import ReducedHQP
from dynstack.plan import StackPlan
from dynstack.tasks import EffortRegularization, ForceRegularization, TorqueLimits, Weighted


def fused_and_generic(robot, controller, q, v, needs_tau_and_forces, monkeypatch):
    """(fused problem, fused levels, generic problem, generic levels, names) of the
    controller's stack at (q, v): RED's fused kernel (which must not fall back on
    stack_levels) and the generic path (build, then stack_levels)."""
    controller.step(q, v, 0.0)  # sets the contact references
    robot.update(q, v)
    plan = StackPlan(robot, controller.stack, controller.contacts, ())
    plan.write_task_rows(robot, controller.contacts, 0.0)
    task_rows, names = plan.level_rows, list(plan.names)
    contact_set = ContactSet(robot, list(controller.contacts.values()))
    red = ReducedHQP()
    needs = (needs_tau_and_forces, needs_tau_and_forces)

    def generic_path_taken(*args):
        raise AssertionError("the fused path fell back on stack_levels")

    with monkeypatch.context() as patch:
        patch.setattr(base, "stack_levels", generic_path_taken)
        fused_problem, fused = red.build_levels(robot, contact_set, task_rows, names, *needs)
    generic_problem, generic = Formulation.build_levels(red, robot, contact_set, task_rows, names,
                                                        *needs)
    return fused_problem, fused, generic_problem, generic, names


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_fused_levels_equal_the_generic_path(robots, robot_name, monkeypatch):
    robot = robots(robot_name)
    rng = np.random.default_rng(11)
    q, v = random_state(robot, rng)
    controller = seven_level_controller(robot, q, v, rng)
    fused_problem, fused, generic_problem, generic, _ = fused_and_generic(
        robot, controller, q, v, False, monkeypatch)
    assert fused.names == generic.names
    np.testing.assert_array_equal(fused.ends, generic.ends)
    scale = 1.0 + np.abs(generic.A).max()
    np.testing.assert_allclose(fused.A, generic.A, atol=1e-12 * scale)
    finite = np.isfinite(generic.lower)
    np.testing.assert_array_equal(np.isfinite(fused.lower), finite)
    np.testing.assert_allclose(fused.lower[finite], generic.lower[finite], atol=1e-10 * scale)
    finite = np.isfinite(generic.upper)
    np.testing.assert_array_equal(np.isfinite(fused.upper), finite)
    np.testing.assert_allclose(fused.upper[finite], generic.upper[finite], atol=1e-10 * scale)
    x = rng.standard_normal(fused.n)
    for name in ("qdd", "forces"):
        fused_map, generic_map = getattr(fused_problem.maps, name), getattr(generic_problem.maps, name)
        np.testing.assert_allclose(fused_map.apply(x), generic_map.apply(x), atol=1e-10 * scale)
    assert len(fused_problem.hard_levels) == len(generic_problem.hard_levels) == 1


@pytest.mark.parametrize("robot_name", ["talos", "g1"])
def test_fused_torque_and_force_rows_equal_the_generic_path(robots, robot_name, monkeypatch):
    """Levels with rows on τ (torque limits, weighted effort regularization) and on f
    (force regularization), fused, against the generic path's τ map (eq. 32 as an affine
    map of x) and projection; the fused decoding's τ (eq. 32 from q̈ and f) against that
    map."""
    robot = robots(robot_name)
    rng = np.random.default_rng(13)
    q, v = random_state(robot, rng)
    controller = seven_level_controller(robot, q, v, rng)
    controller.insert_level("torque_limits", TorqueLimits(robot, scale=0.5), after="joint_limits")
    controller.push_level("forces", [ForceRegularization(robot),
                                     Weighted(robot, EffortRegularization(robot), 3.0)])
    fused_problem, fused, generic_problem, generic, names = fused_and_generic(
        robot, controller, q, v, True, monkeypatch)
    np.testing.assert_array_equal(fused.ends, generic.ends)
    scale = 1.0 + np.abs(generic.A).max()
    np.testing.assert_allclose(fused.A, generic.A, atol=1e-11 * scale)
    for bound in ("lower", "upper"):
        fused_bound, generic_bound = getattr(fused, bound), getattr(generic, bound)
        finite = np.isfinite(generic_bound)
        np.testing.assert_array_equal(np.isfinite(fused_bound), finite)
        np.testing.assert_allclose(fused_bound[finite], generic_bound[finite],
                                   atol=1e-9 * scale)
    torque_rows = fused.level_rows(names.index("torque_limits") + 1)
    assert np.abs(fused.A[torque_rows]).max() > 0.0  # the torque rows were projected
    x = rng.standard_normal(fused.n)
    _, tau, _ = ReducedHQP().decode(fused_problem, x)
    expected = generic_problem.maps.tau.apply(x)
    np.testing.assert_allclose(tau, expected, atol=1e-9 * (1.0 + np.abs(expected).max()))
