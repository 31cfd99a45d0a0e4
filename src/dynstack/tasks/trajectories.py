"""Reference trajectories: ``sample(t) -> (value, velocity, acceleration)``.

Tasks accept either a constant reference or any object with this ``sample`` method.
For placements the value is a ``pin.SE3`` and velocity/acceleration are 6-vectors in
world axes, (linear, angular), i.e. the time derivatives of the frame origin's world
position and the world angular velocity and its derivative (the LOCAL_WORLD_ALIGNED
convention of ``Robot.velocity``/``Robot.drift``).

Before the first keyframe time the first keyframe is held, after the last the last one
is held (zero velocity and acceleration).

Recorded references (``Sampled``, ``SampledSE3``, from arrays or from CSV/NPZ files such
as a run's log) are C2 cubic splines through the samples, on SE(3) for placements.

Placement trajectories (``MinJerkSE3``, ``SampledSE3``, ``Constant`` of a ``pin.SE3``)
also offer ``sample_homogeneous(t) -> (H (4, 4), motion (2, 6))``: the same sample as
arrays, the homogeneous matrix of the placement and the rows (velocity, acceleration),
without building a ``pin.SE3`` (what ``SE3Task`` reads every cycle). The min-jerk sampling
arithmetic runs in the numba kernels of ``dynstack.tasks._kernels``, the sampled ones in
this module's (``cubic_sample``, ``sampled_se3_sample``).
"""

from __future__ import annotations

from itertools import pairwise
from pathlib import Path

import numpy as np
import pinocchio as pin
from numba import njit
from scipy.interpolate import CubicSpline

from dynstack.tasks._kernels import min_jerk_sample, min_jerk_se3_sample


def _keyframe_times(times, n_keyframes: int) -> np.ndarray:
    times = np.array(times, dtype=float)
    if times.ndim != 1 or times.shape[0] < 2:
        raise ValueError(f"times has shape {times.shape}, expected (n,) with n >= 2")
    if times.shape[0] != n_keyframes:
        raise ValueError(
            f"times has {times.shape[0]} entries but there are {n_keyframes} keyframes"
        )
    if not np.isfinite(times).all():
        raise ValueError("times contains NaN or inf")
    if (np.diff(times) <= 0).any():
        raise ValueError(f"times must be strictly increasing, got {times.tolist()}")
    return times


class Constant:
    """A constant reference: ``sample(t) = (value, 0, 0)``.

    Args:
        value: an array (any shape; velocity and acceleration are zeros of the same
            shape) or a ``pin.SE3`` (velocity and acceleration are zero 6-vectors).

    The value is a copy, read-only for an array: a task's constant reference changes by
    assigning a new one (``task.reference = ...``), which validates it.
    """

    def __init__(self, value):
        if isinstance(value, pin.SE3):
            self.value = value.copy()
            zeros = np.zeros(6)
        else:
            self.value = np.array(value, dtype=float)
            if not np.isfinite(self.value).all():
                raise ValueError("value contains NaN or inf")
            self.value.flags.writeable = False
            zeros = np.zeros_like(self.value)
        zeros.flags.writeable = False
        self._zeros = zeros
        motion = np.zeros((2, 6))
        motion.flags.writeable = False
        self._zero_motion = motion

    def sample(self, t: float):
        return self.value, self._zeros, self._zeros

    def sample_homogeneous(self, t: float):
        """(H (4, 4), zero motion (2, 6)) of a constant placement (see the module docstring).

        Raises:
            TypeError: the value is not a ``pin.SE3``.
        """
        if not isinstance(self.value, pin.SE3):
            raise TypeError(f"sample_homogeneous needs a pin.SE3 value, got {type(self.value).__name__}")
        return self.value.homogeneous, self._zero_motion

    def __repr__(self) -> str:
        return f"Constant({self.value!r})"


