"""One run of a sweep: a pure function from a :class:`Variation` to one row of results.

:func:`run_variation` builds the scenario the variation names (:func:`build_run`), runs it
in MuJoCo with the push (:func:`dynstack.sim.mujoco.run_in_mujoco`) and reduces the log
to the row's figures (:func:`row_figures`); a run stops at the cycle where the robot
fell (:func:`dynstack.sweep.survival.fallen`: its verdict is then reached, and the
figures are those of the run up to it). ``dynstack run SCENARIO --sim mujoco --push``
goes through the same :func:`row_figures`, so a sweep's row and a direct run agree by
construction of the same code (the tests still compare them).

Columns of a row, after the variation's own (:mod:`dynstack.sweep.grid`):

==========================  ===============================================================
``key``                     :meth:`Variation.key`, what a resumed sweep skips
``survived``                :func:`dynstack.sweep.survival.verdict` (False on an error)
``reason``, ``fail_time``   the first failed condition and when (s); "" and NaN otherwise
``push_impulse``            force × duration, N·s
``capture_bound``           m ω d(u) at the push start (:mod:`dynstack.sweep.capture`), N·s,
                            from the true mass, the COM and the controller's support points
``bound_fraction``          push_impulse / capture_bound
``max_slip``                largest horizontal slip of a contact frame, m
``zmp_excursion``           largest distance of MuJoCo's measured ZMP from where it was at
                            the push start, m
``zmp_error_max``           largest |measured − predicted ZMP|, m
``effort_ratio_max``        largest |τ_i| / effort_i commanded (the efforts of the run,
                            × ``effort_scale``)
``cycle_us_median``         median formulation + solver time of a control cycle, µs
``base_drop``               base height at t = 0 minus its lowest, m
``cycles``                  control cycles run
``error``                   the exception's type and text (None when the run finished)
``run_seconds``             wall time of the run, s
==========================  ===============================================================
"""

from __future__ import annotations

import math
import time
import traceback

import numpy as np
import pinocchio as pin

from dynstack.sim.push import Push
from dynstack.sweep.capture import capture_bound
from dynstack.sweep.grid import STACKS, SUPPORTS, Variation
from dynstack.sweep.survival import fallen, verdict

#: 1/s, the hip strategy's damping of the horizontal linear momentum (ḣ = −kd h).
HIP_KD = 10.0
HIP_LEVEL = "hip_strategy"
#: 1/s, the ``hip_arms`` stack's damping of the angular momentum about the horizontal axes
HIP_ANGULAR_KD = 5.0
HIP_ANGULAR_LEVEL = "hip_angular"
HAND_LEVELS = ("right_hand", "left_hand")
#: s, how long before the push the hip level and the pressure margin come (the scenario
#: is then at rest)
LEAD = 0.5
SOLE_NAMES = ("left_sole", "right_sole")
FIGURES = ("survived", "reason", "fail_time", "push_impulse", "capture_bound",
           "bound_fraction", "max_slip", "zmp_excursion", "zmp_error_max", "effort_ratio_max",
           "cycle_us_median", "base_drop", "cycles")


def scaled_robot(robot, mass_scale: float = 1.0, effort_scale: float = 1.0):
    """A copy of ``robot`` whose Pinocchio model has every body's mass and rotational
    inertia multiplied by ``mass_scale`` (the same URDF, so MuJoCo keeps the true ones)
    and every joint's effort limit by ``effort_scale`` (``Robot.effort_limit``, which
    both the controller's ``TorqueLimits`` and MuJoCo's motors take). ValueError unless
    both are positive and finite."""
    from dynstack.robot.model import Robot
    for name, scale in (("mass_scale", mass_scale), ("effort_scale", effort_scale)):
        if not (math.isfinite(scale) and scale > 0):
            raise ValueError(f"{name} must be a positive number, got {scale!r}")
    model = pin.Model(robot.model)
    for j, inertia in enumerate(model.inertias):
        model.inertias[j] = pin.Inertia(inertia.mass * mass_scale, inertia.lever,
                                        inertia.inertia * mass_scale)
    efforts = np.array(model.effortLimit)
    efforts[robot.nv - robot.na:] *= effort_scale  # the actuated dofs (a free flyer has none)
    model.effortLimit = efforts
    copy = Robot(robot.name, model, robot.q_ref, robot.frames, robot.surfaces,
                 urdf_path=robot.urdf_path, package_dirs=robot.package_dirs, notes=robot.notes)
    copy.source = robot.source
    return copy


