"""Runs per minute of a push sweep on a local Ray with 1 and with 2 workers.

    python -m dynstack.bench.sweep_scaling [--runs 16] [--duration 1.0] [--pairs 3]

Each measurement starts Ray with N CPUs, warms every worker up with one run (imports,
numba caches, the robot), then times ``runs`` pushed waist runs of ``duration`` s (one
Ray task each, :func:`dynstack.sweep.run_one.run_variation`, results gathered as they
come, no file). 1 and 2 workers alternate ``pairs`` times in one process, so that both
see the same machine load; the ratio of each pair and the best pair are printed (the
target of docs/robustness.md: 2 workers give ≥ 1.7 × the runs per minute of 1).
"""

from __future__ import annotations

import argparse
import os
import time

from dynstack.sweep.grid import grid


def runs_per_minute(workers: int, runs: int, duration: float) -> float:
    """Timed runs per minute with ``workers`` local Ray CPUs (module docstring)."""
    import ray

    from dynstack.sweep.driver import start_ray
    from dynstack.sweep.run_one import run_variation
    variations = grid(push_force=[50.0], duration=[duration], push_start=[0.1],
                      push_direction=[45.0 * k for k in range(runs)])
    start_ray(workers=workers)
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_variation)
        ray.get([remote.remote(v.as_row()) for v in variations[:workers]])  # warm-up
        began = time.perf_counter()
        rows = ray.get([remote.remote(v.as_row()) for v in variations])
        elapsed = time.perf_counter() - began
    finally:
        ray.shutdown()
    errors = [r["error"] for r in rows if r["error"] is not None]
    if errors:
        raise RuntimeError(f"{len(errors)} runs failed: {errors[0]}")
    return 60.0 * len(rows) / elapsed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16, help="timed runs per measurement")
    parser.add_argument("--duration", type=float, default=1.0, help="simulated s per run")
    parser.add_argument("--pairs", type=int, default=3, help="alternations of 1 and 2 workers")
    args = parser.parse_args(argv)
    ratios = []
    for k in range(args.pairs):
        one = runs_per_minute(1, args.runs, args.duration)
        two = runs_per_minute(2, args.runs, args.duration)
        ratios.append(two / one)
        print(f"pair {k + 1}: 1 worker {one:.1f} runs/min, 2 workers {two:.1f} runs/min, "
              f"ratio {two / one:.2f} (load average {os.getloadavg()[0]:.1f} on "
              f"{os.cpu_count()} CPUs)", flush=True)
    print(f"best ratio {max(ratios):.2f}, every pair {', '.join(f'{r:.2f}' for r in ratios)} "
          f"(target ≥ 1.7)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