class MinJerk:
    """Piecewise minimum-jerk interpolation of vectors through keyframes.

    On [t_i, t_{i+1}] with T = t_{i+1} − t_i and τ = (t − t_i)/T::

        x(t) = k_i + (k_{i+1} − k_i) s(τ),   s(τ) = 10τ³ − 15τ⁴ + 6τ⁵

    so the velocity and acceleration are zero at every keyframe (the trajectory stops at
    each keyframe; position, velocity and acceleration are continuous).

    Args:
        times: (n,) strictly increasing keyframe times, n >= 2.
        keyframes: (n, d) keyframe values (or (n,) for scalars).
    """

    def __init__(self, times, keyframes):
        keyframes = np.array(keyframes, dtype=float)
        if keyframes.ndim not in (1, 2):
            raise ValueError(f"keyframes has shape {keyframes.shape}, expected (n, d) or (n,)")
        if not np.isfinite(keyframes).all():
            raise ValueError("keyframes contains NaN or inf")
        self.times = _keyframe_times(times, keyframes.shape[0])
        self.keyframes = keyframes
        self._columns = keyframes.reshape(keyframes.shape[0], -1)
        self._deltas = np.diff(self._columns, axis=0)
        for array in (self.times, self.keyframes, self._deltas):
            array.flags.writeable = False  # a trajectory is replaced, never changed in place

    def sample(self, t: float):
        out = np.empty((3, self._columns.shape[1]))
        min_jerk_sample(self.times, self._columns, self._deltas, float(t), out)
        if self.keyframes.ndim == 1:
            return out[0, 0], out[1, 0], out[2, 0]
        return out[0], out[1], out[2]


class MinJerkSE3:
    """Piecewise minimum-jerk interpolation of placements.

    On each segment the position follows :class:`MinJerk` and the rotation the geodesic
    with the same time scaling s(t), in world axes::

        R(t) = exp3(s(t) ω_i) R_i,   ω_i = log3(R_{i+1} R_iᵀ)

    so the world angular velocity is ṡ ω_i and its derivative s̈ ω_i.

    Args:
        times: (n,) strictly increasing keyframe times, n >= 2.
        placements: n ``pin.SE3`` keyframes.

    ``sample(t)`` returns ``(pin.SE3, velocity (6,), acceleration (6,))``, world axes,
    (linear, angular).
    """

    def __init__(self, times, placements):
        placements = list(placements)
        for i, placement in enumerate(placements):
            if not isinstance(placement, pin.SE3):
                raise ValueError(
                    f"placements[{i}] is a {type(placement).__name__}, expected pin.SE3"
                )
        self.times = _keyframe_times(times, len(placements))
        self.placements = [placement.copy() for placement in placements]
        self._positions = np.array([p.translation for p in placements])
        self._position_deltas = np.diff(self._positions, axis=0)
        self._rotations = np.array([p.rotation for p in placements])
        self._rotation_deltas = np.array(
            [pin.log3(b.rotation @ a.rotation.T) for a, b in pairwise(placements)]
        )
        for array in (self.times, self._positions, self._position_deltas, self._rotations,
                      self._rotation_deltas):
            array.flags.writeable = False  # a trajectory is replaced, never changed in place

    def sample(self, t: float):
        homogeneous, motion = self.sample_homogeneous(t)
        return pin.SE3(homogeneous), motion[0], motion[1]

    def sample_homogeneous(self, t: float):
        """(H (4, 4), motion (2, 6)): :meth:`sample` as arrays (see the module docstring)."""
        homogeneous, motion = np.empty((4, 4)), np.empty((2, 6))
        min_jerk_se3_sample(self.times, self._positions, self._position_deltas, self._rotations,
                            self._rotation_deltas, float(t), homogeneous, motion)
        return homogeneous, motion


# -- sampled references -----------------------------------------------------------------

def _sample_times(times) -> np.ndarray:
    times = np.array(times, dtype=float)
    if times.ndim != 1 or times.shape[0] < 2:
        raise ValueError(f"times has shape {times.shape}, expected (n,) with n >= 2 samples")
    if not np.isfinite(times).all():
        raise ValueError("times contains NaN or inf")
    if (np.diff(times) <= 0).any():
        first = int(np.flatnonzero(np.diff(times) <= 0)[0])
        raise ValueError(f"times must be strictly increasing, got t[{first}] = {times[first]!r} "
                         f"then t[{first + 1}] = {times[first + 1]!r}")
    return times


