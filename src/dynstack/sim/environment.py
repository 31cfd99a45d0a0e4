"""What a scenario's world holds besides the robot: what it declares, what a simulator builds.

A scenario returns an :class:`Environment` from ``Scenario.environment()``; the MuJoCo
check (:func:`dynstack.sim.mujoco.build_mujoco_model`) builds it. This module imports no
simulator, so that a scenario can declare its world without one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class EnvironmentBox:
    """A static box of the environment (e.g. a table): its name, centre and half sizes
    along the world axes, m."""

    name: str
    centre: tuple[float, float, float]
    half_sizes: tuple[float, float, float]

    def __post_init__(self) -> None:
        centre = np.asarray(self.centre, dtype=float)
        half = np.asarray(self.half_sizes, dtype=float)
        if centre.shape != (3,) or not np.isfinite(centre).all():
            raise ValueError(f"box {self.name!r}: centre must be 3 finite numbers, "
                             f"got {self.centre!r}")
        if half.shape != (3,) or not (np.isfinite(half).all() and (half > 0).all()):
            raise ValueError(f"box {self.name!r}: half_sizes must be 3 positive numbers, "
                             f"got {self.half_sizes!r}")
        if self.name == FLOOR:
            raise ValueError(f"a box cannot be named {FLOOR!r} (the floor's name)")
        object.__setattr__(self, "centre", tuple(float(x) for x in centre))
        object.__setattr__(self, "half_sizes", tuple(float(x) for x in half))


#: Name of the floor, the plane z = 0 (what ``Environment.floor`` adds).
FLOOR = "floor"


@dataclass(frozen=True)
class Environment:
    """The static world of a run: the floor (the plane z = 0) when ``floor``, and ``boxes``.

    Box names must be distinct: the simulator reports contacts by them.
    """

    floor: bool = True
    boxes: tuple[EnvironmentBox, ...] = ()

    def __post_init__(self) -> None:
        boxes = tuple(self.boxes)
        for box in boxes:
            if not isinstance(box, EnvironmentBox):
                raise ValueError(f"Environment.boxes holds {box!r}, expected EnvironmentBox")
        names = [box.name for box in boxes]
        if len(set(names)) != len(names):
            raise ValueError(f"Environment.boxes has repeated names: {names}")
        object.__setattr__(self, "boxes", boxes)
