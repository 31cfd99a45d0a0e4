"""The numba kernel of :class:`~dynstack.tasks.cop.CoPTask`."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def cop_rows(frame_H, slot, points, normal, tangents, reference, centred, weight, first_column,
             E_f, lower, upper):
    """E_f[k, c + 3i : c + 3i + 3] = w ((x_i − p_ref)·t_k) nᵀ and lower = upper = 0 for the
    two tangents t_k: Σ_i ((x_i − p_ref)·t_k)(n·f_i) = 0, the contact's centre of pressure
    at p_ref along t_k. x_i = R p_i + o: the points (k, 3) of the frame of row ``slot`` of
    the frame placements (``Robot.frame_batch``), c = ``first_column`` of the contact.
    With ``centred``, p_ref is the centre of the points instead of ``reference``."""
    H = frame_H[slot]
    n_points = points.shape[0]
    target = np.empty(3)
    for axis in range(3):
        if centred:  # H applied to the mean of the points
            target[axis] = H[axis, 3]
            for j in range(3):
                mean = 0.0
                for i in range(n_points):
                    mean += points[i, j]
                target[axis] += H[axis, j] * mean / n_points
        else:
            target[axis] = reference[axis]
    for i in range(points.shape[0]):
        for k in range(2):
            lever = 0.0
            for axis in range(3):
                x = (H[axis, 0] * points[i, 0] + H[axis, 1] * points[i, 1]
                     + H[axis, 2] * points[i, 2] + H[axis, 3])
                lever += (x - target[axis]) * tangents[k, axis]
            for axis in range(3):
                E_f[k, first_column + 3 * i + axis] = weight * lever * normal[axis]
    for k in range(2):
        lower[k] = 0.0
        upper[k] = 0.0
