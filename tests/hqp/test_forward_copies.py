"""The compiler pass of the solver's driver (:mod:`dynstack.hqp._forward_copies`): the
driver compiled with it pays far fewer reference counts than with numba's own pipeline
(what the pass is for; without it the replayed problems took 1.4–1.7 × as long). That it
changes no result is what every other hqp test checks, on the driver as compiled."""

import re

import numpy as np
from numba import njit

from dynstack.hqp import Level, solve_problem, validate_levels
from dynstack.hqp import _hcod_kernels as kernels


def _reference_counts(llvm: str) -> int:
    return len(re.findall(r"call void @NRT_(?:incref|decref)", llvm))


def test_the_driver_pays_fewer_reference_counts_than_with_numbas_pipeline():
    rng = np.random.default_rng(0)
    levels = validate_levels([Level(rng.standard_normal((4, 8)), -np.ones(4), np.ones(4), "a"),
                              Level(rng.standard_normal((3, 8)), np.zeros(3), np.zeros(3), "b")])
    solve_problem(levels, solver="active_set")  # compiles (or loads) the driver
    signature = kernels.solve_hierarchy.signatures[0]
    forwarded = njit(pipeline_class=kernels.StageDriverCompiler)(kernels.solve_hierarchy.py_func)
    plain = njit(kernels.solve_hierarchy.py_func)
    counts = {}
    for name, dispatcher in (("forwarded", forwarded), ("plain", plain)):
        dispatcher.compile(signature)
        counts[name] = _reference_counts(dispatcher.inspect_llvm(signature))
    assert counts["forwarded"] < 0.6 * counts["plain"], counts
