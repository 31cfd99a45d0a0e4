"""Levels that fade in and out over a duration instead of switching at once.

Inserting a level adds constraints for every level below it, and removing one frees
them: done at once, the command jumps. A fading level keeps its rows in the stack and
widens their bounds towards y_free = E x_free, the rows' values at the solution of the
stack without the fading levels (solved apart, cold, at each cycle of a fade):

    [lower − w max(0, lower − y_free),  upper + w max(0, y_free − upper)]

with w = 1 − s fading in and w = s fading out, s = (t − start) / duration going linearly
from 0 to 1 (as the contacts' force ramps: the smallest largest step for a given
duration). At w = 1 the stack without the level meets its rows, so adding or removing
the level there changes nothing; at w = 0 they are the level's own.

A fading level is thus not strictly prioritised during its fade (it shares the cycle
with the stack without it): a deviation from the stack the user wrote, for the duration
asked, at the cost of a second, cold solve per cycle of the fade.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FADE_TIME_TOLERANCE = 1e-9
"""Relative slack on the end of a fade (control times i·dt are rounded)."""


@dataclass
class LevelFade:
    """The fade of one level: ``kind`` "in" or "out", over ``duration`` s, from the
    time of the first cycle that sees it (``start``)."""

    kind: str
    duration: float
    start: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in ("in", "out"):
            raise ValueError(f"kind must be 'in' or 'out', got {self.kind!r}")
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"a fade's duration must be a positive number of seconds, "
                             f"got {self.duration!r}")

    def fraction(self, t: float) -> float:
        """(t − start) / duration, starting the fade at its first t."""
        if self.start is None:
            self.start = t
        return (t - self.start) / self.duration

    def done(self, t: float) -> bool:
        return self.fraction(t) >= 1.0 - FADE_TIME_TOLERANCE

    def relax(self, t: float, lower: np.ndarray, upper: np.ndarray, y: np.ndarray) -> None:
        """Widen the level's bounds ``lower``, ``upper`` in place at time t towards ``y``,
        the rows' values at the solution without the fading levels (module docstring)."""
        s = min(max(self.fraction(t), 0.0), 1.0)
        weight = 1.0 - s if self.kind == "in" else s
        lower -= weight * np.maximum(lower - y, 0.0)
        upper += weight * np.maximum(y - upper, 0.0)
