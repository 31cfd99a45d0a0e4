"""The control loop's entry point: state in, torques (and all the rest) out.

``Controller.step(q, v, t)`` runs one cycle, the same steps for every stack whatever its
tasks are (the names are the keys of ``Command.timings.phases``):

1. ``robot_update``: ``robot.update(q, v)`` (Pinocchio: A, b, Jacobians, drifts, COM);
2. ``task_rows``: every task writes its rows on (q̈, τ, f) into its slice of the stacked
   rows of the stack's plan (:class:`dynstack.plan.StackPlan`, made again only when the
   levels, their tasks or the contacts change);
3. ``contacts``: the active contacts evaluated (J6, corrector, point map X, C f ≥ c);
4. ``levels``: the formulation's maps and hard levels, and every level on x stacked
   in one array (``Formulation.build_levels``);
5. the solver call (timed apart: the paper's "solver" cost);
6. ``decode``: q̈, τ, point forces, wrenches, CoP/ZMP and per-level violations.

A formulation may do the contact rows and 4 to 6 in one compiled call
(``Formulation.fused_cycle``: RED with the ``active_set`` backend); a cycle that call
cannot finish is done by 4 to 6.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from threadpoolctl import threadpool_limits

from dynstack.command import Command, LevelReport, Timings
from dynstack.formulations import make_formulation, project_rows
from dynstack.hqp import SOLVERS, Level, row_violation, validate_levels
from dynstack.level_fade import LevelFade
from dynstack.plan import StackPlan
from dynstack.robot.model import all_finite
from dynstack.stack import Stack, _close_matches
from dynstack.tasks.base import LayoutChanged, TaskRows


CONTACT_TRANSITION_TIME = 0.1
"""Default duration (s) of a smooth contact release (:meth:`Controller.release_contact`)."""

TRANSITION_TIME_TOLERANCE = 1e-9
"""Relative slack on the end of a contact transition (control times i·dt are rounded)."""


@dataclass
class _Transition:
    """A contact being released ("release") or made ("make") with a force ramp."""

    kind: str
    duration: float
    start: float | None = None
    initial: float = 0.0


class SolverFailure(RuntimeError):
    """The solver failed and no safe fallback exists (or the controller is strict)."""


HARD_LEVEL_TOLERANCE = 1e-6
"""Relative violation below which a failed solve's best point counts as meeting a hard level."""


def _meets(levels, x) -> bool:
    """True when x violates none of ``levels`` by more than HARD_LEVEL_TOLERANCE."""
    for level in levels:
        value = level.A @ x
        scale = 1.0 + np.abs(np.where(np.isfinite(level.lower), level.lower, 0.0)).max(initial=0.0)
        if np.abs(row_violation(value, level.lower, level.upper)).max(initial=0.0) > HARD_LEVEL_TOLERANCE * scale:
            return False
    return True


def pin_blas_to_one_thread() -> None:
    """Limit every BLAS of the process (numpy's and scipy's OpenBLAS) to one thread.

    The matrices of a control cycle are small (tens of rows): a second BLAS thread
    only adds synchronisation, and on a loaded 2-core machine a 38 × 38 triangular
    solve was seen to take 7 ms instead of tens of µs. Called by the Controller unless
    ``single_thread_blas=False``.
    """
    threadpool_limits(limits=1, user_api="blas")