class _CubicPieces:
    """A C2 cubic spline through samples (n, d), as (4, n − 1, d) polynomial coefficients
    (scipy's ``CubicSpline``, boundary condition ``bc_type``), evaluated with its first two
    derivatives; the first and last samples are held outside [t_0, t_{n−1}]."""

    def __init__(self, times: np.ndarray, values: np.ndarray, bc_type):
        spline = CubicSpline(times, values, axis=0, bc_type=bc_type)
        self.times = times
        self.coefficients = np.ascontiguousarray(spline.c)  # (4, n − 1, d), highest power first
        self.first, self.last = values[0].copy(), values[-1].copy()
        for array in (self.times, self.coefficients, self.first, self.last):
            array.flags.writeable = False

    def evaluate(self, t: float) -> np.ndarray:
        """(3, d): value, velocity and acceleration at t (:func:`cubic_sample`)."""
        out = np.empty((3, self.first.shape[0]))
        cubic_sample(self.times, self.coefficients, self.first, self.last, t, out)
        return out


@njit(cache=True)
def cubic_sample(times, coefficients, first, last, t, out):
    """out (3, d) = the value, velocity and acceleration at t of the cubic pieces
    ``coefficients`` (4, n − 1, d) on ``times`` (n,), highest power first; ``first`` or
    ``last`` (d,) with zero derivatives outside [t_0, t_{n−1}] (NaN: the first)."""
    n = times.shape[0]
    if not t > times[0] or t >= times[n - 1]:
        held = last if t >= times[n - 1] else first
        for j in range(held.shape[0]):
            out[0, j], out[1, j], out[2, j] = held[j], 0.0, 0.0
        return
    i = np.searchsorted(times, t, side="right") - 1
    s = t - times[i]
    for j in range(first.shape[0]):
        c3, c2, c1, c0 = (coefficients[0, i, j], coefficients[1, i, j], coefficients[2, i, j],
                          coefficients[3, i, j])
        out[0, j] = ((c3 * s + c2) * s + c1) * s + c0
        out[1, j] = (3.0 * c3 * s + 2.0 * c2) * s + c1
        out[2, j] = 6.0 * c3 * s + 2.0 * c2


def _read_table(path, time: str, key: str | None, columns) -> tuple[np.ndarray, np.ndarray]:
    """(times (n,), values (n, ...)) from a CSV file with a header row or an NPZ archive.

    CSV: ``time`` names the time column, ``columns`` the value columns (default: all the
    others, in file order). NPZ: ``time`` is the key of the (n,) times, ``key`` the key of
    the values (n, ...), ``columns`` optional indices into their second axis.
    """
    path = Path(path)
    if path.suffix.lower() == ".npz":
        if key is None:
            raise ValueError(f"{path}: give key=, the NPZ array of the values")
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in (time, key) if k not in data.files]
            if missing:
                raise ValueError(f"{path} has no array {missing}; it has {sorted(data.files)}")
            times, values = np.array(data[time], dtype=float), np.array(data[key], dtype=float)
        if columns is not None:
            values = values[:, columns]
        return times, values
    with open(path, newline="") as stream:
        header = [name.strip() for name in stream.readline().split(",")]
    if time not in header:
        raise ValueError(f"{path}: no time column {time!r} in the header {header}")
    names = [name for name in header if name != time] if columns is None else list(columns)
    unknown = [name for name in names if name not in header]
    if unknown:
        raise ValueError(f"{path}: no column(s) {unknown} in the header {header}")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if table.shape[1] != len(header):
        raise ValueError(f"{path}: {table.shape[1]} values per row, {len(header)} in the header")
    return table[:, header.index(time)], table[:, [header.index(name) for name in names]]