def _scale_gains(scenario, scale: float) -> None:
    """kp × scale, kd × √scale on every task of the stack and of the scenario's tracked
    (and held) tasks."""
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"gain_scale must be a positive number, got {scale!r}")
    tasks = [task for level in scenario.controller.stack for task in level.tasks]
    tasks += list(scenario.tracked_tasks)
    for task in {id(t): t for t in tasks}.values():
        for name, factor in (("kp", scale), ("kd", math.sqrt(scale))):
            if name in vars(task):
                setattr(task, name, np.asarray(vars(task)[name]) * factor)


def _set_support(scenario, support: str) -> None:
    """Replace the active sole contacts by the ankle rectangles or the full soles (same
    force model, friction, gains and name); the scenario's own references to them follow."""
    from dynstack.contacts import Contact
    from dynstack.scenarios.waist import ankle_support
    controller, robot = scenario.controller, scenario.robot
    for name in [n for n in controller.contacts if n in SOLE_NAMES]:
        old = controller.remove_contact(name)
        options = dict(mu=old.mu, kp=old.kp, kd=old.kd, friction=old.friction)
        model = getattr(scenario, "contact_model", "points")
        new = (ankle_support(robot, name, model=model, **options) if support == "ankle"
               else Contact.from_surface(robot, name, model=model, **options))
        controller.add_contact(new)
        for attribute, value in list(vars(scenario).items()):
            if value is old:
                setattr(scenario, attribute, new)


def _insert_hip_level(scenario) -> None:
    """A level that damps the horizontal linear momentum (:class:`MomentumTask`, linear
    x, y, reference 0), above the task levels (right before the first hand level, else
    right after the limits): the levels below it, and the angular momentum, are what it
    may use to stop the COM, the trunk rotating (a hip strategy)."""
    from dynstack.scenarios.base import TORQUE_LIMITS_LEVEL
    from dynstack.tasks.momentum import MomentumTask
    controller = scenario.controller
    names = controller.stack.names
    task = MomentumTask(scenario.robot, kd=HIP_KD, mask=(1, 1, 0, 0, 0, 0), name=HIP_LEVEL)
    if "right_hand" in names:
        controller.insert_level(HIP_LEVEL, task, before="right_hand")
    else:
        after = "joint_limits" if "joint_limits" in names else TORQUE_LIMITS_LEVEL
        controller.insert_level(HIP_LEVEL, task, after=after)


def _insert_arms_levels(scenario) -> None:
    """The ``hip_arms`` stack, after :func:`_insert_hip_level`: a level that damps the
    angular momentum about the horizontal axes (:class:`MomentumTask`, angular x, y,
    reference 0, kd HIP_ANGULAR_KD), then the hands' levels, moved there from above the
    COM, all three right above the ``damping`` level (at the end of the stack without
    one). The arms are then free for the levels above (the hip level, the COM, the waist)
    to swing, and the angular momentum the hip level spends is brought back to 0 below
    them, before the posture."""
    from dynstack.tasks.momentum import MomentumTask
    controller = scenario.controller
    task = MomentumTask(scenario.robot, kd=HIP_ANGULAR_KD, mask=(0, 0, 0, 1, 1, 0),
                        name=HIP_ANGULAR_LEVEL)
    levels = [(HIP_ANGULAR_LEVEL, task)]
    levels += [(name, controller.remove_level(name).tasks) for name in HAND_LEVELS
               if name in controller.stack.names]
    for name, tasks in levels:
        if "damping" in controller.stack.names:
            controller.insert_level(name, tasks, before="damping")
        else:
            controller.push_level(name, tasks)


