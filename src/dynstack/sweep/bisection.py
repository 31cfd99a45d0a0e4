"""The largest survived push of each cell, by bisection on the push force.

A *cell* is a variation without its force (a direction, a formulation, a support, ...).
Survival is taken as monotone in the force within a cell: :func:`bisect_pushes` first
runs every cell at ``high``; a cell that survives it is reported as surviving at least
``high`` (censored); the others are bisected ``steps`` times on (``low``, ``high``),
``low`` taken as survived (0 N, no push, by default). A run that ended on an error
counts as not survived, and the cell's ``errors`` says how many did. Every round runs
all cells at once
(one Ray task per run, :func:`dynstack.sweep.driver.run_sweep`), into the same Parquet
file, so that a rerun reuses every run already made. The resolution is
(high − low) / 2^steps.
"""

from __future__ import annotations

from dataclasses import replace

from dynstack.sweep.driver import run_sweep, start_ray
from dynstack.sweep.grid import Variation


def bisect_pushes(cells, out, low: float = 0.0, high: float = 600.0, steps: int = 7,
                  workers: int | None = None, address: str | None = None,
                  progress: bool = True) -> list[dict]:
    """One dict per cell: the cell's fields, ``largest_survived`` N (``low`` if none
    survived), ``smallest_failed`` N (None when ``high`` survived), their impulses,
    the cell's ``capture_bound`` N·s and ``bound_fraction`` (largest survived impulse /
    bound), ``errors`` (runs that ended on an error) and ``rows``, the runs made."""
    import ray
    if not (0 <= low < high):
        raise ValueError(f"bisection needs 0 <= low < high, got {low!r}, {high!r}")
    cells = [replace(cell, push_force=0.0) for cell in cells]
    bounds = {cell: [low, high] for cell in cells}
    verdicts: dict[Variation, dict] = {}
    started = start_ray(workers, address)
    try:
        for round_ in range(steps + 1):
            probes = {}
            for cell, (lo, hi) in bounds.items():
                if round_ > 0 and hi is None:
                    continue
                force = high if round_ == 0 else 0.5 * (lo + hi)
                probes[cell] = replace(cell, push_force=float(force))
            rows = {row["key"]: row for row in
                    run_sweep(probes.values(), out, progress=progress).to_pylist()}
            for cell, probe in probes.items():
                row = rows[probe.key()]
                verdicts[probe] = row
                if row["survived"]:
                    bounds[cell][0] = probe.push_force
                    if round_ == 0:
                        bounds[cell][1] = None
                else:
                    bounds[cell][1] = probe.push_force
    finally:
        if started:
            ray.shutdown()
    return [_summary(cell, bounds[cell], verdicts) for cell in cells]


def _summary(cell: Variation, bound: list, verdicts: dict) -> dict:
    lo, hi = bound
    rows = [row for probe, row in verdicts.items() if replace(probe, push_force=0.0) == cell]
    capture = next((r["capture_bound"] for r in rows if r["capture_bound"] > 0), float("nan"))
    impulse = lo * cell.push_duration
    return {**cell.as_row(), "largest_survived": lo, "smallest_failed": hi,
            "largest_survived_impulse": impulse,
            "smallest_failed_impulse": None if hi is None else hi * cell.push_duration,
            "capture_bound": capture, "bound_fraction": impulse / capture,
            "errors": sum(1 for r in rows if r["error"] is not None),
            "rows": sorted(rows, key=lambda r: r["push_force"])}