class Sampled:
    """A recorded time series of vectors (joint positions, a COM path...), interpolated by
    a C2 cubic spline: position, velocity and acceleration are continuous and the
    velocity and acceleration are the spline's exact derivatives.

    ``sample(t) -> (value, velocity, acceleration)`` as :class:`MinJerk`; the first
    sample is held before ``times[0]``, the last one after ``times[-1]`` (zero velocity
    and acceleration there).

    Args:
        times: (n,) strictly increasing sample times, n >= 2.
        values: (n, d) samples (or (n,) for a scalar).
        bc_type: the spline's end conditions (scipy's ``CubicSpline``): ``"not-a-knot"``
            (default: exact for cubic data), ``"clamped"`` (zero end velocities),
            ``"natural"`` (zero end accelerations).
    """

    def __init__(self, times, values, bc_type="not-a-knot"):
        values = np.array(values, dtype=float)
        times = _sample_times(times)
        if values.ndim not in (1, 2) or values.shape[0] != times.shape[0]:
            raise ValueError(f"values has shape {values.shape}, expected ({times.shape[0]}, d) "
                             f"or ({times.shape[0]},), one row per time")
        if not np.isfinite(values).all():
            raise ValueError("values contains NaN or inf")
        self.times, self.values = times, values
        self._scalar = values.ndim == 1
        self._pieces = _CubicPieces(times, values.reshape(times.shape[0], -1), bc_type)
        self.times.flags.writeable = self.values.flags.writeable = False

    @classmethod
    def load(cls, path, key: str | None = None, time: str = "t", columns=None, **options):
        """The samples of a CSV or NPZ file (a ``dynstack run`` log is an NPZ: e.g.
        ``Sampled.load("out/waist_red.npz", key="q", columns=slice(7, None))``, its
        actuated joint positions).

        Args:
            path: ``*.npz`` (arrays ``time`` and ``key``) or a CSV file with a header row.
            key: the NPZ array of the values (n, ...); unused for CSV.
            time: the time column (CSV) or array (NPZ), default ``"t"``.
            columns: CSV: the names of the value columns (default all but ``time``);
                NPZ: indices or a slice into the values' second axis (default all).
            **options: the constructor's (``bc_type``).
        """
        times, values = _read_table(path, time, key, columns)
        return cls(times, values, **options)

    def sample(self, t: float):
        out = self._pieces.evaluate(float(t))
        if self._scalar:
            return float(out[0, 0]), float(out[1, 0]), float(out[2, 0])
        return out[0], out[1], out[2]


@njit(cache=True)
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def rotation_sample(sample, origin, homogeneous, motion):
    """The rotation part of a :class:`SampledSE3` sample: R = exp3(φ) R0 into
    ``homogeneous[:3, :3]``, ω and ω̇ into ``motion[0, 3:]``, ``motion[1, 3:]``, from
    ``sample`` (3, 6) = (φ, φ̇, φ̈) in its columns 3:6.

    With θ = |φ| and J(φ) = I + a [φ]× + b [φ]×² the left Jacobian of SO(3),
    a = (1 − cos θ)/θ², b = (θ − sin θ)/θ³: ω = J(φ) φ̇ and

        ω̇ = J(φ) φ̈ + (a'/θ)(φ·φ̇) φ × φ̇ + (b'/θ)(φ·φ̇) φ × (φ × φ̇) + b φ̇ × (φ × φ̇),

    a'/θ = (θ sin θ − 2(1 − cos θ))/θ⁴, b'/θ = ((1 − cos θ) θ − 3(θ − sin θ))/θ⁵ (their
    Taylor series below θ = 1e-3). exp3 by Rodrigues: I + (sin θ/θ) [φ]× + a [φ]×².
    """
    p0, p1, p2 = sample[0, 3], sample[0, 4], sample[0, 5]
    d0, d1, d2 = sample[1, 3], sample[1, 4], sample[1, 5]
    theta2 = p0 * p0 + p1 * p1 + p2 * p2
    theta = np.sqrt(theta2)
    if theta < 1e-3:
        sinc = 1.0 - theta2 / 6.0
        a = 0.5 - theta2 / 24.0
        b = 1.0 / 6.0 - theta2 / 120.0
        da = -1.0 / 12.0 + theta2 / 180.0
        db = -1.0 / 60.0 + theta2 / 1260.0
    else:
        sin, cos = np.sin(theta), np.cos(theta)
        sinc = sin / theta
        a = (1.0 - cos) / theta2
        b = (theta - sin) / (theta2 * theta)
        da = (theta * sin - 2.0 * (1.0 - cos)) / (theta2 * theta2)
        db = ((1.0 - cos) * theta - 3.0 * (theta - sin)) / (theta2 * theta2 * theta)
    E = np.empty((3, 3))  # exp3(φ)
    E[0, 0] = 1.0 - a * (p1 * p1 + p2 * p2)
    E[1, 1] = 1.0 - a * (p0 * p0 + p2 * p2)
    E[2, 2] = 1.0 - a * (p0 * p0 + p1 * p1)
    E[0, 1], E[1, 0] = a * p0 * p1 - sinc * p2, a * p0 * p1 + sinc * p2
    E[0, 2], E[2, 0] = a * p0 * p2 + sinc * p1, a * p0 * p2 - sinc * p1
    E[1, 2], E[2, 1] = a * p1 * p2 - sinc * p0, a * p1 * p2 + sinc * p0
    for r in range(3):
        for c in range(3):
            homogeneous[r, c] = (E[r, 0] * origin[0, c] + E[r, 1] * origin[1, c]
                                 + E[r, 2] * origin[2, c])
    # ω = J φ̇
    c0, c1, c2 = _cross(p0, p1, p2, d0, d1, d2)  # φ × φ̇
    cc0, cc1, cc2 = _cross(p0, p1, p2, c0, c1, c2)  # φ × (φ × φ̇)
    motion[0, 3] = d0 + a * c0 + b * cc0
    motion[0, 4] = d1 + a * c1 + b * cc1
    motion[0, 5] = d2 + a * c2 + b * cc2
    # ω̇ = J φ̈ + ...
    e0, e1, e2 = sample[2, 3], sample[2, 4], sample[2, 5]
    f0, f1, f2 = _cross(p0, p1, p2, e0, e1, e2)
    ff0, ff1, ff2 = _cross(p0, p1, p2, f0, f1, f2)
    g0, g1, g2 = _cross(d0, d1, d2, c0, c1, c2)  # φ̇ × (φ × φ̇)
    rate = p0 * d0 + p1 * d1 + p2 * d2
    motion[1, 3] = e0 + a * f0 + b * ff0 + da * rate * c0 + db * rate * cc0 + b * g0
    motion[1, 4] = e1 + a * f1 + b * ff1 + da * rate * c1 + db * rate * cc1 + b * g1
    motion[1, 5] = e2 + a * f2 + b * ff2 + da * rate * c2 + db * rate * cc2 + b * g2


