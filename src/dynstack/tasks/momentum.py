"""Centroidal momentum of a free-floating robot."""

from __future__ import annotations

import numpy as np

from dynstack.tasks._common import Gain, VectorReference, compact_index
from dynstack.tasks._kernels import momentum_rows
from dynstack.tasks.base import RowLayout, Task


def _skew(r: np.ndarray) -> np.ndarray:
    """[r]× such that [r]× y = r × y."""
    x, y, z = r
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class MomentumTask(Task):
    """Drive the centroidal momentum h_G (linear, angular about the COM, world axes).

    The free-flyer rows of the dynamics, A[:6] q̈ + b[:6], are the contact wrench in
    the base frame (the Newton-Euler equations of the whole body, eq. (9) with our
    sign of f). Moving it to the COM in world axes with
    T = [[R, 0], [−[c − o]× R, R]] ((R, o) the base placement) and adding gravity::

        h_G = T A[:6] v,     ḣ_G = T A[:6] q̈ + T b[:6] + (m g, 0)

    so A_G = T A[:6] is the centroidal momentum matrix and T b[:6] + (m g, 0) its drift,
    read from the Robot's A and b without differentiating A. The rows are::

        A_G[mask] q̈ = (ḣ_ref + kd (h_ref − h_G) − drift)[mask]

    Args:
        robot: a Robot with a free flyer.
        reference: (6,) reference momentum (default zero: damp the momentum) or a
            trajectory ``sample(t) -> (h, ḣ, ḧ)``.
        kd: non-negative gain, scalar or (6,).
        mask: 6 booleans on (linear x, y, z, angular x, y, z); default all.
        name: default ``"momentum"``.
    """

    kd = Gain(6)

    reference = VectorReference(6)

    def __init__(self, robot, reference=None, kd=1.0, mask=None, name="momentum"):
        if not robot.has_free_flyer:
            raise ValueError(
                f"MomentumTask needs a free-flyer robot; {robot.name} has a fixed base"
            )
        self.base_frame = robot.model.names[1]
        super().__init__(robot, name, (self.base_frame,))
        self.kd = kd
        mask = np.ones(6, dtype=bool) if mask is None else np.array(mask)
        if mask.shape != (6,) or not np.isin(mask, (0, 1)).all():
            raise ValueError(f"mask must be 6 booleans on (linear, angular), got {mask!r}")
        if not mask.any():
            raise ValueError("mask selects no axis")
        self._rows = compact_index(np.flatnonzero(mask))
        self._gravity_wrench = np.concatenate(
            (robot.mass * np.asarray(robot.gravity, dtype=float), np.zeros(3))
        )
        self.reference = np.zeros(6) if reference is None else reference


    def _to_centroidal(self, robot) -> np.ndarray:
        """T: base-frame wrench -> world-axes wrench about the COM."""
        base = robot.placement(self.base_frame)
        rotation = base.rotation
        transform = np.zeros((6, 6))
        transform[:3, :3] = rotation
        transform[3:, 3:] = rotation
        transform[3:, :3] = -_skew(robot.com - base.translation) @ rotation
        return transform

    def centroidal_matrix(self, robot) -> np.ndarray:
        """A_G (6, nv): h_G = A_G v."""
        return self._to_centroidal(robot) @ robot.A[:6]

    def momentum(self, robot) -> np.ndarray:
        """h_G (6,) at the robot's last update."""
        return self.centroidal_matrix(robot) @ robot.v

    def drift(self, robot) -> np.ndarray:
        """ḣ_G at q̈ = 0: T b[:6] + (m g, 0)."""
        return self._to_centroidal(robot) @ robot.b[:6] + self._gravity_wrench

    def error(self, robot, t: float) -> np.ndarray:
        """(h_ref − h_G)[mask]."""
        momentum_ref, _, _ = self._reference.sample(t)
        return (momentum_ref - self.momentum(robot))[self._rows]

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(np.arange(6)[self._rows].size)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        momentum_ref, rate_ref, _ = self._reference_sample(t)
        centroidal, desired = np.empty((6, robot.nv)), np.empty(6)
        momentum_rows(robot.frame_motion(self.base_frame)[0], robot.com, robot.A[:6],
                      robot.b[:6], robot.v, self._gravity_wrench, momentum_ref, rate_ref,
                      self.kd, centroidal, desired)
        block.E_qdd[:] = centroidal[self._rows]
        block.lower[:] = desired[self._rows]
        block.upper[:] = block.lower
