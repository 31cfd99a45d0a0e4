"""Read-only numpy views of the joints' quantities in a Pinocchio ``Data``, made from the
addresses of its elements: the frame and COM kernels then read Pinocchio's own memory
(no copy of every joint's placement, velocity, acceleration and Jacobian at each cycle).

The one module that makes views by address: each view is made only after every
element's address was checked to be where the view puts it, and ``joint_views`` returns
None otherwise (the Robot then reads through Pinocchio's functions). The tests compare
what is read through the views with Pinocchio's frame functions on every robot of the
catalogue (tests/robot/test_robot_update.py).
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

from dynstack.robot._frame_kernels import JOINT_PLACEMENT_SIZE


def _address(array: np.ndarray) -> int:
    return array.__array_interface__["data"][0]


def joint_views(data):
    """(placements (n_joints, 12), velocities (n_joints, 6), accelerations at q̈ = 0 with
    gravity (n_joints, 6), joint Jacobians (6, nv)): read-only numpy views of ``data.oMi``,
    ``data.v``, ``data.a_gf`` and ``data.J`` (layouts in
    :mod:`dynstack.robot._frame_kernels`),
    valid for the life of ``data``; None unless every joint's element is where the views
    put it (an SE3 stored as R column-major then its translation, a motion as its linear
    then its angular part, each vector of elements evenly spaced).

    Pinocchio's bindings return each element as a view of ``data``; one view spans them
    all once their addresses are checked."""
    n_joints = len(data.oMi)
    rotations = [data.oMi[i].rotation for i in range(n_joints)]
    translations = [data.oMi[i].translation for i in range(n_joints)]
    if n_joints < 2 or rotations[0].strides != (8, 24):
        return None
    first = _address(rotations[0])
    step = _address(rotations[1]) - first
    if step < 8 * JOINT_PLACEMENT_SIZE or any(
            _address(rotations[i]) != first + i * step
            or _address(translations[i]) != first + i * step + 72 for i in range(n_joints)):
        return None
    placements = as_strided(rotations[0], shape=(n_joints, JOINT_PLACEMENT_SIZE),
                            strides=(step, 8), writeable=False)
    motions = []
    for vector in (data.v, data.a_gf):
        linear = [vector[i].linear for i in range(n_joints)]
        angular = [vector[i].angular for i in range(n_joints)]
        first = _address(linear[0])
        step = _address(linear[1]) - first
        if step < 48 or any(_address(linear[i]) != first + i * step
                            or _address(angular[i]) != first + i * step + 24
                            for i in range(n_joints)):
            return None
        motions.append(as_strided(linear[0], shape=(n_joints, 6), strides=(step, 8),
                                  writeable=False))
    jacobians = data.J
    if jacobians.shape != (6, data.M.shape[0]) or _address(jacobians) != _address(data.J):
        return None
    jacobians.flags.writeable = False
    return placements, motions[0], motions[1], jacobians
