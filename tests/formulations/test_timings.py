"""The cycle's timings: the paper's split, and its phases summing within the formulation part."""

from __future__ import annotations

import numpy as np
from formulation_cases import random_state, seven_level_controller

import dynstack
from dynstack.command import PHASES



def test_phases_are_positive_and_within_the_formulation_time():
    robot = dynstack.load_robot("talos")
    rng = np.random.default_rng(4)
    q, v = random_state(robot, rng)
    controller = seven_level_controller(robot, q, v, rng)
    for _ in range(3):
        command = controller.step(q, v, 0.0)
    timings = command.timings
    assert tuple(timings.phases) == PHASES
    assert all(value > 0 for value in timings.phases.values())
    assert sum(timings.phases.values()) <= timings.formulation
    assert timings.total == timings.formulation + timings.solver
