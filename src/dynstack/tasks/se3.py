"""Placement of a frame: position and orientation, with an axis mask."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dynstack.tasks._common import Gain, compact_index, is_trajectory
from dynstack.tasks._kernels import se3_error, se3_keyframe_rows, se3_rows
from dynstack.tasks.base import RowLayout, Task
from dynstack.tasks.trajectories import Constant, se3_keyframes

AXES = ("x", "y", "z", "rx", "ry", "rz")


class SE3Task(Task):
    """Drive a frame's placement to a reference, on the selected world or local axes.

    With J6, J̇6 q̇ (``Robot.jacobian``/``Robot.drift``, LOCAL_WORLD_ALIGNED) and v6 the
    frame velocity, the rows are eq. (3) with the PD law as ë*::

        J6[mask] q̈ = a*[mask] − (J̇6 q̇)[mask]
        a* = a_ref + kd (v_ref − v6) + kp e,   e = (p_ref − p, log3(R_ref Rᵀ))

    everything in world axes, (linear, angular). The rotation error is the world-axes
    rotation vector taking the current orientation to the reference.

    With ``local=True`` the rows are those equations in the frame's own axes at the
    current state (TSID's ``useLocalFrame``): with R6 = diag(R, R), R the frame's rotation,

        (R6ᵀ J6)[mask] q̈ = (R6ᵀ (a_ref − J̇6 q̇) + kd R6ᵀ (v_ref − v6) + kp R6ᵀ e)[mask]

    so the mask and per-axis gains select and weigh the frame's x, y, z (e.g. a foot's
    height along its own normal, a gripper's approach axis).

    Args:
        robot: the Robot.
        frame: the controlled frame.
        reference: a ``pin.SE3`` (constant) or a trajectory ``sample(t) -> (SE3, vel6,
            acc6)`` (see ``dynstack.tasks.trajectories``); default: the current placement.
        kp, kd: non-negative gains, scalars or (6,) per axis; kd defaults to 2√kp
            (critical damping of the unit-mass error dynamics ë = −kp e − kd ė).
        mask: 6 booleans on (x, y, z, rx, ry, rz), world-aligned (or the frame's axes
            with ``local``); default all True. E.g. ``(1, 1, 1, 0, 0, 0)`` position only,
            ``(1, 1, 1, 1, 0, 0)`` position and rotation about x.
        local: mask, gains and error on the frame's own axes instead of the world's.
        name: default ``"se3_<frame>"``.
    """

    kp = Gain(6)
    kd = Gain(6)

    def __init__(self, robot, frame: str, reference=None, kp=10.0, kd=None, mask=None,
                 name=None, local: bool = False):
        super().__init__(robot, name or f"se3_{frame}", (frame,))
        self.frame = frame
        if not isinstance(local, (bool, np.bool_)):
            raise ValueError(f"local must be True or False, got {local!r}")
        self.local = bool(local)
        self.kp = kp
        self.kd = 2.0 * np.sqrt(self.kp) if kd is None else kd
        self.mask = axis_mask(mask)
        self._axes = np.flatnonzero(self.mask)
        self._slot = robot.frame_slot(frame)
        self._rows = compact_index(self._axes)
        self.reference = robot.placement(frame) if reference is None else reference

    @property
    def reference(self):
        """The reference trajectory (a constant pin.SE3 is wrapped in ``Constant``)."""
        return self._reference

    @reference.setter
    def reference(self, value):
        self._reference, self._sample = placement_reference(value)
        self._keyframes = se3_keyframes(self._reference)

    def error(self, robot, t: float) -> np.ndarray:
        """The masked placement error (p_ref − p, log3(R_ref Rᵀ))[mask], in world axes
        (in the frame's axes, R6ᵀ e, with ``local``)."""
        reference, _ = self._sample(t)
        placement = robot.frame_motion(self.frame)[0]
        error = np.empty(6)
        se3_error(reference, placement, error)
        if self.local:
            rotation = placement[:3, :3]
            error = np.concatenate((rotation.T @ error[:3], rotation.T @ error[3:]))
        return error[self._rows]

    def row_layout(self, robot, contacts) -> RowLayout:
        return RowLayout(self._axes.size)

    def write_rows(self, robot, contacts, t: float, block) -> None:
        if self._keyframes is not None:  # a MinJerkSE3 or a constant: sampled in the kernel
            se3_keyframe_rows(*self._keyframes, float(t), *robot.frame_batch(), self._slot,
                              self.kp, self.kd, self.local, self._axes, block.E_qdd,
                              block.lower, block.upper)
            return
        reference, reference_motion = self._sample(t)
        se3_rows(reference, reference_motion, *robot.frame_batch(), self._slot, self.kp,
                 self.kd, self.local, self._axes, block.E_qdd, block.lower, block.upper)


def axis_mask(mask) -> np.ndarray:
    """The (6,) bool mask on :data:`AXES` of ``mask`` (None: every axis).

    Raises ValueError for anything but 6 booleans selecting at least one axis."""
    if mask is None:
        mask = (True,) * 6
    mask = np.array(mask)
    if mask.shape != (6,) or not np.isin(mask, (0, 1)).all():
        raise ValueError(f"mask must be 6 booleans on {AXES}, got {mask!r}")
    if not mask.any():
        raise ValueError("mask selects no axis")
    return mask.astype(bool)


def placement_reference(value):
    """(trajectory, ``t -> (H (4, 4), motion (2, 6))``) of a placement reference: a
    ``pin.SE3`` (wrapped in ``Constant``) or a trajectory with ``sample(t) -> (SE3,
    velocity (6,), acceleration (6,))``.

    Raises ValueError for anything else, or an SE3 holding NaN or inf."""
    if isinstance(value, pin.SE3):
        if not np.isfinite(value.homogeneous).all():
            raise ValueError(f"reference contains NaN or inf: {value}")
        value = Constant(value)
    elif not is_trajectory(value):
        raise ValueError("reference must be a pin.SE3 or a trajectory with sample(t), "
                         f"got {type(value).__name__}")
    sampler = getattr(value, "sample_homogeneous", None)
    return value, (sampler if sampler is not None else homogeneous_sampler(value))


def homogeneous_sampler(trajectory):
    """``t -> (H (4, 4), motion (2, 6))`` of a trajectory that only has ``sample``."""

    def sample(t: float):
        placement, velocity, acceleration = trajectory.sample(t)
        return placement.homogeneous, np.array((velocity, acceleration), dtype=float)

    return sample
