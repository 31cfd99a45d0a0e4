"""A solver failure never raises inside the loop (unless strict): the safe fallbacks."""

from __future__ import annotations

import numpy as np
import pytest

import dynstack
from dynstack import Contact, Controller
from dynstack.controller import SolverFailure
from dynstack.formulations import Solution
from dynstack.tasks import ComTask, DampingTask


@pytest.fixture(scope="module")
def talos():
    return dynstack.load_robot("talos")


def standing_controller(robot, **options):
    """Standing on both feet, the arms moving (so that damping them is feasible).

    The failures these tests inject fail the formulation's first n solver calls: the
    formulation's one-call cycle (``fused_cycle``, RED with active_set) is switched off,
    so that every cycle solves through ``Formulation.solve``."""
    rng = np.random.default_rng(0)
    v = np.zeros(robot.nv)
    for i, name in enumerate(robot.actuated_joint_names):
        if name.startswith("arm_"):
            v[robot.nv - robot.na + i] = 0.2 * rng.standard_normal()
    robot.update(robot.q_ref, v)
    controller = Controller(robot, **options)
    controller.formulation.fused_cycle = lambda robot, plan, solver: None
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, surface))
    controller.push_level("com", ComTask(robot, kp=10.0))
    controller.push_level("damping", DampingTask(robot, kd=1.0))
    return controller, robot.q_ref.copy(), v


def failing_first_calls(controller, n_failures, keep_point=False):
    """Make the formulation's first ``n_failures`` solves fail: with a NaN point, or
    (``keep_point``) with the true solution flagged as an iteration-cap failure."""
    real_solve = controller.formulation.solve
    calls = {"n": 0}

    def solve(levels, solver, warm_start=None):
        calls["n"] += 1
        if calls["n"] <= n_failures:
            if keep_point:
                x = real_solve(levels, solver, warm_start).x
                return Solution(x=x, status="ITERATION_LIMIT", iterations=50, ok=False)
            x = np.full(levels.n, np.nan)
            return Solution(x=x, status="NUMERICAL_FAILURE", iterations=0, ok=False)
        return real_solve(levels, solver, warm_start)

    controller.formulation.solve = solve
    return calls


def test_failure_falls_back_on_the_damping_command(talos):
    controller, q, v = standing_controller(talos, fallback_damping=5.0)
    failing_first_calls(controller, 1)
    command = controller.step(q, v, 0.0)
    assert not command.ok and command.fallback == "damping"
    assert command.status == "NUMERICAL_FAILURE"
    actuated = slice(talos.nv - talos.na, talos.nv)
    assert np.allclose(command.qdd[actuated], -5.0 * v[actuated], atol=1e-6)
    residual = talos.A @ command.qdd + talos.b - np.r_[np.zeros(6), command.tau]
    for name, contact in controller.contacts.items():
        residual -= contact.jacobian(talos).T @ command.forces[name].ravel()
    assert np.linalg.norm(residual) < 1e-6 * (1 + np.linalg.norm(talos.b))


def test_a_best_point_that_meets_the_hard_levels_is_kept(talos):
    controller, q, v = standing_controller(talos)
    reference = controller.step(q, v, 0.0)
    failing_first_calls(controller, 1, keep_point=True)
    command = controller.step(q, v, 0.0)
    assert command.fallback == "best_point" and not command.ok
    assert command.status == "ITERATION_LIMIT"
    assert np.allclose(command.tau, reference.tau)


def test_repeated_failure_repeats_the_previous_command(talos):
    controller, q, v = standing_controller(talos)
    first = controller.step(q, v, 0.0)
    assert first.ok and first.fallback is None
    failing_first_calls(controller, 2)  # the full stack and the safe stack both fail
    command = controller.step(q, v, 0.001)
    assert command.fallback == "previous_command" and not command.ok
    assert np.array_equal(command.tau, first.tau)


def test_failure_on_the_first_cycle_with_no_fallback_raises(talos):
    controller, q, v = standing_controller(talos)
    failing_first_calls(controller, 2)
    with pytest.raises(SolverFailure, match="first cycle"):
        controller.step(q, v, 0.0)


def test_strict_mode_raises(talos):
    controller, q, v = standing_controller(talos, strict=True)
    failing_first_calls(controller, 1)
    with pytest.raises(SolverFailure, match="NUMERICAL_FAILURE"):
        controller.step(q, v, 0.0)
