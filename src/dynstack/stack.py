"""The ordered stack of task levels (priority order, highest first)."""

from __future__ import annotations

import difflib

from dynstack.hqp.level import checked_damping


class TaskLevel:
    """One priority level: the tasks whose rows are solved together, with equal weight.

    ``tasks`` is a tuple, changed by assignment (``level.tasks = [task]``), which tells the
    stack it changed (:attr:`Stack.version`); so is ``damping``.

    ``damping`` λ ≥ 0 (default 0, a strict level): with λ > 0 the level minimises
    ||w||² + λ² ||x||² over what the higher levels leave (x the formulation's variable;
    :mod:`dynstack.hqp.level`), which bounds x near a singular configuration at the cost
    of the level's violation: a deviation from the strict hierarchy.
    """

    def __init__(self, name: str, tasks=(), stack: Stack | None = None, damping: float = 0.0):
        self.name = name
        self._damping = checked_damping(damping, f"level {name!r}")
        self._stack = stack
        self.tasks = tasks

    @property
    def damping(self) -> float:
        return self._damping

    @damping.setter
    def damping(self, damping: float) -> None:
        self._damping = checked_damping(damping, f"level {self.name!r}")
        if self._stack is not None:
            self._stack.version += 1

    @property
    def tasks(self) -> tuple:
        return self._tasks

    @tasks.setter
    def tasks(self, tasks) -> None:
        self._tasks = tuple(tasks)
        if self._stack is not None:
            self._stack.version += 1

    def __repr__(self) -> str:
        return f"TaskLevel({self.name!r}, {list(self._tasks)!r})"


class Stack:
    """An ordered list of named :class:`TaskLevel`, the first one with the highest priority."""

    def __init__(self, levels=()):
        self.levels: list[TaskLevel] = []
        self.version = 0
        """Incremented at every change of the levels or of a level's tasks."""
        for level in levels:
            if isinstance(level, TaskLevel):
                self.push(level.name, level.tasks, level.damping)
            else:
                name, tasks = level
                self.push(name, tasks)

    def push(self, name: str, tasks, damping: float = 0.0) -> TaskLevel:
        """Append a level of lowest priority. ``tasks`` is a task or a list of tasks;
        ``damping``: see :class:`TaskLevel`."""
        return self.insert(len(self.levels), name, tasks, damping)

    def insert(self, position: int, name: str, tasks, damping: float = 0.0) -> TaskLevel:
        """Insert a level at ``position`` (0: highest priority; len(stack): lowest)."""
        if not 0 <= position <= len(self.levels):
            raise ValueError(f"position must be in [0, {len(self.levels)}], got {position}")
        if not isinstance(name, str) or not name:
            raise ValueError(f"level name must be a non-empty string, got {name!r}")
        if name in self.names:
            raise ValueError(f"a level named {name!r} is already in the stack: {self.names}")
        task_list = list(tasks) if isinstance(tasks, (list, tuple)) else [tasks]
        if not task_list:
            raise ValueError(f"level {name!r} has no task")
        for task in task_list:
            if not hasattr(task, "compute"):
                raise ValueError(f"level {name!r}: {task!r} is not a task (no compute method)")
        level = TaskLevel(name, task_list, self, damping)
        self.levels.insert(position, level)
        self.version += 1
        return level

    def index(self, name: str) -> int:
        """Priority position of the level called ``name``."""
        for i, level in enumerate(self.levels):
            if level.name == name:
                return i
        raise ValueError(f"no level named {name!r}{_close_matches(name, self.names)}")

    def remove(self, name: str) -> TaskLevel:
        """Remove and return the level called ``name``."""
        level = self.levels.pop(self.index(name))
        level._stack = None
        self.version += 1
        return level

    def __getitem__(self, name: str) -> TaskLevel:
        for level in self.levels:
            if level.name == name:
                return level
        raise KeyError(f"no level named {name!r}{_close_matches(name, self.names)}")

    @property
    def names(self) -> list[str]:
        return [level.name for level in self.levels]

    def __iter__(self):
        return iter(self.levels)

    def __len__(self) -> int:
        return len(self.levels)


def _close_matches(name: str, candidates) -> str:
    matches = difflib.get_close_matches(name, list(candidates), n=3)
    if matches:
        return f"; did you mean {', '.join(map(repr, matches))}?"
    return f"; known: {list(candidates)}"
