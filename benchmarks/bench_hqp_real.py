"""Capture-and-replay benchmark of the hqp backends on the real problems of the scenarios.

    python benchmarks/bench_hqp_real.py [--duration 1.0] [--repeats 3] [--cache DIR]
                                        [--scenario waist] [--lotus-cycles 300]
                                        [--entry levels|stacked]

Runs the scenario (waist by default, its first ``duration`` s) for the formulations red
and hqp, then lotus (red, cycles 1400 .. 1400 + ``lotus-cycles``, driven by active_set; 0
skips it), captures the ``levels`` of every control cycle (by wrapping the hqp solve the
formulations call), then replays them: active_set cold, active_set warm (warm_start = previous cycle's active_set),
and daqp, timed back to back on each problem. Prints median and p90 µs (best of ``repeats`` per problem) and the ratios
active_set/daqp and warm/cold, and cold vs warm on the problems where cold needs
active-set iterations. BLAS pinned to one thread. ``--entry``: each problem solved through
hqp.solve on its Level list (default; stacking and validation included, ~12 µs on the RED
problems, shared by all backends) or through hqp.solve_stacked on arrays stacked once, the
control loop's entry (validation ~3 µs).
"""

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import pickle  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
import dynstack.hqp as hqp  # noqa: E402

LOTUS_SKIP = 1400
"""First captured cycle of lotus, as in ``dynstack bench``: 300 cycles from there are the
last 100 of double support (7 levels) and the first 200 of single support (8 levels)."""


def capture(scenario, formulation, cycles, skip, solver, cache):
    """The levels list of cycles skip .. skip + cycles of the scenario run (driven by
    ``solver``), stored in / loaded from the directory ``cache`` when given."""
    from dynstack.bench.backends import capture as capture_levels

    path = Path(cache) / f"{scenario}_{formulation}_{skip}_{cycles}_{solver}.pkl" if cache else None
    if path is not None and path.exists():
        return pickle.loads(path.read_bytes())
    problems = capture_levels(scenario, formulation, cycles=cycles, skip=skip, solver=solver)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(pickle.dumps(problems))
    return problems


CASES = (("active_set cold", "active_set", False), ("active_set warm", "active_set", True),
         ("daqp", "daqp", False))


def solver_call(levels, entry):
    """``solve(solver, warm_start)`` of one problem through the entry point: ``levels``
    (hqp.solve on the Level list, which stacks and validates it) or ``stacked`` (the
    control loop's: hqp.solve_stacked on arrays stacked once, outside the timing)."""
    if entry == "levels":
        return lambda solver, warm_start: hqp.solve(levels, solver=solver, warm_start=warm_start)
    problem = hqp.validate_levels(levels)
    arrays = (problem.A, problem.lower, problem.upper, problem.ends, problem.names)
    return lambda solver, warm_start: hqp.solve_stacked(*arrays, solver=solver, warm_start=warm_start)


def replay(problems, repeats, entry="levels"):
    """Per case: times (µs, best of ``repeats``), iterations, statuses. The cases are timed
    back to back on each problem (interleaved), so that a change of the machine's load
    between cases does not bias the ratios; warm starts from the previous warm solution."""
    times = {label: [] for label, _, _ in CASES}
    iterations = {label: [] for label, _, _ in CASES}
    statuses = {label: [] for label, _, _ in CASES}
    previous = None
    for levels in problems:
        call = solver_call(levels, entry)
        for label, solver, warm in CASES:
            best = np.inf
            for _ in range(repeats):
                start = time.perf_counter()
                solution = call(solver, previous if warm else None)
                best = min(best, time.perf_counter() - start)
            if warm:
                previous = solution.active_set
            times[label].append(best * 1e6)
            iterations[label].append(solution.iterations)
            statuses[label].append(solution.status)
    return ({label: np.array(times[label]) for label in times},
            {label: np.array(iterations[label]) for label in iterations}, statuses)


