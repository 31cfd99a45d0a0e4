"""An external push on the base of a simulated robot.

A :class:`Push` is a horizontal force of constant magnitude on the robot's base body
(the root of the free flyer), at that body's centre of mass, in a fixed world
direction, for a time interval; its impulse is ``force × duration``. MuJoCo applies it
through ``data.xfrc_applied`` of the base body (:func:`dynstack.sim.mujoco.run_in_mujoco`).

On the command line it is written ``FORCE,DIRECTION,START,DURATION``: newtons, degrees
about the vertical from +x (90: towards +y, the robot's left), seconds, seconds
(:func:`parse_push`; ``150,90,1.0,0.1`` is 150 N to the left from t = 1.0 s to 1.1 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

PUSH_FORMAT = "FORCE,DIRECTION,START,DURATION (N, degrees from +x about the vertical, s, s)"


@dataclass(frozen=True)
class Push:
    """A horizontal push on the base: ``force`` N towards ``direction`` degrees from +x
    (counter-clockwise seen from above), from ``start`` for ``duration`` seconds."""

    force: float
    direction: float
    start: float
    duration: float

    def __post_init__(self) -> None:
        for name in ("force", "direction", "start", "duration"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"push {name} must be a finite number, got {value!r}")
        if self.force < 0:
            raise ValueError(f"push force must be >= 0 N, got {self.force!r}")
        if self.start < 0:
            raise ValueError(f"push start must be >= 0 s, got {self.start!r}")
        if self.duration <= 0:
            raise ValueError(f"push duration must be > 0 s, got {self.duration!r}")

    @property
    def unit(self) -> np.ndarray:
        """(3,) horizontal unit vector of the push direction, world axes."""
        angle = math.radians(self.direction)
        return np.array([math.cos(angle), math.sin(angle), 0.0])

    @property
    def vector(self) -> np.ndarray:
        """(3,) force vector, N, world axes."""
        return self.force * self.unit

    @property
    def impulse(self) -> float:
        """force × duration, N·s."""
        return self.force * self.duration

    def cycles(self, dt: float) -> range:
        """The control cycles i (t = i dt) whose MuJoCo step carries the force: those with
        start ≤ t < start + duration, the bounds rounded to the nearest cycle, so that
        the applied impulse is force × (number of cycles) × dt."""
        first = int(round(self.start / dt))
        return range(first, first + max(1, int(round(self.duration / dt))))

    def as_text(self) -> str:
        return f"{self.force:g},{self.direction:g},{self.start:g},{self.duration:g}"


def parse_push(text: str) -> Push:
    """The :class:`Push` of ``"FORCE,DIRECTION,START,DURATION"`` (ValueError naming the
    expected format when the text is not four finite numbers or a value is out of range)."""
    parts = [part.strip() for part in str(text).split(",")]
    if len(parts) != 4:
        raise ValueError(f"--push takes {PUSH_FORMAT}, e.g. 150,90,1.0,0.1; got {text!r}")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        raise ValueError(f"--push takes four numbers, {PUSH_FORMAT}; got {text!r}") from None
    try:
        return Push(*values)
    except ValueError as error:
        raise ValueError(f"--push {text!r}: {error}") from None
