"""Benchmark of the hqp backends on robot-sized slowly varying hierarchies.

    python benchmarks/bench_hqp.py [--steps 200]

active_set cold and warm (warm_start = previous active_set) vs daqp vs cascade, on
n = 44 with levels [8, 32, 6, 6, 3, 6, 38] (RED-like) and n = 94 with
[38, 12, 8, 32, 6, 6, 3, 6, 38, 32] (explicit-HQP-like): median and p90 µs, iterations,
ratios. Many inequality rows are active and drift slowly: cold needs tens of active-set
iterations, the warm start few.
"""

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_variable] = "1"
print("BLAS pinned to one thread: OMP/OPENBLAS/MKL_NUM_THREADS=1")

import argparse  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from dynstack.hqp import solve  # noqa: E402
from tests.hqp.generators import ROBOT_44, ROBOT_94, robot_like_sequence  # noqa: E402


def run(problems, solver, warm, repeats):
    times, iterations, previous = [], [], None
    for levels in problems:
        best = np.inf
        for _ in range(repeats):
            start = time.perf_counter()
            solution = solve(levels, solver=solver, warm_start=previous if warm else None)
            best = min(best, time.perf_counter() - start)
        previous = solution.active_set
        times.append(best * 1e6)
        iterations.append(solution.iterations)
    return np.array(times), np.array(iterations)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    for n, sizes in (ROBOT_44, ROBOT_94):
        problems = robot_like_sequence(0, n, sizes, args.steps)
        solve(problems[0])  # numba compilation / cache load
        print(f"\nn = {n}, levels {list(sizes)}, {args.steps} slowly changing problems")
        print(f"{'backend':18s} {'median µs':>10s} {'p90 µs':>10s} {'iter median':>12s} {'iter max':>9s}")
        cases = [("active_set", False), ("active_set", True), ("daqp", False)]
        if n == 44:
            cases.append(("cascade", False))
        medians = {}
        for solver, warm in cases:
            count = args.steps if solver != "cascade" else min(args.steps, 20)
            times, iterations = run(problems[:count], solver, warm, 1 if solver == "cascade" else args.repeats)
            label = solver + (" warm" if warm else " cold" if solver == "active_set" else "")
            medians[label] = np.median(times)
            print(f"{label:18s} {np.median(times):10.0f} {np.percentile(times, 90):10.0f} "
                  f"{np.median(iterations):12.0f} {iterations.max():9d}")
        cold, warm, daqp = medians["active_set cold"], medians["active_set warm"], medians["daqp"]
        print(f"ratios (medians): warm/cold {warm / cold:.2f}, cold/daqp {cold / daqp:.2f}, "
              f"warm/daqp {warm / daqp:.2f}")


if __name__ == "__main__":
    main()