def _insert_hip_arms_levels(scenario) -> None:
    """The ``hip_arms`` stack: :func:`_insert_hip_level`, then :func:`_insert_arms_levels`."""
    _insert_hip_level(scenario)
    _insert_arms_levels(scenario)


def _from_time(scenario, start: float, change) -> None:
    """Call ``change(scenario)`` once, at ``start`` s: at once when ``start`` ≤ 0, else
    after the scenario's own ``on_cycle`` of the first cycle at or after it."""
    if start <= 0:
        change(scenario)
        return
    scenario_cycle = scenario.on_cycle
    done = []

    def on_cycle(t: float) -> None:
        scenario_cycle(t)
        if t >= start and not done:
            done.append(t)
            change(scenario)
    scenario.on_cycle = on_cycle


def _set_pressure_margin(scenario, f_min: float) -> None:
    """Every active point contact's normal forces n · f_i ≥ ``f_min`` (``Contact.f_min``):
    each sole corner keeps a load, so the pressure stays off the soles' edges and no
    sole is left unloaded. ValueError for a surface contact (its f_min bounds the
    total normal force, not the corners')."""
    from dynstack.surface_contact import SurfaceContact
    contacts = list(scenario.controller.contacts.values())
    surfaces = [c.name for c in contacts if isinstance(c, SurfaceContact)]
    if surfaces:
        raise ValueError(f"f_min bounds the corner forces of point contacts; {surfaces} "
                         "are surface contacts (contact_model 'points' needed)")
    for contact in contacts:
        contact.f_min = f_min


def adapt_scenario(scenario, support: str = "scenario", stack: str = "paper",
                   gain_scale: float = 1.0, push_start: float = 0.0,
                   f_min: float = 0.0) -> None:
    """Apply a variation's support, stack, gains and pressure margin to a built scenario
    (module :mod:`dynstack.sweep.grid`). The hip level (:func:`_insert_hip_level`; for
    ``hip_arms`` with :func:`_insert_arms_levels`) and ``f_min`` on the contacts active
    then (:func:`_set_pressure_margin`) come LEAD s before ``push_start`` (at once when
    that is before t = 0): the hip level holds the COM still, and a loaded corner cannot
    be released, so neither may act while the scenario still moves its COM or lifts a
    foot. ValueError on an unknown support or stack, or a negative f_min."""
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {SUPPORTS}, got {support!r}")
    if stack not in STACKS:
        raise ValueError(f"stack must be one of {STACKS}, got {stack!r}")
    if not (math.isfinite(f_min) and f_min >= 0):
        raise ValueError(f"f_min must be a number of newtons >= 0, got {f_min!r}")
    if support != "scenario":
        _set_support(scenario, support)
    if stack != "paper":
        _from_time(scenario, push_start - LEAD,
                   _insert_hip_level if stack == "hip" else _insert_hip_arms_levels)
    if f_min > 0:
        _from_time(scenario, push_start - LEAD,
                   lambda scenario: _set_pressure_margin(scenario, f_min))
    if gain_scale != 1.0:
        _scale_gains(scenario, gain_scale)


def build_run(variation: Variation):
    """(scenario, push, MuJoCo settings, true mass) of ``variation`` (ValueError on a bad
    parameter)."""
    from dynstack.robot import load_robot
    from dynstack.scenarios import make
    from dynstack.sim.mujoco_model import ContactSettings
    v = variation
    if v.support not in SUPPORTS:  # before the scenario is built
        raise ValueError(f"support must be one of {SUPPORTS}, got {v.support!r}")
    if not (math.isfinite(v.friction) and v.friction > 0):
        raise ValueError(f"friction must be a positive number, got {v.friction!r}")
    push = Push(v.push_force, v.push_direction, v.push_start, v.push_duration)
    robot = load_robot(v.robot)
    mass = robot.mass
    if (v.mass_scale, v.effort_scale) != (1.0, 1.0):
        robot = scaled_robot(robot, v.mass_scale, v.effort_scale)
    duration = None if math.isnan(v.duration) else v.duration
    scenario = make(v.scenario, robot=robot, formulation=v.formulation, dt=v.dt,
                    duration=duration)
    adapt_scenario(scenario, v.support, v.stack, v.gain_scale, v.push_start, v.f_min)
    settings = ContactSettings(timestep=scenario.dt)
    settings.friction = (float(v.friction),) + tuple(settings.friction[1:])
    return scenario, push, settings, mass


