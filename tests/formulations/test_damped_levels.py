"""Damped task levels in the control cycle (``push_level(..., damping=λ)``).

References: the cascade of QPs (ProxQP, the λ² I term) for the fused RED cycle and the
explicit HQP; the active-set solver for PINV's damped pseudo-inverses; the undamped run
for what damping is for, at the singular posture of test_conditioning (knees stretched,
left arm straight).
"""

from __future__ import annotations

import numpy as np
import pytest

from dynstack.formulations import ProjectedPseudoInverse
from dynstack.hqp import solve, validate_levels
from dynstack.stack import Stack
from dynstack.tasks import DampingTask

from formulation_cases import seven_level_controller
from test_conditioning import stretched_posture
from hqp.generators import random_hierarchy

DAMPED = ("right_hand", "left_hand", "com", "waist")


def stretched_command(robot, formulation, damping, solver="active_set"):
    q = stretched_posture(robot)
    v = np.zeros(robot.nv)
    controller = seven_level_controller(robot, q, v, np.random.default_rng(4),
                                        formulation=formulation, solver=solver)
    for level in controller.stack:
        if level.name in DAMPED:
            level.damping = damping
    return controller, controller.step(q, v, 0.0)


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_damping_bounds_the_accelerations_at_a_singular_posture(robots, formulation):
    robot = robots("talos")
    _, strict = stretched_command(robot, formulation, 0.0)
    _, damped = stretched_command(robot, formulation, 0.1)
    assert strict.ok and damped.ok
    assert np.abs(strict.qdd).max() > 1e3  # the singular case (docs/reliability.md)
    assert np.abs(damped.qdd).max() < 0.05 * np.abs(strict.qdd).max()
    # the damped levels give up some violation; the strict ones above them do not
    assert np.linalg.norm(damped.levels[0].violation) < 1e-8  # joint limits


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_the_damped_cycle_agrees_with_the_cascade(robots, formulation):
    """The cycle's own solve (RED: the fused kernel) against the cascade of QPs on the
    same levels: the same violations on the damped levels, and on the strict last level
    (the damping task) no worse than the cascade's (its ProxQP stops short of that
    level's optimum on the nearly singular directions left to it: 2123 against 2098)."""
    robot = robots("talos")
    controller, mine = stretched_command(robot, formulation, 0.1)
    if formulation == "red":
        assert controller._fused is not None  # the fused RED cycle was the one run
    _, reference = stretched_command(robot, formulation, 0.1, solver="cascade")
    assert mine.ok and reference.ok
    norms = {report.name: np.linalg.norm(report.violation) for report in mine.levels}
    expected = {report.name: np.linalg.norm(report.violation) for report in reference.levels}
    for name in DAMPED:
        assert norms[name] == pytest.approx(expected[name], rel=1e-5, abs=1e-7), name
    assert norms["damping"] <= expected["damping"] * (1 + 1e-6)


@pytest.mark.parametrize("seed", range(4))
def test_pinv_damped_pseudo_inverses_agree_with_the_solver(seed):
    """PINV's recursion with s / (s² + λ²) against the active-set solver's damped levels
    on equality hierarchies (the same definition: ||w_k||² + λ_k² ||x||²)."""
    rng = np.random.default_rng(seed)
    levels = random_hierarchy(rng, 10, (3, 4, 2), kind="equality")
    for level, damping in zip(levels, rng.choice([0.0, 0.1, 0.7], 3)):
        level.damping = float(damping)
    stacked = validate_levels(levels)
    pinv = ProjectedPseudoInverse().solve(stacked)
    np.testing.assert_allclose(pinv.x, solve(levels).x, atol=1e-9)


def test_a_level_damping_is_checked_and_changes_the_plan(robots):
    stack = Stack()
    level = stack.push("posture", DampingTask(robots("talos")), damping=0.2)
    assert level.damping == 0.2
    version = stack.version
    level.damping = 0.0
    assert stack.version == version + 1  # the Controller plans the stack again
    for bad in (-1.0, float("nan"), "x"):
        with pytest.raises(ValueError, match="level 'posture': damping"):
            level.damping = bad
