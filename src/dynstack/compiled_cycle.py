"""The compiled RED control cycle: the generic cycle's work in one to three numba calls.

``Controller.step`` runs this path (``Command.compiled``) when the cycle is RED (any HQP
backend) on a free-floating robot standing on contacts that can balance its base, and
every task of the stack has a row writer (``Task.compiled_rows``: SE3, COM,
joint space, joint limits, gaze, torque limits, effort regularization, force
regularization with a constant reference, and ``Weighted`` of any of them). It computes
what the generic path computes, from the same kernels, with the Python between them
reduced to reading the frames (and sampling the references of trajectories other than
``MinJerk`` and ``MinJerkSE3``, which the compiled call samples):

1. ``robot_update``: ``Robot.update`` (as the generic path);
2. ``task_rows``: the frames' placement, Jacobian, velocity and drift
   (``Robot.read_frames``) and the samples of the other trajectories, into flat arrays;
3. ``contacts``: the force bounds of the contacts in transition;
4. ``levels``: one call (:func:`_cycle_kernels.red_cycle_levels`) samples the MinJerk
   trajectories, writes the task rows and the contact rows with their correctors, then
   RED's maps and stacked levels (paper Sec. III, eq. 21-40);
5. the solver call (``Formulation.solve``, warm-started as the generic path);
6. ``decode``: one call for q̈, τ, f (eq. 29, 37, 32), the wrenches, CoPs and ZMP.

With the ``active_set`` backend, 4 to 6 are one call
(:func:`_cycle_kernels.red_cycle_solved`: the backend's kernel with its default settings,
timed inside the call on ``time.perf_counter``'s clock); a solve that is not optimal at
once is done again by the backend itself (``Formulation.solve``: its retries apply), on
the same levels computed again by the three-call path's levels call.

What the calls read is described once, by a :class:`CompiledCycle` made from the stack,
the contacts and the tasks' descriptions (:class:`dynstack.tasks.compiled.CompiledRows`),
and kept while each object it was made from is still the same one (tasks, levels, gains,
references, contacts and their force rows, corrector gains and reference, the contacts in
transition). Anything else (another formulation, a task without row writer,
a contact set whose force map is rank deficient) runs the generic cycle, and so does a
cycle whose solve fails: it is done again on the generic path, whose fallbacks apply.
"""

from __future__ import annotations

import numpy as np

from dynstack.command import Command, LevelReport, Timings
from dynstack.contacts import unloaded_force
from dynstack.formulations import _cycle_kernels, _red_kernels
from dynstack.formulations._lapack import FactorizationError
from dynstack.formulations.contact_set import _Layout
from dynstack.formulations.red import (FORCE_LEVEL_NAME, NOT_POSITIVE_DEFINITE_MESSAGE,
                                      ReducedHQP)
from dynstack.hqp import StackedProblem, validate_stacked
from dynstack.hqp._hcod_kernels import STATUS_OPTIMAL, make_workspace
from dynstack.hqp.active_set import DEFAULT_SETTINGS, NO_WARM_START, ActiveSet, warm_start_key
from dynstack.robot.model import all_finite
from dynstack.tasks._row_writers import FORCE_ROWS, TABLE_COLUMNS, TORQUE_ROWS
from dynstack.tasks.compiled import NO_TRAJECTORY, has_row_writer, trajectory_data

def _key_objects(controller, bound_names) -> list:
    """Every object a CompiledCycle is made from (see :meth:`CompiledCycle.fits`)."""
    formulation = controller.formulation
    objects = [formulation, getattr(formulation, "rank_threshold", None), controller.solver,
               bound_names]
    append, extend = objects.append, objects.extend
    for level in controller.stack.levels:
        append(level)
        append(level.name)
        for task in level.tasks:
            append(task)
            extend(task.compiled_key())
    for contact in controller.contacts.values():
        extend((contact, contact.frame, contact.kp, contact.kd, contact.reference,
                contact.points, contact.force_inequality()[0]))
    return objects