def row_figures(log, scenario, push: Push, mass: float) -> dict:
    """The figures of a finished MuJoCo run with ``push`` (module docstring)."""
    from dynstack.sim.mujoco import mujoco_summary
    robot = scenario.robot
    summary = mujoco_summary(log)
    result = verdict(log, robot, {c.frame for c in scenario.controller.contacts.values()})
    start = min(push.cycles(scenario.dt)[0], len(log) - 1)
    support = np.concatenate([log[f"support/{n}"][start] for n in log.names("support")
                              if np.isfinite(log[f"support/{n}"][start]).all()])
    bound = capture_bound(mass, log["com"][start], support, push.direction,
                          gravity=float(np.linalg.norm(robot.gravity)))["bound"]
    zmp = np.asarray(log["zmp_measured"])[:, :2]
    excursion = np.linalg.norm(zmp - zmp[start], axis=1)
    cycle_us = (np.asarray(log["formulation_time"]) + np.asarray(log["solver_time"])) * 1e6
    return {
        "survived": bool(result["survived"]), "reason": result["reason"],
        "fail_time": result["time"], "push_impulse": push.impulse, "capture_bound": bound,
        "bound_fraction": push.impulse / bound if bound > 0 else math.inf,
        "max_slip": summary["max_slip"],
        "zmp_excursion": float(np.nanmax(excursion)) if np.isfinite(excursion).any() else math.nan,
        "zmp_error_max": summary["zmp_error_max"],
        "effort_ratio_max": summary["effort_ratio_max"],
        "cycle_us_median": float(np.median(cycle_us)), "base_drop": summary["base_drop"],
        "cycles": len(log),
    }


def empty_figures() -> dict:
    """The figures of a run that did not finish."""
    return {"survived": False, "reason": "error", "fail_time": math.nan,
            "push_impulse": math.nan, "capture_bound": math.nan, "bound_fraction": math.nan,
            "max_slip": math.nan, "zmp_excursion": math.nan, "zmp_error_max": math.nan,
            "effort_ratio_max": math.nan, "cycle_us_median": math.nan, "base_drop": math.nan,
            "cycles": 0}


def run_variation(variation: Variation | dict) -> dict:
    """One row of results (module docstring). Never raises for a failing run: an
    exception (a bad parameter, a MuJoCo instability, a solver failure) is the row's
    ``error``, its figures NaN and ``survived`` False."""
    from dynstack.sim.mujoco import run_in_mujoco
    if isinstance(variation, dict):
        variation = Variation(**variation)
    row = {**variation.as_row(), "key": variation.key()}
    began = time.perf_counter()
    try:
        scenario, push, settings, mass = build_run(variation)
        q0 = scenario.q0.copy()
        log = run_in_mujoco(scenario, settings=settings, push=push,
                            stop=lambda t, q: fallen(q, q0))
        row.update(row_figures(log, scenario, push, mass), error=None)
    except Exception as error:  # the row records it and the sweep goes on
        row.update(empty_figures(), error=_error_text(error))
    row["run_seconds"] = time.perf_counter() - began
    return row


def _error_text(error: BaseException) -> str:
    last = traceback.extract_tb(error.__traceback__)[-1:] if error.__traceback__ else []
    where = f" (at {last[0].filename.rsplit('/', 1)[-1]}:{last[0].lineno})" if last else ""
    return f"{type(error).__name__}: {error}{where}"
