"""Robustness studies: push-recovery sweeps of MuJoCo runs on Ray (docs/robustness.md).

``run_sweep(variations, "results.parquet", workers=2)`` runs one Ray task per
:class:`Variation` (made by :func:`grid` or :func:`sample`) and streams one row per run
to a Parquet file; :func:`run_variation` is that one run, in-process;
:func:`capture_bound` is the linear inverted pendulum's limit the results are compared
with; :func:`bisect_pushes` finds the largest survived push per direction.
"""

from dynstack.sweep.capture import capture_bound, edge_distance, support_polygon
from dynstack.sweep.grid import Variation, grid, parse_range, sample
from dynstack.sweep.run_one import run_variation


def __getattr__(name):  # the Ray and pyarrow parts load on first use
    if name in ("run_sweep", "read_results"):
        from dynstack.sweep import driver
        return getattr(driver, name)
    if name == "bisect_pushes":
        from dynstack.sweep.bisection import bisect_pushes
        return bisect_pushes
    raise AttributeError(name)


__all__ = ["Variation", "bisect_pushes", "capture_bound", "edge_distance", "grid",
           "parse_range", "read_results", "run_sweep", "run_variation", "sample",
           "support_polygon"]