@njit(cache=True)
def sampled_se3_sample(times, coefficients, first, last, origin, t, homogeneous, motion):
    """A :class:`SampledSE3` sample at t: H (4, 4) and motion (2, 6) = ((ṗ, ω), (p̈, ω̇))
    from the cubic pieces of (p, φ) (:func:`cubic_sample`, :func:`rotation_sample`)."""
    sample = np.empty((3, 6))
    cubic_sample(times, coefficients, first, last, t, sample)
    rotation_sample(sample, origin, homogeneous, motion)
    for j in range(3):
        homogeneous[j, 3] = sample[0, j]
        motion[0, j] = sample[1, j]
        motion[1, j] = sample[2, j]
        homogeneous[3, j] = 0.0
    homogeneous[3, 3] = 1.0


class SampledSE3:
    """A recorded time series of placements, interpolated on SE(3).

    The position is a C2 cubic spline of the sampled origins (:class:`Sampled`); the
    rotation a C2 cubic spline φ(t) of the rotation vectors φ_k = log3(R_k R_0ᵀ) (in the
    tangent space at the first sample, unwrapped so that consecutive vectors differ by
    less than π), mapped back by R(t) = exp3(φ(t)) R_0: the curve passes through every
    sample and stays on SO(3). World axes, (linear, angular), as :class:`MinJerkSE3`:
    velocity (ṗ, ω), acceleration (p̈, ω̇), with ω = J(φ) φ̇ (J the left Jacobian of
    SO(3)) and ω̇ its exact time derivative.

    Args:
        times: (n,) strictly increasing sample times, n >= 2.
        placements: n ``pin.SE3`` samples.
        bc_type: the splines' end conditions (see :class:`Sampled`).

    ``sample(t)`` returns ``(pin.SE3, velocity (6,), acceleration (6,))``;
    ``sample_homogeneous(t)`` the same as ``(H (4, 4), motion (2, 6))``. The first
    sample is held before ``times[0]``, the last one after ``times[-1]``.
    """

    def __init__(self, times, placements, bc_type="not-a-knot"):
        placements = list(placements)
        for i, placement in enumerate(placements):
            if not isinstance(placement, pin.SE3):
                raise ValueError(
                    f"placements[{i}] is a {type(placement).__name__}, expected pin.SE3")
        times = _sample_times(times)
        if len(placements) != times.shape[0]:
            raise ValueError(f"times has {times.shape[0]} entries but there are "
                             f"{len(placements)} placements")
        self.times = times
        self.placements = [placement.copy() for placement in placements]
        self._origin = placements[0].rotation.copy()
        rotation_vectors = np.empty((len(placements), 3))
        previous = np.zeros(3)
        for k, placement in enumerate(placements):
            rotation_vectors[k] = previous = _unwrapped(
                pin.log3(placement.rotation @ self._origin.T), previous)
        translations = np.array([p.translation for p in placements])
        self._pieces = _CubicPieces(times, np.hstack((translations, rotation_vectors)), bc_type)
        self._origin.flags.writeable = self.times.flags.writeable = False

    @classmethod
    def load(cls, path, key: str | None = None, time: str = "t",
             columns=("x", "y", "z", "qx", "qy", "qz", "qw"), **options):
        """The placements of a CSV or NPZ file.

        CSV: a header row, the time column ``time`` and the seven ``columns`` (position,
        then the unit quaternion in Pinocchio's order x, y, z, w). NPZ: the arrays
        ``time`` (n,) and ``key``, either (n, 7) as in the CSV or (n, 4, 4) homogeneous
        matrices (``columns`` is ignored).
        """
        if str(path).lower().endswith(".npz"):
            times, values = _read_table(path, time, key, None)
        else:
            times, values = _read_table(path, time, key, list(columns))
        if values.shape[1:] == (4, 4):
            placements = [pin.SE3(matrix) for matrix in values]
        elif values.shape[1:] == (7,):
            placements = [pin.XYZQUATToSE3(row) for row in values]
        else:
            raise ValueError(f"{path}: values of shape {values.shape[1:]}, expected (7,) "
                             "(x, y, z, qx, qy, qz, qw) or (4, 4)")
        return cls(times, placements, **options)

    @classmethod
    def from_states(cls, robot, frame: str, times, qs, **options):
        """The placements of ``frame`` at the configurations ``qs`` (n, nq) of ``robot``
        (e.g. a :class:`dynstack.log.Log`'s ``t`` and ``q``): forward kinematics on a data
        of its own, the robot's cache is left as it is."""
        qs = np.asarray(qs, dtype=float)
        if qs.ndim != 2 or qs.shape[1] != robot.nq:
            raise ValueError(f"qs has shape {qs.shape}, expected (n, {robot.nq}) for {robot.name}")
        model = robot.model
        data = model.createData()
        if not model.existFrame(frame):
            raise ValueError(f"{robot.name} has no frame {frame!r}")
        frame_id = model.getFrameId(frame)
        placements = []
        for q in qs:
            pin.framesForwardKinematics(model, data, q)
            placements.append(data.oMf[frame_id].copy())
        return cls(times, placements, **options)

    def sample(self, t: float):
        homogeneous, motion = self.sample_homogeneous(t)
        return pin.SE3(homogeneous), motion[0], motion[1]

    def sample_homogeneous(self, t: float):
        """(H (4, 4), motion (2, 6)): :meth:`sample` as arrays (see the module docstring)."""
        homogeneous, motion = np.empty((4, 4)), np.empty((2, 6))
        pieces = self._pieces
        sampled_se3_sample(pieces.times, pieces.coefficients, pieces.first, pieces.last,
                           self._origin, float(t), homogeneous, motion)
        return homogeneous, motion