def _qualifies(controller) -> bool:
    robot = controller.robot
    return (isinstance(controller.formulation, ReducedHQP) and robot.has_free_flyer
            and controller.contacts and sum(c.n_forces for c in controller.contacts.values()) >= 6
            and all(has_row_writer(task) for level in controller.stack for task in level.tasks))


class _Keyed:
    """What was decided for the objects of :func:`_key_objects`, valid while they last."""

    def __init__(self, controller, bound_names: tuple):
        self._objects = _key_objects(controller, bound_names)
        self.bound_names = bound_names

    def fits(self, controller, bound_names: tuple) -> bool:
        """True while every object this was made from is still the controller's: the
        same object, or an equal one (a float, a string, a pin.SE3); an array other than
        the one it was made from counts as a change (gains and limits are read-only
        arrays, replaced by assignment)."""
        if bound_names != self.bound_names:
            return False
        try:  # list equality: identity first, then ==
            return _key_objects(controller, bound_names) == self._objects
        except ValueError:  # == of two arrays of more than one element
            return False


class NotCompiled(_Keyed):
    """A stack and contact set the compiled cycle does not cover (kept, like a
    CompiledCycle, while they do not change: the question is not asked again)."""

    def step(self, *args) -> None:
        """None: the cycle runs on the generic path."""
        return None


def plan_for(controller, bound_names: tuple) -> CompiledCycle | NotCompiled:
    """The CompiledCycle of the controller's stack and contacts, or a NotCompiled when the
    cycle does not qualify (module docstring)."""
    if not _qualifies(controller):
        return NotCompiled(controller, bound_names)
    descriptions = [task.compiled_rows(controller.robot, controller.contacts)
                    for level in controller.stack for task in level.tasks]
    if any(rows is None for rows in descriptions):
        return NotCompiled(controller, bound_names)
    return CompiledCycle(controller, bound_names, descriptions)