def report(title, problems, repeats, entry):
    """Replay ``problems`` and print the table and ratios of the cases."""
    hqp.solve(problems[0])  # numba compilation / cache load
    sizes = [l.n_rows for l in problems[0]]
    print(f"\n{title}: {len(problems)} problems, n = {problems[0][0].n_cols}, levels {sizes}")
    print(f"{'backend':18s} {'median µs':>10s} {'p90 µs':>10s} {'iter med':>9s} {'iter max':>9s} {'not optimal':>12s}")
    medians = {}
    all_times, all_iterations, all_statuses = replay(problems, repeats, entry)
    for label, _, _ in CASES:
        times, iterations = all_times[label], all_iterations[label]
        medians[label] = (np.median(times), np.percentile(times, 90))
        bad = sum(s != hqp.HQPStatus.OPTIMAL for s in all_statuses[label])
        print(f"{label:18s} {np.median(times):10.0f} {np.percentile(times, 90):10.0f} "
              f"{np.median(iterations):9.0f} {iterations.max():9d} {bad:12d}")
    moving = all_iterations["active_set cold"] > 0
    if moving.any():
        cold_t, warm_t = all_times["active_set cold"][moving], all_times["active_set warm"][moving]
        print(f"the {moving.sum()} problems where cold needs iterations: cold {np.median(cold_t):.0f} µs "
              f"(iter {np.median(all_iterations['active_set cold'][moving]):.0f}), warm "
              f"{np.median(warm_t):.0f} µs (iter {np.median(all_iterations['active_set warm'][moving]):.0f}),"
              f" warm/cold {np.median(warm_t) / np.median(cold_t):.2f} (medians)")
    layouts = [tuple(level.n_rows for level in levels) for levels in problems]
    if len(set(layouts)) > 1:  # e.g. lotus: double then single support
        for layout in sorted(set(layouts), key=layouts.index):
            chosen = np.array([other == layout for other in layouts])
            warm_t, daqp_t = all_times["active_set warm"][chosen], all_times["daqp"][chosen]
            print(f"  levels {list(layout)} ({chosen.sum()} problems): warm {np.median(warm_t):.0f} µs,"
                  f" daqp {np.median(daqp_t):.0f} µs, warm/daqp {np.median(warm_t) / np.median(daqp_t):.2f}")
    cold, warm, daqp = medians["active_set cold"], medians["active_set warm"], medians["daqp"]
    print(f"ratios (median / p90): cold/daqp {cold[0] / daqp[0]:.2f} / {cold[1] / daqp[1]:.2f}, "
          f"warm/daqp {warm[0] / daqp[0]:.2f} / {warm[1] / daqp[1]:.2f}, "
          f"warm/cold {warm[0] / cold[0]:.2f} / {warm[1] / cold[1]:.2f}")
    return medians


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=1.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cache", default=None, help="directory to store/load the captures")
    parser.add_argument("--scenario", default="waist")
    parser.add_argument("--lotus-cycles", type=int, default=300)
    parser.add_argument("--entry", choices=("levels", "stacked"), default="levels",
                        help="hqp.solve on Level lists, or hqp.solve_stacked (the control loop's)")
    args = parser.parse_args()
    print("BLAS pinned to one thread: OMP/OPENBLAS/MKL_NUM_THREADS=1")
    print(f"entry point: {'hqp.solve(levels)' if args.entry == 'levels' else 'hqp.solve_stacked (as the control loop)'}")
    warm = {}
    for formulation in ("red", "hqp"):
        problems = capture(args.scenario, formulation, round(args.duration / 1e-3), 0, "daqp", args.cache)
        warm[formulation] = report(f"{args.scenario} {formulation}", problems, args.repeats, args.entry)["active_set warm"]
    print(f"\n{args.scenario} RED / HQP, active_set warm (median / p90): "
          f"{warm['red'][0] / warm['hqp'][0]:.2f} / {warm['red'][1] / warm['hqp'][1]:.2f}")
    if args.lotus_cycles > 0:
        problems = capture("lotus", "red", args.lotus_cycles, LOTUS_SKIP, "active_set", args.cache)
        report(f"lotus red (cycles {LOTUS_SKIP}..{LOTUS_SKIP + len(problems)})", problems, args.repeats, args.entry)


if __name__ == "__main__":
    main()
