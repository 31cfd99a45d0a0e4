"""The plan of one stack: what every control cycle of it writes into, made once.

A :class:`StackPlan` is made by the Controller when the stack's levels, their tasks, the
active contacts or the contacts in transition change (:meth:`StackPlan.fits`). It holds

- the stacked task rows ``E q̈ + E_tau τ + E_f f ∈ [lower, upper]`` of every level, one
  under the other (``level_ends``), each task's slice of them (a ``RowBlock``) and, per
  level, its rows as a ``TaskRows`` of views (what the numpy formulations read);
- the contact set (``ContactSet``: its arrays, evaluated in place every cycle);
- the formulation's own workspace for this stack, when it has one
  (``Formulation.plan_workspace``).

Every cycle then runs the same steps whatever its tasks are (``Controller.step``): each
task writes its slice (:meth:`StackPlan.write_task_rows`), the contact set is
evaluated, the formulation builds its levels, solves and decodes.
"""

from __future__ import annotations

import numpy as np

from dynstack.formulations import ContactSet
from dynstack.tasks.base import (LayoutChanged, RowBlock, TaskRows, checked_copy,
                                 invalid_values)


class StackPlan:
    """The stacked rows, task slices and contact set of one stack (module docstring).

    Args:
        robot: the Robot, updated to the cycle's state (a task's layout may depend on it).
        stack: the controller's ``Stack``.
        contacts: the active contacts, name -> Contact, in order.
        bound_names: the names of the contacts in transition (sorted).
        force_bounds: their total-normal-force bounds at this cycle.

    Raises:
        ValueError: a task whose layout cannot be had (its ``compute`` raised), naming
            the task and its level.
    """

    def __init__(self, robot, stack, contacts: dict, bound_names: tuple, force_bounds=None):
        self._stack, self._version = stack, stack.version
        self.contact_set = ContactSet(robot, list(contacts.values()), force_bounds,
                                      bound_names=bound_names)
        self.names = tuple(level.name for level in stack)
        self.damping = np.array([level.damping for level in stack])
        tasks, layouts, level_sizes = [], [], []
        for level in stack:
            size = 0
            for task in level.tasks:
                try:
                    layout = task.row_layout(robot, contacts)
                except (ValueError, TypeError, IndexError) as error:
                    raise _named(error, task, level.name) from error
                tasks.append((task, level.name))
                layouts.append(layout)
                size += layout.n_rows
            level_sizes.append(size)
        self.needs_tau = any(layout.on_tau for layout in layouts)
        self.needs_forces = any(layout.on_forces for layout in layouts)
        self.level_ends = np.cumsum([0, *level_sizes], dtype=np.int64)
        self._allocate(robot, int(self.level_ends[-1]))
        self._blocks(robot, tasks, layouts)
        self._level_rows(layouts, [len(level.tasks) for level in stack])

    def _allocate(self, robot, m: int) -> None:
        """E, E_tau, E_f one after the other in one buffer (zeroed at once every cycle);
        E_tau and E_f have no rows when no task is on τ or f."""
        nv, na, nf = robot.nv, robot.na, self.contact_set.n_forces
        m_tau, m_f = (m if self.needs_tau else 0), (m if self.needs_forces else 0)
        self._blocks_buffer = np.zeros(m * nv + m_tau * na + m_f * nf)
        ends = np.cumsum([m * nv, m_tau * na, m_f * nf])
        self.E = self._blocks_buffer[: ends[0]].reshape(m, nv)
        self.E_tau = self._blocks_buffer[ends[0] : ends[1]].reshape(m_tau, na)
        self.E_f = self._blocks_buffer[ends[1] : ends[2]].reshape(m_f, nf)
        self.lower, self.upper = np.zeros(m), np.zeros(m)

    def _blocks(self, robot, tasks, layouts) -> None:
        """Each task's RowBlock and the function that fills it."""
        nv, na = robot.nv, robot.na
        columns = self.contact_set.force_slices
        self.writers = []
        row = 0
        for (task, level_name), layout in zip(tasks, layouts):
            rows = slice(row, row + layout.n_rows)
            block = RowBlock(self.E[rows], self.E_tau[rows] if self.needs_tau else None,
                             self.E_f[rows] if self.needs_forces else None, columns,
                             self.lower[rows], self.upper[rows])
            write = task.write_rows if task.writes_in_place() else _checked_writer(task, nv, na)
            self.writers.append((write, block, task, level_name))
            row += layout.n_rows

    def _level_rows(self, layouts, tasks_per_level) -> None:
        """Each level's rows as a TaskRows of views of the stacked arrays."""
        self.level_rows = []
        first_task = 0
        for k, n_tasks in enumerate(tasks_per_level):
            rows = slice(int(self.level_ends[k]), int(self.level_ends[k + 1]))
            level_layouts = layouts[first_task : first_task + n_tasks]
            first_task += n_tasks
            E_f = None
            if any(layout.on_forces for layout in level_layouts):
                E_f = {name: self.E_f[rows, columns]
                       for name, columns in self.contact_set.force_slices.items()}
            self.level_rows.append(TaskRows.unchecked(
                E_qdd=self.E[rows] if any(layout.on_qdd for layout in level_layouts) else None,
                E_tau=self.E_tau[rows] if any(layout.on_tau for layout in level_layouts) else None,
                E_f=E_f, lower=self.lower[rows], upper=self.upper[rows]))

    def damped(self, levels, keep=None):
        """The formulation's stacked ``levels`` (its hard levels, then the task levels
        ``keep``, default all) with the task levels' damping (``TaskLevel.damping``; the
        hard levels are strict); ``levels`` itself when no level is damped."""
        damping = self.damping if keep is None else self.damping[list(keep)]
        if not damping.any():
            return levels
        n_hard = len(levels.names) - len(damping)
        return levels._replace(damping=np.concatenate((np.zeros(n_hard), damping)))

    def fits(self, stack, contacts: dict, bound_names: tuple) -> bool:
        """True while the stack (unchanged since: ``Stack.version``), the contacts and the
        contacts in transition are those this plan was made for."""
        if stack is not self._stack or stack.version != self._version:
            return False
        return self.contact_set.fits(contacts, bound_names)

    def write_task_rows(self, robot, contacts: dict, t: float) -> None:
        """Every task's rows at the robot's last update and time t into its slice.

        Raises:
            LayoutChanged: a task's rows no longer fit its slice (plan again).
            ValueError: naming the task and its level, for rows a task's ``compute``
                returned of the wrong shape (their values: :meth:`raise_for_invalid_task`).
        """
        self._blocks_buffer.fill(0.0)
        for write, block, task, level_name in self.writers:
            try:
                write(robot, contacts, t, block)
            except LayoutChanged as error:
                raise LayoutChanged(f"task {task.name!r} of level {level_name!r} gave rows "
                                    f"that do not fit the plan") from error
            except ValueError as error:
                raise _named(error, task, level_name) from error


    def raise_for_invalid_task(self) -> None:
        """Raise a ValueError naming the first task whose rows of this cycle hold a NaN,
        an inf or an inverted bound (the tasks that give them by ``compute``: the built-in
        ones write theirs from a checked state and references); nothing if none does."""
        for write, block, task, level_name in self.writers:
            if task.writes_in_place():
                continue
            problem = invalid_values(block)
            if problem is not None:
                raise _named(ValueError(problem), task, level_name)


def _checked_writer(task, nv: int, na: int):
    """``write(robot, contacts, t, block)`` of a task whose rows come from ``compute``."""

    def write(robot, contacts, t, block):
        checked_copy(task.compute(robot, contacts, t), block, nv, na, contacts)

    return write


def _named(error: Exception, task, level_name: str) -> ValueError:
    return ValueError(f"task {task.name!r} ({type(task).__name__}) of level {level_name!r}: "
                      f"{error}")
