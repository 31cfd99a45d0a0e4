"""A task's rows scaled: its share against the other tasks of a least-squares level."""

from __future__ import annotations

from dynstack.tasks._common import positive
from dynstack.tasks.base import RowLayout, Task, fill_rows


class Weighted(Task):
    """The rows of ``task`` multiplied by ``weight`` (blocks and bounds alike).

    In a level of several tasks solved in least squares, a row's violation counts as
    weight² in the level's cost: a weight above 1 makes the task win over the others of
    its level (the strict hierarchy between levels is unchanged). The error and frames
    are those of the wrapped task.

    Args:
        robot: the Robot.
        task: the task to weight.
        weight: positive, finite.
    """

    def __init__(self, robot, task: Task, weight: float):
        super().__init__(robot, task.name, task.frames)
        self.task = task
        self.weight = positive("weight", weight)

    def row_layout(self, robot, contacts) -> RowLayout:
        return self.task.row_layout(robot, contacts)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        fill_rows(self.task, robot, contacts, t, block)
        block.scale(self.weight)

    def error(self, robot, t: float):
        return self.task.error(robot, t)
