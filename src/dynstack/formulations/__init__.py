"""The paper's three formulations behind one interface (DESIGN.md, layer 4).

* ``pinv``: projected inverse dynamics, recursive pseudo-inverses (Sec. II-B), x = τ.
* ``hqp``: explicit hierarchical QP on x = (q̈, τ, f) (Sec. II-C).
* ``red``: reduced HQP on x = (u, ψ) (Sec. III).
"""

from dynstack.formulations.base import Formulation, Problem, Solution
from dynstack.formulations.contact_set import ContactSet
from dynstack.formulations.hqp import ExplicitHQP
from dynstack.formulations.maps import AffineMap, PhysicalMaps, project_rows, projection
from dynstack.formulations.pinv import ProjectedPseudoInverse
from dynstack.formulations.red import ReducedHQP

FORMULATIONS = {"pinv": ProjectedPseudoInverse, "hqp": ExplicitHQP, "red": ReducedHQP}


def make_formulation(name: str, **options) -> Formulation:
    """The formulation called ``name`` (one of FORMULATIONS) built with ``options``."""
    try:
        cls = FORMULATIONS[name]
    except KeyError:
        raise ValueError(
            f"unknown formulation {name!r}; expected one of {sorted(FORMULATIONS)}"
        ) from None
    return cls(**options)


__all__ = [
    "AffineMap", "ContactSet", "ExplicitHQP", "FORMULATIONS", "Formulation", "PhysicalMaps",
    "Problem", "ProjectedPseudoInverse", "ReducedHQP", "Solution", "make_formulation",
    "project_rows", "projection",
]
