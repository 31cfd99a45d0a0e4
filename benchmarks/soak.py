"""Soak benchmark (issue 8): 60 s simulated of the waist scenario at 1 kHz.

The control loop of Scenario.run without the log (a log grows by design): each
cycle on_cycle → Controller.step → rigid-contact integration. Reports, per 10 s
window, the median and p90 of the cycle time, the resident memory (RSS), the number
of live Python objects (gc; tracemalloc would slow every allocation) and the drift of
the feet from where their contacts were made. BLAS pinned to one thread.

    python benchmarks/soak.py [--seconds 60] [--formulation red] [--solver active_set]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
import gc  # noqa: E402

import numpy as np  # noqa: E402

from dynstack.scenarios import make  # noqa: E402

WINDOW = 10.0  # s of simulated time per reported window


def rss_mib() -> float:
    with open("/proc/self/statm") as handle:
        pages = int(handle.read().split()[1])
    return pages * resource.getpagesize() / 2**20


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--formulation", default="red")
    parser.add_argument("--solver", default="active_set")
    args = parser.parse_args()
    scenario = make("waist", formulation=args.formulation, solver=args.solver, duration=args.seconds)
    robot, controller, integrator = scenario.robot, scenario.controller, scenario.integrator
    q, v = scenario.q0.copy(), scenario.v0.copy()
    feet = {name: None for name in controller.contacts}
    n_cycles = int(round(args.seconds / scenario.dt))
    per_window = int(round(WINDOW / scenario.dt))
    cycle_times = np.empty(n_cycles)  # preallocated: the soak's own records must not grow the RSS
    statuses = {}
    objects_start = rss_start = None
    print(f"soak: waist, {args.formulation}/{args.solver}, {args.seconds:.0f} s at "
          f"{1 / scenario.dt:.0f} Hz, BLAS threads: 1")
    print(f"{'window':>12}{'cycle med µs':>14}{'p90 µs':>9}{'RSS MiB':>9}{'objects':>10}{'foot drift mm':>15}")
    for i in range(n_cycles):
        t = i * scenario.dt
        scenario.on_cycle(t)
        start = time.perf_counter()
        command = controller.step(q, v, t)
        cycle_times[i] = time.perf_counter() - start
        statuses[command.status] = statuses.get(command.status, 0) + 1
        if i == 0:
            for name, contact in controller.contacts.items():
                feet[name] = robot.placement(contact.frame).translation.copy()
        q, v = integrator.step(q, v, command.qdd, controller.contacts.values())
        if i == 100:  # after the first cycles (imports, caches, JIT)
            objects_start, rss_start = len(gc.get_objects()), rss_mib()
        if (i + 1) % per_window == 0:
            window = cycle_times[i + 1 - per_window : i + 1] * 1e6
            robot.update(q, v)
            drift = max(np.linalg.norm(robot.placement(controller.contacts[name].frame).translation - p0)
                        for name, p0 in feet.items())
            print(f"{t + scenario.dt - WINDOW:>5.0f}-{t + scenario.dt:<5.0f} s"
                  f"{np.median(window):>14.1f}{np.percentile(window, 90):>9.1f}"
                  f"{rss_mib():>9.1f}{len(gc.get_objects()):>10d}{drift * 1e3:>15.3f}")
    objects_end, rss_end = len(gc.get_objects()), rss_mib()
    print(f"\nlive objects {objects_start} -> {objects_end}, "
          f"RSS {rss_start:.1f} -> {rss_end:.1f} MiB; solver statuses {statuses}")


if __name__ == "__main__":
    main()