def _unwrapped(phi: np.ndarray, previous: np.ndarray) -> np.ndarray:
    """The rotation vector of exp3(φ) (φ from log3, |φ| <= π) closest to ``previous``:
    φ + 2πk φ/|φ| for the integer k that minimises the distance."""
    theta = float(np.linalg.norm(phi))
    if theta < 1e-12:
        axis = previous / max(float(np.linalg.norm(previous)), 1e-300)
        k = np.round(float(previous @ axis) / (2.0 * np.pi))
        return phi + 2.0 * np.pi * k * axis if k else phi
    axis = phi / theta
    k = np.round((float(previous @ axis) - theta) / (2.0 * np.pi))
    return phi + 2.0 * np.pi * k * axis


def se3_keyframes(trajectory):
    """(times, positions, position deltas, rotations, rotation deltas) of a
    :class:`MinJerkSE3`, or of a :class:`Constant` placement as two equal keyframes (the
    arrays ``tasks._kernels.min_jerk_se3_sample`` reads: its sample is then the constant,
    bitwise); None for any other trajectory."""
    if type(trajectory) is MinJerkSE3:
        return (trajectory.times, trajectory._positions, trajectory._position_deltas,
                trajectory._rotations, trajectory._rotation_deltas)
    if type(trajectory) is Constant and isinstance(trajectory.value, pin.SE3):
        placement = trajectory.value
        zeros = np.zeros((1, 3))
        return (np.array([0.0, 1.0]), np.array([placement.translation] * 2), zeros,
                np.array([placement.rotation] * 2), zeros)
    return None
