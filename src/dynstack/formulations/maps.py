"""Affine maps from a formulation's decision variable x to the physical variables.

Every formulation writes q̈ = Mq x + mq, τ = Mτ x + mτ and f = Mf x + mf
(DESIGN.md). A map acts on a contiguous block of columns of x; its matrix is either
dense or the identity (the explicit HQP, whose x contains q̈, τ and f themselves),
so that projecting a task costs a product only where there is one to do.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np


class AffineMap(NamedTuple):
    """y = M x[columns] + offset; ``matrix=None`` means M is the identity (immutable; a
    NamedTuple, built every cycle in a fraction of a frozen dataclass's time)."""

    matrix: np.ndarray | None
    offset: np.ndarray
    columns: slice

    @property
    def size(self) -> int:
        """Dimension of the physical variable y."""
        return self.offset.shape[0]

    def add_left_product(self, E: np.ndarray, out: np.ndarray) -> None:
        """out[:, columns] += E M: the rows E y written on x."""
        if self.matrix is None:
            out[:, self.columns] += E
        else:
            out[:, self.columns] += E @ self.matrix

    def write_left_product(self, E: np.ndarray, out: np.ndarray) -> None:
        """out[:, columns] = E M (overwrites; cheaper than the sum when out is zero)."""
        if self.matrix is None:
            out[:, self.columns] = E
        else:
            np.matmul(E, self.matrix, out=out[:, self.columns])

    def apply(self, x: np.ndarray) -> np.ndarray:
        """y = M x[columns] + offset."""
        if self.matrix is None:
            return x[self.columns] + self.offset
        return self.matrix @ x[self.columns] + self.offset


def project_rows(rows, maps: "PhysicalMaps", force_slices: dict[str, slice]):
    """Write task rows E_qdd q̈ + E_tau τ + E_f f ∈ [lower, upper] on x (DESIGN.md).

    A_x = E_qdd Mq + E_tau Mτ + E_f Mf, and the bounds shift by −(E_qdd mq + E_tau mτ + E_f mf).
    This is the one projection every formulation uses; no task-specific code.

    Returns (A_x, lower_x, upper_x).
    """
    A_x, shift = projection(rows, maps, force_slices)
    return A_x, rows.lower - shift, rows.upper - shift


def projection(rows, maps: "PhysicalMaps", force_slices: dict[str, slice], include_qdd: bool = True):
    """(A_x, shift) of :func:`project_rows`: the rows on x are lower − shift ≤ A_x x ≤ upper − shift.

    ``include_qdd=False`` projects the E_tau and E_f blocks only (the caller did E_qdd).
    """
    m = rows.lower.shape[0]
    A_x = np.zeros((m, maps.n_x))
    shift = np.zeros(m)
    if include_qdd and rows.E_qdd is not None:
        maps.qdd.add_left_product(rows.E_qdd, A_x)
        shift += rows.E_qdd @ maps.qdd.offset
    if rows.E_tau is not None:
        tau_map = maps.require_tau()
        tau_map.add_left_product(rows.E_tau, A_x)
        shift += rows.E_tau @ tau_map.offset
    if rows.E_f:
        force_map = maps.require_forces()
        for contact_name, E_block in rows.E_f.items():
            block = force_slices.get(contact_name)
            if block is None:
                raise ValueError(
                    f"task rows refer to contact {contact_name!r}, which is not active; "
                    f"active contacts: {sorted(force_slices)}"
                )
            E_full = np.zeros((m, force_map.size))
            E_full[:, block] = E_block
            force_map.add_left_product(E_full, A_x)
            shift += E_full @ force_map.offset
    return A_x, shift


@dataclass
class PhysicalMaps:
    """The three affine maps of a formulation, for the current contact set.

    ``tau`` and ``forces`` may be None when no task of the stack needs them and the
    formulation skips computing them (issue 4: maps no task needs are not computed).
    """

    n_x: int
    qdd: AffineMap
    tau: AffineMap | None
    forces: AffineMap | None

    def require_tau(self) -> AffineMap:
        if self.tau is None:
            raise RuntimeError("the torque map was not computed: declare needs_tau when building")
        return self.tau

    def require_forces(self) -> AffineMap:
        if self.forces is None:
            raise RuntimeError("the force map was not computed: declare needs_forces when building")
        return self.forces