class Controller:
    """Whole-body inverse dynamics of ``robot`` as a strict hierarchy of task levels.

    Args:
        robot: a :class:`dynstack.Robot`.
        formulation: ``"red"`` (Sec. III), ``"hqp"`` (Sec. II-C) or ``"pinv"`` (Sec. II-B).
        solver: the HQP backend (``"active_set"``, ``"daqp"``, ``"cascade"``); ignored by pinv.
        stack: an optional :class:`Stack` to start from.
        warm_start: reuse the last cycle's active set when the problem keeps its shape.
        single_thread_blas: pin BLAS to one thread (see :func:`pin_blas_to_one_thread`).
        strict: raise :class:`SolverFailure` when the solver fails, instead of falling back.
        fallback_damping: gain K of the safe fallback's damping level q̈ = −K q̇.
        dt: the control period (s), optional. With it, ``step(q, v)`` without ``t`` runs
            at the controller's own clock: 0 at the first step, then ``dt`` more at each;
            without it ``t`` is required (time never stands still silently: contact
            ramps and trajectories read it).

        **formulation_options: passed to the formulation (e.g. ``rank_threshold``,
            ``drop_inequalities`` for pinv, ``minimize_torque`` for hqp).

    Solver failures (iteration cap, numerical breakdown, non-finite x) never raise in
    the loop unless ``strict``. The command is then flagged (``ok=False``, ``fallback``
    set) and is, in this order of preference: ``"best_point"``, the solver's best point
    when it is finite and meets the hard levels (the formulation's dynamics, contact and
    force inequality; e.g. a cap hit in the explicit HQP's trailing τ = 0 level);
    ``"damping"``, the hard levels alone followed by q̈ = −K q̇ on the actuated joints,
    solved cold; ``"previous_command"``, the last command returned. With none of these
    (a failure on the first cycle) :class:`SolverFailure` is raised.

    Contacts can be switched abruptly (:meth:`add_contact`, :meth:`remove_contact`) or
    smoothly: :meth:`release_contact` bounds the contact's total normal force by a
    ramp from its current value down to 0 over ``duration`` and removes the contact at
    the end; ``add_contact(..., ramp=duration)`` bounds it by a ramp from 0 up to the
    robot's weight. The bound is a row of the force inequality (a hard level).
    """

    def __init__(self, robot, formulation: str = "red", solver: str = "active_set",
                 stack: Stack | None = None, warm_start: bool = True,
                 single_thread_blas: bool = True, strict: bool = False,
                 fallback_damping: float = 10.0, dt: float | None = None,
                 **formulation_options):
        if solver not in SOLVERS:
            raise ValueError(f"solver {solver!r} is unknown, expected one of {SOLVERS}")
        if dt is not None and not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
        if single_thread_blas:
            pin_blas_to_one_thread()
        if not fallback_damping >= 0:
            raise ValueError(f"fallback_damping must be >= 0, got {fallback_damping!r}")
        self.strict = strict
        self.fallback_damping = float(fallback_damping)
        self._previous: Command | None = None
        self.robot = robot
        self.formulation = make_formulation(formulation, **formulation_options)
        self.solver = solver
        self.stack = stack if stack is not None else Stack()
        self.contacts: dict = {}
        self.warm_start = warm_start
        self.dt = None if dt is None else float(dt)
        self._clock = 0.0
        self._warm = None
        self._warm_shape = None
        self._plan: StackPlan | None = None
        self._fused = None
        self._new_contacts: list = []
        self._transitions: dict[str, _Transition] = {}
        self._fades: dict[str, LevelFade] = {}

    # -- contacts -------------------------------------------------------------------------
    def add_contact(self, contact, keep_reference: bool = False, ramp: float = 0.0) -> None:
        """Activate ``contact`` from the next step on.

        The placement its corrector holds is taken at that step (the contact is made
        where the body is), unless ``keep_reference`` keeps the one it already has.
        With ``ramp`` > 0 (seconds) the contact's normal force is bounded by a ramp from
        0 to the robot's weight over that time (no force jump when the contact is made).
        """
        if contact.name in self.contacts:
            raise ValueError(f"a contact named {contact.name!r} is already active")
        if not ramp >= 0:
            raise ValueError(f"ramp must be >= 0 seconds, got {ramp!r}")
        self.contacts[contact.name] = contact
        if not keep_reference:
            self._new_contacts.append(contact)
        if ramp > 0:
            self._transitions[contact.name] = _Transition("make", float(ramp))

    def release_contact(self, name: str, duration: float = CONTACT_TRANSITION_TIME) -> None:
        """Drive the contact's normal force to zero over ``duration`` s, then remove it."""
        if name not in self.contacts:
            raise ValueError(f"no active contact named {name!r}{_close_matches(name, self.contacts)}")
        if not duration > 0:
            raise ValueError(f"duration must be > 0 seconds, got {duration!r} (use remove_contact)")
        self._transitions[name] = _Transition("release", float(duration))

    def remove_contact(self, name: str):
        """Deactivate and return the contact called ``name`` (abruptly)."""
        if name not in self.contacts:
            raise ValueError(f"no active contact named {name!r}{_close_matches(name, self.contacts)}")
        self._transitions.pop(name, None)
        return self.contacts.pop(name)

    def _normal_force_bounds(self, t: float) -> dict[str, float]:
        """The ramps of the contacts in transition at time t (removing released ones)."""
        bounds = {}
        weight = self.robot.mass * float(np.linalg.norm(self.robot.gravity))
        for name, transition in list(self._transitions.items()):
            if transition.start is None:
                transition.start = t
                previous = self._previous
                if previous is not None and name in previous.forces:
                    contact = self.contacts[name]
                    transition.initial = contact.normal_force(previous.forces[name])
                else:
                    transition.initial = weight
            fraction = (t - transition.start) / transition.duration
            if fraction >= 1.0 - TRANSITION_TIME_TOLERANCE:  # sampled times: i·dt rounds
                del self._transitions[name]
                if transition.kind == "release":
                    self.contacts.pop(name)
                continue
            if transition.kind == "release":
                bounds[name] = max(transition.initial, 0.0) * (1.0 - fraction)
            else:
                bounds[name] = weight * fraction
        return bounds

    # -- stack ----------------------------------------------------------------------------
    def push_level(self, name: str, tasks, fade_in: float = 0.0, damping: float = 0.0):
        """Append a task level of lowest priority (a task or a list of tasks), at once or
        fading in over ``fade_in`` s (:mod:`dynstack.level_fade`); ``damping`` λ > 0
        makes it a damped level (:class:`dynstack.stack.TaskLevel`)."""
        fade = self._fade("in", fade_in)
        return self._faded_in(self.stack.push(name, tasks, damping), fade)

    def insert_level(self, name: str, tasks, before: str | None = None, after: str | None = None,
                     fade_in: float = 0.0, damping: float = 0.0):
        """Insert a task level just before or just after the level called ``before``/``after``,
        at once or fading in over ``fade_in`` s, damped by ``damping``."""
        if (before is None) == (after is None):
            raise ValueError("give exactly one of before= or after=")
        position = self.stack.index(before) if before is not None else self.stack.index(after) + 1
        fade = self._fade("in", fade_in)
        return self._faded_in(self.stack.insert(position, name, tasks, damping), fade)

    def remove_level(self, name: str, fade_out: float = 0.0):
        """Remove and return the task level called ``name``: at once, or over ``fade_out``
        s, its rows relaxed until they no longer bind (:mod:`dynstack.level_fade`); it is
        then removed by the cycle that ends the fade."""
        if fade_out:
            level = self.stack[name]
            self._fades[name] = self._fade("out", fade_out)
            return level
        self._fades.pop(name, None)
        return self.stack.remove(name)

    def _fade(self, kind: str, duration: float) -> LevelFade | None:
        return LevelFade(kind, float(duration)) if duration else None

    def _faded_in(self, level, fade: LevelFade | None):
        if fade is not None:
            self._fades[level.name] = fade
        return level

    def _end_fades(self, t: float) -> None:
        """Forget the fades that end at t, removing the levels that faded out."""
        for name, fade in list(self._fades.items()):
            if fade.done(t):
                del self._fades[name]
                if fade.kind == "out" and name in self.stack.names:
                    self.stack.remove(name)

    def _relax_fading_levels(self, plan, t: float, force_bounds) -> None:
        """Widen the bounds of the fading levels around their values at the solution of
        this cycle's stack without them (:class:`~dynstack.level_fade.LevelFade`); that
        of the previous command when nothing else is left or that solve fails."""
        for name in [name for name in self._fades if name not in plan.names]:
            del self._fades[name]  # removed from the stack by other means
        if not self._fades:
            return
        free = self._solution_without(plan, self._fades, force_bounds)
        if free is None:
            previous = self._previous
            if previous is None:
                return
            free = previous.qdd, previous.tau, previous.forces
        values = self._row_values(plan, *free)
        for name, fade in self._fades.items():
            rows = self._level_slice(plan, name)
            fade.relax(t, plan.lower[rows], plan.upper[rows], values[rows])

    @staticmethod
    def _level_slice(plan, name: str) -> slice:
        """The stacked rows of level ``name`` in the plan."""
        k = plan.names.index(name)
        return slice(int(plan.level_ends[k]), int(plan.level_ends[k + 1]))

    @staticmethod
    def _row_values(plan, qdd, tau, forces) -> np.ndarray:
        """E q̈ + E_tau τ + E_f f of every stacked row; ``forces``: contact name -> its block
        of f (a contact missing from it carries none)."""
        values = plan.E @ qdd
        if plan.needs_tau:
            values += plan.E_tau @ tau
        if plan.needs_forces:
            f = np.concatenate([np.ravel(forces.get(contact.name, np.zeros(contact.n_forces)))
                                for contact in plan.contact_set.contacts])
            values += plan.E_f @ f
        return values

    def _solution_without(self, plan, names, force_bounds):
        """(q̈, τ, forces) of this cycle's stack without the levels ``names``, solved cold;
        None when no other level is left or that solve fails."""
        keep = [k for k, name in enumerate(plan.names) if name not in names]
        if not keep:
            return None
        contact_set = plan.contact_set
        contact_set.update(self.robot, force_bounds)
        problem, levels = self.formulation.build_levels(
            self.robot, contact_set, [plan.level_rows[k] for k in keep],
            [plan.names[k] for k in keep], plan.needs_tau, plan.needs_forces)
        solution = self.formulation.solve(plan.damped(levels, keep), self.solver, None)
        if not (solution.ok and all_finite(solution.x)):
            return None
        qdd, tau, f = self.formulation.decode(problem, solution.x)
        return qdd, tau, contact_set.split(f)

    # -- the cycle ------------------------------------------------------------------------
    def step(self, q, v, t: float | None = None) -> Command:
        """One control cycle at state (q, v), time t (see the module docstring); ``t``
        defaults to the controller's clock when it has a ``dt``."""
        if len(self.stack) == 0:
            raise ValueError("the stack is empty: push at least one task level before step()")
        if t is None:
            if self.dt is None:
                raise ValueError("step() needs the time t (or give the Controller dt= to "
                                 "keep its own clock)")
            t = self._clock
        t = float(t)
        clock = time.perf_counter
        start = clock()
        robot = self.robot
        robot.update(q, v)
        if self.dt is not None:
            self._clock = t + self.dt
        for contact in self._new_contacts:
            if contact.name in self.contacts:
                contact.set_reference(robot)
        self._new_contacts.clear()
        updated = clock()
        if self._fades:
            self._end_fades(t)
        force_bounds = self._normal_force_bounds(t) if self._transitions else None
        plan = self._planned(tuple(sorted(force_bounds)) if force_bounds else (), force_bounds)
        try:
            plan.write_task_rows(robot, self.contacts, t)
        except LayoutChanged:
            self._plan = None
            plan = self._planned(plan.contact_set.bound_names, force_bounds)
            try:
                plan.write_task_rows(robot, self.contacts, t)
            except LayoutChanged as error:  # its layout and its rows of one cycle differ
                raise ValueError(f"{error}: its compute() gave different layouts at two "
                                 "calls of the same cycle") from None
        if self._fades:
            self._relax_fading_levels(plan, t, force_bounds)
        rows_done = clock()
        # a fused call writes the contact rows itself
        plan.contact_set.update(robot, force_bounds, write_rows=self._fused is None)
        contacts_done = clock()
        times = (start, updated, rows_done, contacts_done)
        command = None
        if self._fused is not None:
            command = self._fused_step(plan, t, times, clock)
        if command is None:
            command = self._step(plan, t, times, clock)
        self._previous = command
        return command

    def _planned(self, bound_names: tuple, force_bounds) -> StackPlan:
        """The plan of the stack and contacts (made again when they changed)."""
        plan = self._plan
        if plan is None or not plan.fits(self.stack, self.contacts, bound_names):
            plan = self._plan = StackPlan(self.robot, self.stack, self.contacts, bound_names,
                                          force_bounds)
            self._fused = self.formulation.fused_cycle(self.robot, plan, self.solver)
        return plan

    def _fused_step(self, plan, t: float, times, clock) -> Command | None:
        """Levels, solve and decoding in the formulation's one call, warm-started from the
        last cycle; None when that call cannot finish the cycle (:meth:`_step` then does)."""
        fused = self._fused
        warm, warm_n = (self._warm, self._warm_shape[0]) if (
            self.warm_start and self._warm_shape is not None
            and self._warm_shape[1] == fused.ends_bytes) else (None, -1)
        result = fused.run(self.robot, plan, warm, warm_n)
        if result is None:
            return None
        x, violations, iterations, n, decoded, built, solved, activity = result
        self._warm, self._warm_shape = activity, (n, fused.ends_bytes)
        qdd_part, tau_part, f_part, wrench_part, cop_part = fused.parts
        reports = [LevelReport(name, violations[rows]) for name, rows in fused.level_slices]
        return self._command(
            plan, t, x, decoded[qdd_part], decoded[tau_part], decoded[f_part],
            decoded[wrench_part].reshape(-1, 6), decoded[cop_part].reshape(-1, 3),
            decoded[fused.zmp_start:], reports[:1], reports[1:], "OPTIMAL", iterations, [], None,
            (*times, built, solved), clock)

    def _step(self, plan, t: float, times, clock) -> Command:
        """Levels, solve (with the fallbacks) and decoding, each by the formulation."""
        robot, contact_set = self.robot, plan.contact_set
        try:
            problem, levels = self.formulation.build_levels(
                robot, contact_set, plan.level_rows, plan.names, plan.needs_tau,
                plan.needs_forces)
        except ValueError:  # invalid levels: name the task that made them so, if one did
            plan.raise_for_invalid_task()
            raise
        levels = plan.damped(levels)
        built = clock()
        shape = (levels.n, levels.ends.tobytes())
        warm = self._warm if (self.warm_start and shape == self._warm_shape) else None
        solution = self.formulation.solve(levels, self.solver, warm)
        fallback = None
        if not (solution.ok and all_finite(solution.x)):
            solution, fallback = self._fallback(problem, solution)
        solved = clock()
        self._warm, self._warm_shape = ((solution.active_set, shape) if fallback is None
                                        else (None, None))
        if fallback == "previous_command":
            return self._repeat_previous(t, solution.status, solved - built, solved - times[0])
        qdd, tau, f = self.formulation.decode(problem, solution.x)
        if contact_set.n_contacts:
            wrenches, cops, zmp = contact_set.diagnostics(f)
        else:
            wrenches, cops, zmp = np.zeros((0, 6)), np.zeros((0, 3)), None
        # every level's rows at x: on x the rows of a task level are its physical rows
        # E_qdd q̈ + E_tau τ + E_f f, shifted by the maps' offsets, so this is their violation
        violations = solution.violations if fallback is None else None
        if violations is None:
            violations = levels.violations(solution.x)
        reports = [LevelReport(name, values) for name, values in zip(levels.names, violations)]
        n_hard = len(problem.hard_levels)
        return self._command(plan, t, solution.x, qdd, tau, f, wrenches, cops, zmp,
                             reports[:n_hard], reports[n_hard : n_hard + len(plan.names)],
                             solution.status, solution.iterations,
                             solution.skipped, fallback, (*times, built, solved), clock,
                             ok=solution.ok)

    def _command(self, plan, t, x, qdd, tau, f, wrenches, cops, zmp, hard_reports,
                 task_reports, status, iterations, skipped, fallback, times, clock,
                 ok=True) -> Command:
        """The Command of a cycle, with the violations of the formulation's hard levels and
        of the stack's task levels; ``times``: the clock at the start, after the update,
        the rows, the contacts, the levels and the solve."""
        contact_set = plan.contact_set
        names = [contact.name for contact in contact_set.contacts]
        forces = contact_set.split(f)
        start, updated, rows_done, contacts_done, built, solved = times
        end = clock()
        solver_time = solved - built
        phases = {
            "robot_update": updated - start, "task_rows": rows_done - updated,
            "contacts": contacts_done - rows_done, "levels": built - contacts_done,
            "decode": end - solved,
        }
        return Command(
            t=t, qdd=qdd, tau=tau, forces=forces, wrenches=dict(zip(names, wrenches)),
            cops=dict(zip(names, cops)), zmp=zmp, levels=task_reports, hard_levels=hard_reports,
            timings=Timings(formulation=end - start - solver_time, solver=solver_time,
                            phases=phases),
            status=status, iterations=iterations, ok=ok and fallback is None,
            formulation=self.formulation.name, skipped=skipped, x=x, fallback=fallback,
        )

    def _fallback(self, problem, failed):
        """A safe substitute for a failed solution (see the class docstring)."""
        status = failed.status
        if self.strict:
            raise SolverFailure(f"{self.formulation.name}/{self.solver} failed: {status}")
        if np.isfinite(failed.x).all() and _meets(problem.hard_levels, failed.x):
            return failed, "best_point"
        robot = self.robot
        actuated = np.zeros((robot.na, robot.nv))
        actuated[:, robot.nv - robot.na :] = np.eye(robot.na)
        target = -self.fallback_damping * robot.v[robot.nv - robot.na :]
        damping = TaskRows.unchecked(E_qdd=actuated, lower=target, upper=target)
        A_x, lower, upper = project_rows(damping, problem.maps, problem.contact_set.force_slices)
        safe_levels = list(problem.hard_levels) + [Level(A_x, lower, upper, name="fallback damping")]
        safe = self.formulation.solve(validate_levels(safe_levels), self.solver, None)
        if safe.ok and np.isfinite(safe.x).all():
            safe.status = status
            safe.iterations += failed.iterations
            return safe, "damping"
        if self._previous is not None:
            return failed, "previous_command"
        raise SolverFailure(f"{self.formulation.name}/{self.solver} failed on the first cycle: {status}")

    def _repeat_previous(self, t, status, solver_time, total) -> Command:
        previous = self._previous
        return Command(
            t=t, qdd=previous.qdd, tau=previous.tau, forces=previous.forces,
            wrenches=previous.wrenches, cops=previous.cops, zmp=previous.zmp,
            levels=previous.levels, hard_levels=previous.hard_levels,
            timings=Timings(formulation=total - solver_time, solver=solver_time),
            status=status, iterations=0, ok=False, formulation=self.formulation.name,
            skipped=previous.skipped, x=previous.x, fallback="previous_command",
        )
