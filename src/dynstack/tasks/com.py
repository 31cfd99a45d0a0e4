"""Centre of mass, with an axis mask or an arbitrary row selection."""

from __future__ import annotations

import numpy as np

from dynstack.tasks._common import Gain, VectorReference, vector
from dynstack.tasks._kernels import com_rows
from dynstack.tasks.base import RowLayout, Task


class ComTask(Task):
    """Drive R c to R c_ref, c the centre of mass (world).

    With J_com and the COM acceleration at q̈ = 0 (``Robot.com_drift``)::

        R J_com q̈ = R (a_ref + kd (v_ref − ċ) + kp (c_ref − c) − com_drift)

    Args:
        robot: the Robot.
        reference: (3,) constant COM position or a trajectory ``sample(t) -> (c, ċ, c̈)``;
            default: the current COM.
        kp, kd: non-negative gains, scalars or (3,) per world axis; kd defaults to 2√kp.
        mask: 3 booleans on (x, y, z): R = the selected rows of I₃.
        rows: (m, 3) arbitrary selection matrix R instead of a mask (not both).
        name: default ``"com"``.
    """

    kp = Gain(3)
    kd = Gain(3)

    reference = VectorReference(3)

    def __init__(self, robot, reference=None, kp=10.0, kd=None, mask=None, rows=None, name="com"):
        super().__init__(robot, name)
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        if mask is not None and rows is not None:
            raise ValueError("give either mask or rows, not both")
        if rows is None:
            mask = np.ones(3, dtype=bool) if mask is None else np.array(mask)
            if mask.shape != (3,) or not np.isin(mask, (0, 1)).all():
                raise ValueError(f"mask must be 3 booleans on (x, y, z), got {mask!r}")
            if not mask.any():
                raise ValueError("mask selects no axis")
            rows = np.eye(3)[mask.astype(bool)]
        else:
            rows = np.array(rows, dtype=float)
            if rows.ndim == 1:
                rows = rows[None, :]
            if rows.ndim != 2 or rows.shape[1] != 3 or rows.shape[0] < 1:
                raise ValueError(f"rows has shape {rows.shape}, expected (m, 3)")
            if not np.isfinite(rows).all():
                raise ValueError("rows contains NaN or inf")
        self.rows = rows
        self.reference = robot.com.copy() if reference is None else reference

    @classmethod
    def on_segment(cls, robot, p_a, p_b, kp=10.0, kd=None, name="com_on_segment") -> ComTask:
        """Keep the COM on the vertical plane through the segment [p_a, p_b].

        One row: n · (p_a − c) = 0 with n the horizontal unit normal of the segment,
        driven by the PD. E.g. the segment between the feet (paper, Sec. IV-A).

        Args:
            p_a, p_b: (3,) world points, or frame names (their current positions).
        """
        ends = []
        for argname, point in (("p_a", p_a), ("p_b", p_b)):
            if isinstance(point, str):
                robot.register_frame(point)
                point = robot.placement(point).translation
            ends.append(vector(argname, point, 3))
        direction = ends[1][:2] - ends[0][:2]
        length = np.linalg.norm(direction)
        if length < 1e-9:
            raise ValueError(
                "p_a and p_b have the same horizontal position: the segment has no normal"
            )
        normal = np.array([-direction[1], direction[0], 0.0]) / length
        return cls(robot, reference=ends[0], kp=kp, kd=kd, rows=normal[None, :], name=name)


    def error(self, robot, t: float) -> np.ndarray:
        """R (c_ref − c)."""
        com_ref, _, _ = self._reference.sample(t)
        return self.rows @ (com_ref - robot.com)

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(self.rows.shape[0])

    def write_rows(self, robot, contacts, t: float, block) -> None:
        com_ref, velocity_ref, acceleration_ref = self._reference_sample(t)
        com_rows(com_ref, velocity_ref, acceleration_ref, robot.com, robot.com_velocity,
                 robot.com_drift, robot.J_com, self.kp, self.kd, self.rows, block.E_qdd,
                 block.lower, block.upper)