class CompiledCycle(_Keyed):
    """The arrays the compiled calls read for one stack and contact set (module docstring).

    Made by :func:`plan_for`; :meth:`fits` tells whether it still describes the
    controller's stack and contacts; :meth:`step` runs a cycle.
    """

    def __init__(self, controller, bound_names: tuple, descriptions):
        super().__init__(controller, bound_names)
        robot = controller.robot
        nv = robot.nv
        self.rank_threshold = controller.formulation.rank_threshold
        contacts = list(controller.contacts.values())
        frames: dict[str, int] = {}
        for rows in descriptions:
            if rows.frame is not None:
                frames.setdefault(rows.frame, len(frames))
        for contact in contacts:
            frames.setdefault(contact.frame, len(frames))
        self.frames = list(frames)
        self.frame_ids = robot.frame_ids(self.frames)
        self._tasks(descriptions, frames)
        self._contacts(robot, contacts, frames, bound_names)
        n_frames = len(frames)
        self.frame_H = np.zeros((n_frames, 4, 4))
        self.frame_J = np.zeros((n_frames, 6, nv))
        self.frame_v = np.zeros((n_frames, 6))
        self.frame_drift = np.zeros((n_frames, 6))
        n_rows = self.task_table[:, 3].sum() if len(descriptions) else 0
        self.E = np.zeros((n_rows, nv))
        has_tau = any(rows.kind == TORQUE_ROWS for rows in descriptions)
        self.E_tau = np.zeros((n_rows if has_tau else 0, robot.na))
        has_f = any(rows.kind == FORCE_ROWS for rows in descriptions)
        self.E_f = np.zeros((n_rows if has_f else 0, self.J.shape[0]))
        self.task_lower, self.task_upper = np.empty(n_rows), np.empty(n_rows)
        task_sizes = iter(rows.n_rows for rows in descriptions)  # in stack order
        level_sizes = [sum(next(task_sizes) for _ in level.tasks) for level in controller.stack]
        n_ineq = self.C.shape[0]
        self.level_ends = np.cumsum([0, n_ineq, *level_sizes], dtype=np.int64)
        self._ends_bytes = self.level_ends.tobytes()
        self.names = (FORCE_LEVEL_NAME, *(level.name for level in controller.stack))
        self.solved_in_call = controller.solver == "active_set"
        if self.solved_in_call:
            self._solver_buffers(nv, robot.na)
            self._pack_for_the_call()
        self._bind_samplers()

    def _solver_buffers(self, nv: int, na: int) -> None:
        """The active_set kernel's workspace for the largest problem of this plan: m rows,
        n = n_u + n_ψ ≤ nv + 3K − 6 columns (n_u = nv − rank G)."""
        m = int(self.level_ends[-1])
        n_max = nv + self.J.shape[0] - 6
        self.workspace_floats, self.workspace_ints, self._sides, self._flags = (
            make_workspace(m, n_max))
        self._n_max = n_max
        self.level_norms = np.empty(len(self.level_ends) - 1)
        self._warm_key = warm_start_key(self.level_ends)
        self._activity_shape = (len(self.level_ends), m)
        # the Command's pieces: each level's rows (violations), each contact's points (f)
        ends = [int(end) for end in self.level_ends]
        self._force_level = (self.names[0], ends[1])
        self._task_levels = [(name, a, b) for name, a, b in zip(self.names[1:], ends[1:-1],
                                                                ends[2:])]
        self._point_blocks = [(name, block.start // 3, block.stop // 3)
                              for name, block in self._layout.force_slices.items()]
        # the parts of the call's decoded array: q̈, τ, f, wrenches, CoPs, then the ZMP
        sizes = (nv, na, self.J.shape[0], 6 * len(self.contact_names),
                 3 * len(self.contact_names))
        starts = np.cumsum((0, *sizes))
        self._decoded_parts = tuple(slice(int(a), int(b)) for a, b in zip(starts, starts[1:]))
        self._decoded_zmp = int(starts[-1])

    def _pack_for_the_call(self) -> None:
        """The arrays of :data:`_cycle_kernels.PACKED_FLOATS` and ``PACKED_INTS`` copied into
        one buffer each, with their layouts: the fused call's arguments. Each attribute
        then names its part of the buffer (a view), so what Python writes into it (the
        frames, the samples) is what the call reads."""
        self._floats, self._float_layout = self._packed(_cycle_kernels.PACKED_FLOATS,
                                                        np.float64)
        self._ints, self._int_layout = self._packed(_cycle_kernels.PACKED_INTS, np.int64)

    def _packed(self, names, dtype) -> tuple[np.ndarray, np.ndarray]:
        arrays = [np.asarray(getattr(self, name), dtype=dtype) for name, _ in names]
        layout = np.ones((len(arrays), _cycle_kernels.LAYOUT_COLUMNS), dtype=np.int64)
        offset = 0
        for k, ((name, ndim), array) in enumerate(zip(names, arrays)):
            if array.ndim != ndim:
                raise AssertionError(f"{name} has {array.ndim} dimensions, the call reads "
                                     f"{ndim}")
            layout[k, 0] = offset
            layout[k, 1 : 1 + ndim] = array.shape
            offset += array.size
        buffer = np.empty(offset, dtype=dtype)
        for (name, _), array, (start, *_) in zip(names, arrays, layout):
            view = buffer[start : start + array.size].reshape(array.shape)
            view[...] = array
            setattr(self, name, view)
        return buffer, layout

    def _tasks(self, descriptions, frames) -> None:
        """The task table, the flat ints, floats and samples of the descriptions, and the
        data of the trajectories sampled in the compiled call (the others are sampled by
        the tasks, :meth:`_read`)."""
        table = np.zeros((len(descriptions), TABLE_COLUMNS), dtype=np.int64)
        row = n_ints = n_floats = n_samples = n_data = 0
        data = []
        self._sampler_slots = []  # (sample, first, size) of the samples they write
        for k, rows in enumerate(descriptions):
            slot = frames[rows.frame] if rows.frame is not None else -1
            trajectory = None if rows.constant else trajectory_data(rows)
            kind, keyframes, values = trajectory if trajectory else (NO_TRAJECTORY, 0, None)
            table[k] = (rows.kind, slot, row, rows.n_rows, n_ints, n_floats, n_samples,
                        rows.n_samples, kind, n_data, keyframes)
            if values is not None:
                data.append(values)
                n_data += values.size
            row += rows.n_rows
            n_ints += rows.ints.size
            n_floats += rows.floats.size
            n_samples += rows.n_samples
        self.task_table = table
        self.task_weights = np.array([rows.weight for rows in descriptions], dtype=float)
        self.task_ints = np.concatenate([r.ints for r in descriptions] + [np.zeros(0, np.int64)])
        self.task_floats = np.concatenate([r.floats for r in descriptions] + [np.zeros(0)])
        self.trajectory_data = np.concatenate(data + [np.zeros(0)])
        self.samples = np.zeros(n_samples)
        for k, rows in enumerate(descriptions):
            start = table[k, 6]
            if rows.constant:
                rows.sample(0.0, self.samples[start : start + rows.n_samples])
            elif table[k, 8] == NO_TRAJECTORY:
                self._sampler_slots.append((rows.sample, start, rows.n_samples))

    def _bind_samplers(self) -> None:
        """(sample, its part of ``samples``) of the references :meth:`_read` samples."""
        self.samplers = [(sample, self.samples[first : first + size])
                         for sample, first, size in self._sampler_slots]

    def _contacts(self, robot, contacts, frames, bound_names) -> None:
        """The contact table, floats and buffers, and the layout of their force rows."""
        for contact in contacts:
            if contact.reference is None and contact.kp:  # as Contact.motion_rows does
                contact.set_reference(robot)
        layout = self._layout = _Layout(contacts, list(bound_names))
        self.unloaded = unloaded_force(robot)
        self.contact_names = [contact.name for contact in contacts]
        self.point_starts = layout.point_starts
        self.normals = layout.normals
        self.C = layout.C
        table = np.zeros((len(contacts), _cycle_kernels.CONTACT_COLUMNS), dtype=np.int64)
        floats = []
        offset = 0
        for j, contact in enumerate(contacts):
            table[j] = (frames[contact.frame], layout.point_starts[j], contact.n_points, offset)
            # the reference matters only with kp > 0 (write_contact_motion)
            reference = np.eye(4) if contact.reference is None else contact.reference.homogeneous
            part = np.concatenate(([contact.kp, contact.kd], reference.ravel(),
                                   contact.points.ravel()))
            floats.append(part)
            offset += part.size
        self.contact_table = table
        self.contact_floats = np.concatenate(floats)
        n_forces = layout.normals.shape[0] * 3
        nv = robot.nv
        self.J6 = np.empty((6 * len(contacts), nv))
        self.rhs6 = np.empty(6 * len(contacts))
        self.X = np.zeros((n_forces, 6 * len(contacts)))
        self.J = np.empty((n_forces, nv))
        self.positions = np.empty((n_forces // 3, 3))
        self.origins = np.empty((len(contacts), 3))

    def step(self, controller, t: float, force_bounds, start: float, updated: float, clock):
        """The cycle at time t after ``Robot.update`` (timed from ``start`` to
        ``updated``): the Command, or None when it must be done on the generic path (a
        rank-deficient force map, a failed solve)."""
        robot = controller.robot
        self._read(robot, t)
        rows_done = clock()
        c_lower = self._layout.lower_bounds(force_bounds)
        contacts_done = clock()
        if self.solved_in_call:
            return self._solved_step(controller, t, c_lower,
                                     (start, updated, rows_done, contacts_done), clock)
        levels = self._levels(robot, t, c_lower)
        if levels is None:
            return None
        problem, maps = levels
        built = clock()
        solution = self._backend_solve(controller, problem)
        if solution is None:
            return None
        return self._command(controller, t, solution, maps,
                             (start, updated, rows_done, contacts_done, built, clock()), clock)

    def _backend_solve(self, controller, problem):
        """The solve of ``problem`` by the controller's backend (``Formulation.solve``),
        warm-started from the previous cycle's solution of the same shape, which it then
        replaces; None when it fails (the cycle then runs on the generic path)."""
        shape = (problem.n, self._ends_bytes)
        reuse = controller.warm_start and shape == controller._warm_shape
        warm = controller._warm if reuse else None
        solution = controller.formulation.solve(problem, controller.solver, warm)
        if not (solution.ok and all_finite(solution.x)):
            return None
        controller._warm, controller._warm_shape = solution.active_set, shape
        return solution

    def _solved_step(self, controller, t, c_lower, times, clock):
        """The cycle from the levels on in one compiled call (the module docstring), or
        None for the generic path; ``times``: the clock at the start, after the update,
        the rows and the contacts."""
        robot = controller.robot
        warm = controller._warm if controller.warm_start else None
        warm_n, warm_activity = -1, NO_WARM_START
        if (isinstance(warm, ActiveSet) and warm.key == self._warm_key
                and controller._warm_shape[1] == self._ends_bytes):
            warm_n, warm_activity = controller._warm_shape[0], warm.activity
        x = np.empty(self._n_max)
        violations = np.empty(self._activity_shape[1])
        activity = np.empty(self._activity_shape, dtype=np.int8)
        (status, solve_status, iterations, n, built, solver_end,
         decoded) = _cycle_kernels.red_cycle_solved(
            float(t), self._floats, self._float_layout, self._ints, self._int_layout, robot.q,
            robot.v, robot.com, robot.com_velocity, robot.com_drift, robot.J_com, robot.A,
            robot.parent_dof, robot.b, c_lower, self.rank_threshold, robot.na, self.unloaded,
            DEFAULT_SETTINGS, warm_activity, warm_n, x, violations, activity, self._sides,
            self._flags)
        if status == _red_kernels.OK and solve_status == STATUS_OPTIMAL and decoded.size:
            controller._warm = ActiveSet(self._warm_key, activity)
            controller._warm_shape = (n, self._ends_bytes)
            return self._solved_command(controller, t, x[:n], iterations, violations, decoded,
                                        (*times, built, solver_end), clock)
        # levels that cannot be solved (None, or raises), or a solve not optimal at once:
        # the same levels again, for the backend's own retries (warm abandoned, degraded)
        levels = self._levels(robot, t, c_lower)
        if levels is None:
            return None
        problem, maps = levels
        solution = self._backend_solve(controller, problem)
        if solution is None:
            return None
        return self._command(controller, t, solution, maps, (*times, built, clock()), clock)

    def _read(self, robot, t: float) -> None:
        """The frames' quantities and the references of the cycle that the compiled call
        does not sample itself."""
        robot.read_frames(self.frame_ids, self.frame_H, self.frame_J, self.frame_v,
                          self.frame_drift)
        for sample, out in self.samplers:
            sample(t, out)

    def _levels(self, robot, t, c_lower):
        """(the stacked levels, the maps (B V, B δc, F, f0)) from the compiled call, or
        None for a rank-deficient force map."""
        (status, _, _, _, BV, B_delta_c, _, F, f0, A_x, lower, upper) = (
            _cycle_kernels.red_cycle_levels(
                float(t), self.task_table, self.task_weights, self.task_ints, self.task_floats,
                self.trajectory_data, self.samples, self.contact_table, self.contact_floats,
                self.frame_H, self.frame_J, self.frame_v, self.frame_drift, robot.q, robot.v,
                robot.com, robot.com_velocity, robot.com_drift, robot.J_com, robot.A,
                robot.parent_dof, robot.b, self.C, c_lower, self.rank_threshold,
                self.level_ends, self.E, self.E_tau, self.E_f, self.task_lower,
                self.task_upper, self.J6, self.rhs6, self.origins, self.X, self.J,
                self.positions))
        if not self._levels_usable(status, A_x, lower, upper):
            return None
        problem = StackedProblem(A_x, lower, upper, self.level_ends, self.names)
        return problem, (BV, B_delta_c, F, f0)

    def _levels_usable(self, status, A_x, lower, upper) -> bool:
        """Whether the compiled levels can be solved (False: a rank-deficient force map,
        for the generic path); raises for an inertia that is not positive definite and,
        naming the level and row, for invalid levels."""
        if status == _red_kernels.NOT_POSITIVE_DEFINITE:
            raise FactorizationError(NOT_POSITIVE_DEFINITE_MESSAGE)
        if status == _red_kernels.FORCE_RANK_DEFICIENT:
            return False
        if status == _red_kernels.INVALID_LEVELS:  # raises
            validate_stacked(A_x, lower, upper, self.level_ends, self.names)
        return True

    def _solved_command(self, controller, t, x, iterations, violations, decoded, times,
                        clock) -> Command:
        """The Command of an optimal solve in the compiled call: :meth:`_command` without
        its Solution, the levels' violations and the command's parts sliced straight from
        the call's outputs (``decoded``: q̈, τ, f, the wrenches, the CoPs and the ZMP in
        one array; a cycle's Python is a good part of its time)."""
        qdd_part, tau_part, f_part, wrench_part, cop_part = self._decoded_parts
        qdd, tau, zmp = decoded[qdd_part], decoded[tau_part], decoded[self._decoded_zmp:]
        points = decoded[f_part].reshape(-1, 3)
        wrenches, cops = decoded[wrench_part].reshape(-1, 6), decoded[cop_part].reshape(-1, 3)
        forces = {name: points[a:b] for name, a, b in self._point_blocks}
        reports = [LevelReport(name, violations[a:b]) for name, a, b in self._task_levels]
        timings = _timings(times, clock())
        names = self.contact_names
        force_level, force_rows = self._force_level
        return Command(
            t=t, qdd=qdd, tau=tau, forces=forces, wrenches=dict(zip(names, wrenches)),
            cops=dict(zip(names, cops)), zmp=zmp, levels=reports,
            hard_levels=[LevelReport(force_level, violations[:force_rows])], timings=timings,
            status="OPTIMAL", iterations=iterations, ok=True,
            formulation=controller.formulation.name, x=x, compiled=True,
        )

    def _command(self, controller, t, solution, maps, times, clock) -> Command:
        """The Command of the cycle from the backend's solution, decoded by one compiled
        call from ``maps`` (B V, B δc, F, f0); ``times``: the clock at the start, after the
        update, the rows, the contacts, the levels and the solve."""
        robot = controller.robot
        BV, B_delta_c, F, f0 = maps
        qdd, tau, f, wrenches, cops, zmp = _cycle_kernels.red_cycle_decode(
            BV, B_delta_c, robot.A, robot.b, self.J, F, f0, solution.x, robot.na,
            self.positions, self.normals, self.point_starts, self.origins, self.unloaded)
        names = self.contact_names
        forces = self._layout.split(f)
        violations = solution.violations
        level_names = self.names
        reports = [LevelReport(level_names[k], violations[k]) for k in range(1, len(level_names))]
        return Command(
            t=t, qdd=qdd, tau=tau, forces=forces, wrenches=dict(zip(names, wrenches)),
            cops=dict(zip(names, cops)), zmp=zmp, levels=reports,
            hard_levels=[LevelReport(level_names[0], violations[0])],
            timings=_timings(times, clock()), status=solution.status,
            iterations=solution.iterations, ok=True, formulation=controller.formulation.name,
            skipped=solution.skipped, x=solution.x, compiled=True,
        )


def _timings(times, end: float) -> Timings:
    """The Timings of a cycle from ``times`` (the clock at the start, after the update,
    the rows, the contacts, the levels and the solve) and the clock at its ``end``."""
    start, updated, rows_done, contacts_done, built, solver_end = times
    solver_time = solver_end - built
    phases = {
        "robot_update": updated - start, "task_rows": rows_done - updated,
        "contacts": contacts_done - rows_done, "levels": built - contacts_done,
        "decode": end - solver_end,
    }
    return Timings(formulation=end - start - solver_time, solver=solver_time, phases=phases)
