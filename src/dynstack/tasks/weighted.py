"""A task's rows scaled: its share against the other tasks of a least-squares level."""

from __future__ import annotations

from dynstack.tasks._common import positive
from dynstack.tasks.base import Task, TaskRows
from dynstack.tasks.compiled import CompiledRows, has_row_writer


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

    def compute(self, robot, contacts, t: float) -> TaskRows:
        rows, w = self.task.compute(robot, contacts, t), self.weight
        return TaskRows.unchecked(
            E_qdd=None if rows.E_qdd is None else w * rows.E_qdd,
            E_tau=None if rows.E_tau is None else w * rows.E_tau,
            E_f=None if rows.E_f is None else {c: w * b for c, b in rows.E_f.items()},
            lower=w * rows.lower, upper=w * rows.upper)

    def error(self, robot, t: float):
        return self.task.error(robot, t)

    def compiled_key(self) -> tuple:
        return (self.task, self.weight, *self.task.compiled_key())

    def compiled_rows(self, robot, contacts) -> CompiledRows | None:
        rows = self.task.compiled_rows(robot, contacts) if has_row_writer(self.task) else None
        return None if rows is None else rows._replace(weight=rows.weight * self.weight)
