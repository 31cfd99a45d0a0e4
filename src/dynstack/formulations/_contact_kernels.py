"""numba kernels of the contact set: point maps per cycle, and the diagnostics of f.

Both are tens of scalar operations per contact point: in numpy, the call overhead of
the dozen small array operations each needs is most of their cost.

A contact's block of f is a run of 3-vectors ("slots", the rows of ``positions`` and
``normals``). Its kind (column 4 of the contact table, ``Contact.kernel_kind``) says
what they are: ``POINTS``, one point force per point; ``WRENCH``, the force then the
moment of one wrench at a point c (:class:`dynstack.surface_contact.SurfaceContact`),
two slots both at c.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from dynstack.contacts import WRENCH
from dynstack.tasks._kernels import contact_rhs


@njit(cache=True)
def write_contact_motion(table, floats, frame_H, frame_J, frame_v, frame_drift, J6_all,
                         rhs_all, origins, X_all, J_all, positions_all):
    """Every contact's rows of the contact set (:class:`ContactSet`): its motion rows
    J6 q̈ = rhs (:func:`contact_rhs`), its frame origin and its point rows
    (:func:`write_contact_rows`), then for a ``WRENCH`` contact the moment rows
    (:func:`write_moment_rows`). Row j of ``table``: the contact's frame slot in the
    frame arrays (``Robot.frame_batch``), first slot, number of points, offset of its
    ``Contact.corrector_parameters`` in ``floats`` and kind."""
    rhs = np.empty(6)
    for j in range(table.shape[0]):
        slot, first, k, fo = table[j, 0], table[j, 1], table[j, 2], table[j, 3]
        placement = frame_H[slot]
        contact_rhs(floats[fo:], placement, frame_v[slot], frame_drift[slot], rhs)
        points = floats[fo + 18 : fo + 18 + 3 * k].reshape((k, 3))
        write_contact_rows(points, placement[:3, :3], placement[:3, 3], frame_J[slot], rhs, j,
                           first, J6_all, rhs_all, origins, X_all, J_all, positions_all)
        if table[j, 4] == WRENCH:
            write_moment_rows(frame_J[slot], j, first + 1, X_all, J_all, positions_all)


@njit(cache=True)
def write_moment_rows(J6, j, slot, X_all, J_all, positions_all):
    """The moment rows of contact j's wrench, in slot ``slot`` (the one after its force):
    X = [0, I₃] (the moment acts through the angular velocity: J = J6's angular rows),
    and the slot's position, that of the force's slot."""
    row = 3 * slot
    for a in range(3):
        X_all[row + a, 6 * j + 3 + a] = 1.0
        J_all[row + a] = J6[3 + a]
        positions_all[slot, a] = positions_all[slot - 1, a]


@njit(cache=True)
def write_contact_rows(points, rotation, translation, J6, rhs, j, first, J6_all, rhs_all,
                       origins, X_all, J_all, positions_all):
    """Contact j's rows of the stacked quantities (paper Sec. III-E).

    Its motion rows J6 (6 × nv), rhs (6,) go to rows 6j:6j+6 of J6_all, rhs_all, its
    frame origin to origins[j], and its k points, numbered from ``first``, to the point
    rows (:func:`write_point_rows`).
    """
    for a in range(6):
        J6_all[6 * j + a] = J6[a]
        rhs_all[6 * j + a] = rhs[a]
    origins[j] = translation
    k = points.shape[0]
    rows = slice(3 * first, 3 * (first + k))
    write_point_rows(points, rotation, translation, J6, X_all[rows, 6 * j : 6 * j + 6],
                     J_all[rows], positions_all[first : first + k])


@njit(cache=True)
def write_point_rows(points, rotation, translation, J6, X, J, positions):
    """One contact's rows of the stacked point quantities (paper Sec. III-E).

    For point i at r_i = R p_i from the frame origin: positions[i] = t + r_i, the rows
    X[3i:3i+3] = [I₃, −[r_i]×] of J_points = X J6, and J[3i:3i+3] = J6_lin − [r_i]× J6_ang
    (the same product, without the zeros). ``X`` is the contact's (3k, 6) zero block.
    """
    k = points.shape[0]
    nv = J6.shape[1]
    for i in range(k):
        px, py, pz = points[i, 0], points[i, 1], points[i, 2]
        rx = rotation[0, 0] * px + rotation[0, 1] * py + rotation[0, 2] * pz
        ry = rotation[1, 0] * px + rotation[1, 1] * py + rotation[1, 2] * pz
        rz = rotation[2, 0] * px + rotation[2, 1] * py + rotation[2, 2] * pz
        positions[i, 0], positions[i, 1], positions[i, 2] = (translation[0] + rx,
                                                             translation[1] + ry,
                                                             translation[2] + rz)
        row = 3 * i
        X[row, 0] = X[row + 1, 1] = X[row + 2, 2] = 1.0
        # −[r]× = [[0, r_z, −r_y], [−r_z, 0, r_x], [r_y, −r_x, 0]]
        X[row, 4], X[row, 5] = rz, -ry
        X[row + 1, 3], X[row + 1, 5] = -rz, rx
        X[row + 2, 3], X[row + 2, 4] = ry, -rx
        for col in range(nv):
            wx, wy, wz = J6[3, col], J6[4, col], J6[5, col]
            J[row, col] = J6[0, col] + rz * wy - ry * wz
            J[row + 1, col] = J6[1, col] - rz * wx + rx * wz
            J[row + 2, col] = J6[2, col] + ry * wx - rx * wy


@njit(cache=True)
def force_diagnostics(f, positions, normals, table, frame_origins, ground_height, unloaded):
    """Wrenches, centres of pressure and the ZMP of the stacked contact forces f.

    Returns (wrenches (m, 6): (Σ f_i, Σ r_i × f_i) at each contact frame origin, r_i the
    offset of point i from it; cops (m, 3): Σ (n·f_i) x_i / Σ n·f_i, NaN when that sum is
    ≤ ``unloaded`` (:func:`dynstack.contacts.unloaded_force`); zmp (3,): the point of
    z = h where the moment of all the forces has no horizontal component, NaN when
    F_z ≤ ``unloaded``). A ``WRENCH`` contact's rows: :func:`wrench_diagnostics`.
    ``table``: the contact table of :func:`write_contact_motion`.
    """
    m = table.shape[0]
    wrenches = np.zeros((m, 6))
    cops = np.zeros((m, 3))
    force = np.zeros(3)
    moments = np.zeros(2)
    for j in range(m):
        first = table[j, 1]
        if table[j, 4] == WRENCH:
            wrench_diagnostics(f, positions[first], normals[first], 3 * first,
                               frame_origins[j], unloaded, wrenches[j], cops[j], force, moments)
            continue
        last = first + table[j, 2]
        pressure_total = 0.0
        for i in range(first, last):
            fx, fy, fz = f[3 * i], f[3 * i + 1], f[3 * i + 2]
            px, py, pz = positions[i, 0], positions[i, 1], positions[i, 2]
            rx = px - frame_origins[j, 0]
            ry = py - frame_origins[j, 1]
            rz = pz - frame_origins[j, 2]
            wrenches[j, 0] += fx
            wrenches[j, 1] += fy
            wrenches[j, 2] += fz
            wrenches[j, 3] += ry * fz - rz * fy
            wrenches[j, 4] += rz * fx - rx * fz
            wrenches[j, 5] += rx * fy - ry * fx
            pressure = normals[i, 0] * fx + normals[i, 1] * fy + normals[i, 2] * fz
            pressure_total += pressure
            cops[j, 0] += pressure * px
            cops[j, 1] += pressure * py
            cops[j, 2] += pressure * pz
            force[0] += fx
            force[1] += fy
            force[2] += fz
            moments[0] += py * fz - pz * fy
            moments[1] += pz * fx - px * fz
        for a in range(3):
            cops[j, a] = cops[j, a] / pressure_total if pressure_total > unloaded else np.nan
    zmp = np.full(3, np.nan)
    if force[2] > unloaded:
        zmp[0] = (ground_height * force[0] - moments[1]) / force[2]
        zmp[1] = (ground_height * force[1] + moments[0]) / force[2]
        zmp[2] = ground_height
    return wrenches, cops, zmp


@njit(cache=True)
def wrench_diagnostics(f, c, normal, start, origin, unloaded, wrench, cop, force, moments):
    """One wrench (F, M) = f[start : start + 6] at the point c: its wrench at the frame
    ``origin``, (F, M + (c − o) × F), into ``wrench``; its CoP c + n × M / (n · F) on the
    plane through c orthogonal to n (NaN when n · F ≤ ``unloaded``) into ``cop``; F and
    the x, y components of c × F + M (the moment at the world origin) added to ``force``
    and ``moments``."""
    fx, fy, fz = f[start], f[start + 1], f[start + 2]
    mx, my, mz = f[start + 3], f[start + 4], f[start + 5]
    rx, ry, rz = c[0] - origin[0], c[1] - origin[1], c[2] - origin[2]
    wrench[0], wrench[1], wrench[2] = fx, fy, fz
    wrench[3] = mx + ry * fz - rz * fy
    wrench[4] = my + rz * fx - rx * fz
    wrench[5] = mz + rx * fy - ry * fx
    nx, ny, nz = normal[0], normal[1], normal[2]
    pressure = nx * fx + ny * fy + nz * fz
    if pressure > unloaded:
        cop[0] = c[0] + (ny * mz - nz * my) / pressure
        cop[1] = c[1] + (nz * mx - nx * mz) / pressure
        cop[2] = c[2] + (nx * my - ny * mx) / pressure
    else:
        cop[0] = cop[1] = cop[2] = np.nan
    force[0] += fx
    force[1] += fy
    force[2] += fz
    moments[0] += c[1] * fz - c[2] * fy + mx
    moments[1] += c[2] * fx - c[0] * fz + my
