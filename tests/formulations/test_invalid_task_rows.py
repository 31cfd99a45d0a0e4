"""A task whose rows hold a NaN is reported, naming its level, by every formulation (the
reduced formulation's fused kernel checks the levels it writes, the slow path names the
level and row)."""

from __future__ import annotations

import numpy as np
import pytest

from dynstack import Contact, Controller, load_robot
from dynstack.tasks import ComTask, Task, TaskRows


class _NaNTarget(Task):
    """One row on q̈ whose target is NaN (a broken reference)."""

    def __init__(self, robot, where: str):
        super().__init__(robot, "broken")
        self.where = where

    def compute(self, robot, contacts, t):
        row = np.zeros((1, robot.nv))
        row[0, robot.nv - 1] = np.nan if self.where == "row" else 1.0
        target = np.array([np.nan if self.where == "bound" else 0.0])
        return TaskRows.unchecked(E_qdd=row, lower=target, upper=target)


@pytest.mark.parametrize("formulation", ["red", "hqp"])
@pytest.mark.parametrize("where", ["row", "bound"])
def test_a_nan_in_a_task_is_reported_with_its_level(formulation, where):
    robot = load_robot("talos")
    robot.update(robot.q_ref, np.zeros(robot.nv))
    controller = Controller(robot, formulation=formulation)
    for sole in ("left_sole", "right_sole"):
        controller.add_contact(Contact.from_surface(robot, sole))
    controller.push_level("com", ComTask(robot, reference=robot.com.copy()))
    controller.push_level("broken level", _NaNTarget(robot, where))
    with pytest.raises(ValueError, match="broken level"):
        controller.step(robot.q_ref, np.zeros(robot.nv), 0.0)
