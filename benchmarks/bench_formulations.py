"""Benchmark of the three formulations on Experiment A's stack (issue 4).

Talos, double support, the 7-level stack of the waist scenario with its moving
references, 1000 cycles (1 s at 1 kHz) per formulation and HQP backend, all in one run
on this machine. Prints medians and p90 of the paper's two costs (formulation: all of
the cycle but the solver call, Pinocchio included; solver: the HQP or pseudo-inverse
call) and the ratios the paper reports.

BLAS is pinned to one thread (set below, before numpy is imported).

    python benchmarks/bench_formulations.py [--cycles 1000] [--json FILE]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402

import numpy as np  # noqa: E402

from dynstack.scenarios import make  # noqa: E402

CASES = [("pinv", "pinv"), ("hqp", "active_set"), ("red", "active_set"), ("hqp", "daqp"), ("red", "daqp")]
WARMUP_CYCLES = 20


def measure(formulation: str, solver: str, cycles: int) -> dict:
    scenario = make("waist", formulation=formulation, solver=solver,
                    duration=(cycles + WARMUP_CYCLES) * 1e-3)
    log = scenario.run()
    keep = slice(WARMUP_CYCLES, None)
    figures = {"formulation": formulation, "solver": solver, "cycles": cycles}
    for key in ("formulation_time", "solver_time"):
        samples = log[key][keep] * 1e6
        figures[key.replace("_time", "_us")] = {
            "median": float(np.median(samples)), "p90": float(np.percentile(samples, 90)),
        }
    figures["phases_us"] = {
        key.split("/", 1)[1]: float(np.median(log[key][keep]) * 1e6)
        for key in log.columns if key.startswith("time/")
    }
    cycle = (log["formulation_time"][keep] + log["solver_time"][keep]) * 1e6
    figures["cycle_us"] = {"median": float(np.median(cycle)), "p90": float(np.percentile(cycle, 90))}
    figures["iterations"] = {"median": float(np.median(log["iterations"][keep])),
                             "max": float(np.max(log["iterations"][keep]))}
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    print("BLAS pinned to one thread (OMP/OPENBLAS/MKL/NUMBA_NUM_THREADS=1)")
    print(f"Talos, Exp. A stack, double support, {args.cycles} cycles per case\n")
    rows = [measure(formulation, solver, args.cycles) for formulation, solver in CASES]
    header = f"{'formulation':<12}{'solver':<12}{'form. med':>10}{'p90':>8}{'solver med':>11}{'p90':>8}{'cycle med':>10}{'p90':>8}{'iter':>6}"
    print(header)
    print("-" * len(header))
    for r in rows:
        print(f"{r['formulation']:<12}{r['solver']:<12}"
              f"{r['formulation_us']['median']:>10.1f}{r['formulation_us']['p90']:>8.1f}"
              f"{r['solver_us']['median']:>11.1f}{r['solver_us']['p90']:>8.1f}"
              f"{r['cycle_us']['median']:>10.1f}{r['cycle_us']['p90']:>8.1f}"
              f"{r['iterations']['median']:>6.0f}")
    phases = list(rows[0]["phases_us"])
    print("\nmedian µs of the parts of the formulation time (Command.timings.phases)")
    print(f"{'formulation':<12}{'solver':<12}" + "".join(f"{p:>13}" for p in phases))
    for r in rows:
        print(f"{r['formulation']:<12}{r['solver']:<12}"
              + "".join(f"{r['phases_us'].get(p, float('nan')):>13.1f}" for p in phases))
    by_case = {(r["formulation"], r["solver"]): r for r in rows}
    print("\nratios of medians (paper, Sec. IV-A: HQP solver ≈ 1.3 × PINV, RED ≈ 0.25 × HQP)")
    pinv_solver = by_case["pinv", "pinv"]["solver_us"]["median"]
    for backend in ("active_set", "daqp"):
        red = by_case["red", backend]["solver_us"]["median"]
        hqp = by_case["hqp", backend]["solver_us"]["median"]
        verdict = "meets" if red <= 0.25 * hqp else "MISSES"
        print(f"  {backend:<10} RED solver / HQP solver = {red / hqp:.2f}  ({verdict} the 0.25 goal)")
        print(f"  {backend:<10} HQP solver / PINV solver = {hqp / pinv_solver:.2f}")
    red_cycle = by_case["red", "active_set"]["cycle_us"]["median"]
    verdict = "meets" if red_cycle <= 160 else "MISSES"
    print(f"  RED whole cycle median = {red_cycle:.0f} µs ({verdict} the 160 µs goal)")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=2)


if __name__ == "__main__":
    main()
