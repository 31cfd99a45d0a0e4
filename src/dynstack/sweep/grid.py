"""The variations of a sweep: one :class:`Variation` per run, made as a grid or a sample.

A variation is a flat record of scalars (it is one row of the results, and the key by
which a rerun recognises a finished run, :meth:`Variation.key`):

* ``scenario``, ``robot``, ``formulation``, ``duration`` (s; NaN: the scenario's own),
  ``dt`` (s);
* the push on the base (:class:`dynstack.sim.push.Push`): ``push_force`` N,
  ``push_direction`` degrees from +x about the vertical, ``push_start`` s,
  ``push_duration`` s;
* errors of the controller's model: ``mass_scale`` multiplies the mass and the rotational
  inertia of every body of the Pinocchio model the controller uses (MuJoCo keeps the
  URDF's), 1 = no error;
* ``friction``: the floor's (and soles') sliding friction coefficient in MuJoCo;
* ``gain_scale``: every task gain kp of the stack is multiplied by it and every kd by its
  square root (the damping ratios kept), 1 = the scenario's gains;
* ``effort_scale``: every actuator's effort limit × this, both in MuJoCo (the motors'
  control range) and in the controller (its ``TorqueLimits`` level), 1 = the URDF's;
* ``f_min``: a pressure margin, N: from 0.5 s before the push on, every point force of
  the active contacts has a normal component ≥ f_min (``Contact.f_min``; each sole
  corner keeps a load), 0 = the scenario's;
* ``support``: ``"scenario"`` (as the scenario has them), ``"ankle"`` (the waist
  scenario's 5 cm × 3 cm rectangles under the ankles) or ``"sole"`` (the full soles);
* ``stack``: ``"paper"`` (the scenario's), ``"hip"`` (a hip strategy added 0.5 s before
  the push: a level that damps the horizontal linear momentum, above the task levels,
  :mod:`dynstack.sweep.run_one`) or ``"hip_arms"`` (the same, with the hands' levels
  moved below the COM and the waist, and the horizontal angular momentum damped below
  them).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass, fields

import numpy as np

SUPPORTS = ("scenario", "ankle", "sole")
STACKS = ("paper", "hip", "hip_arms")


@dataclass(frozen=True, eq=False)
class Variation:
    """One run of a sweep (module docstring). Two variations are equal when their
    :meth:`key` is (a NaN duration equals a NaN duration, as the resume needs)."""

    scenario: str = "waist"
    robot: str = "talos"
    formulation: str = "red"
    duration: float = math.nan
    dt: float = 1e-3
    push_force: float = 0.0
    push_direction: float = 0.0
    push_start: float = 0.3
    push_duration: float = 0.1
    mass_scale: float = 1.0
    friction: float = 1.0
    gain_scale: float = 1.0
    support: str = "scenario"
    stack: str = "paper"
    effort_scale: float = 1.0
    f_min: float = 0.0

    def as_row(self) -> dict:
        return asdict(self)

    def key(self) -> str:
        """A text that names the variation exactly (floats by their repr)."""
        return "|".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self))

    def __eq__(self, other) -> bool:
        return isinstance(other, Variation) and self.key() == other.key()

    def __hash__(self) -> int:
        return hash(self.key())

    @property
    def push_impulse(self) -> float:
        return self.push_force * self.push_duration


def variation_fields() -> list[str]:
    return [f.name for f in fields(Variation)]


def parse_range(text: str, name: str = "range") -> list[float]:
    """The values of ``"START:STOP:STEP"`` (STOP included when the steps reach it),
    ``"A,B,C"`` or a single number (ValueError otherwise)."""
    text = str(text).strip()
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not step > 0 or stop < start:
                raise ValueError(f"--{name} {text!r}: STEP must be > 0 and STOP >= START")
            count = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = [start + k * step for k in range(count)]
        else:
            values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError as error:
        if str(error):
            raise
        raise ValueError(f"--{name} takes START:STOP:STEP, a comma-separated list or a "
                         f"number; got {text!r}") from None
    if not values or not all(math.isfinite(v) for v in values):
        raise ValueError(f"--{name} {text!r}: no finite value")
    return values


def grid(**axes) -> list[Variation]:
    """Every combination of ``axes`` (field name -> list of values), the last axis
    varying fastest; a field not given keeps the :class:`Variation` default."""
    _check_axes(axes)
    names = list(axes)
    return [Variation(**dict(zip(names, values)))
            for values in itertools.product(*(list(axes[n]) for n in names))]


def sample(count: int, seed: int = 0, **axes) -> list[Variation]:
    """``count`` variations drawn at random (``numpy.random.default_rng(seed)``): a
    numeric axis given as ``(low, high)`` is drawn uniformly in it, any other axis (a
    list) is drawn from its values."""
    _check_axes(axes)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(int(count)):
        values = {}
        for name, axis in axes.items():
            if isinstance(axis, tuple) and len(axis) == 2 and all(
                    isinstance(v, (int, float)) for v in axis):
                values[name] = float(rng.uniform(*axis))
            else:
                values[name] = list(axis)[int(rng.integers(len(axis)))]
        out.append(Variation(**values))
    return out


def _check_axes(axes: dict) -> None:
    unknown = sorted(set(axes) - set(variation_fields()))
    if unknown:
        raise ValueError(f"unknown sweep parameter(s) {unknown}; expected among "
                         f"{variation_fields()}")
    empty = [name for name, axis in axes.items() if len(list(axis)) == 0]
    if empty:
        raise ValueError(f"sweep parameter(s) {empty} have no value")
