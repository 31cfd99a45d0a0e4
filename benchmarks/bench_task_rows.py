"""Benchmark of the task rows and of Robot.update in the scenarios' stacks (a script, not a test).

For each scenario (RED, active set; the stack as built, after 0.3 s of the scenario),
``cycles`` times at the scenario's state: ``Robot.update``, then the rows of every level
(``Task.compute``, which now includes the first read of the task's frame quantities),
then the frame quantities the formulation reads for the contacts (placement, Jacobian,
drift, and velocity with a damped contact). The sum of the three is what one control
cycle pays for them whichever side computes the frames. Medians and p90 in µs.

With ``--baseline REV`` the same measurement runs first on the sources of git revision
REV (``git archive`` into a temporary folder, run in a subprocess with that ``src`` first
on the path), and the table shows both and the ratio of the medians.

BLAS and numba are pinned to one thread (set below, before numpy is imported).

    python benchmarks/bench_task_rows.py [--cycles 300] [--scenarios waist lotus arm_step]
                                         [--baseline REV] [--json FILE]
"""

from __future__ import annotations

import os

for _variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "NUMBA_NUM_THREADS"):
    os.environ[_variable] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

SCENARIOS = ("waist", "lotus", "arm_step")
WARMUP_CYCLES = 50
REPOSITORY = Path(__file__).resolve().parent.parent


def measure(name: str, cycles: int) -> dict[str, dict[str, float]]:
    """Median and p90 (µs) of update, of each level's rows, of the contact frame reads
    and of their sum, over ``cycles`` cycles after WARMUP_CYCLES untimed ones."""
    from dynstack.controller import _level_rows
    from dynstack.scenarios import make

    scenario = make(name, formulation="red", solver="active_set", duration=0.3)
    scenario.run()
    controller, robot = scenario.controller, scenario.robot
    q, v = scenario.q0.copy(), scenario.v0.copy()
    samples: dict[str, list[float]] = {"update": []}
    samples.update({f"rows:{level.name}": [] for level in controller.stack})
    samples["contact frames"] = []
    clock = time.perf_counter
    for cycle in range(WARMUP_CYCLES + cycles):
        t = 0.1 + 1e-3 * cycle
        start = clock()
        robot.update(q, v)
        timings = [clock() - start]
        for level in controller.stack:
            start = clock()
            _level_rows(level, robot, controller.contacts, t)
            timings.append(clock() - start)
        start = clock()
        for contact in controller.contacts.values():
            robot.placement(contact.frame)
            robot.jacobian(contact.frame)
            robot.drift(contact.frame)
            if contact.kd:
                robot.velocity(contact.frame)
        timings.append(clock() - start)
        if cycle >= WARMUP_CYCLES:
            for key, value in zip(samples, timings, strict=True):
                samples[key].append(value * 1e6)
    arrays = {key: np.array(values) for key, values in samples.items()}
    rows = sum(values for key, values in arrays.items() if key.startswith("rows:"))
    arrays["rows (all levels)"] = rows
    arrays["update + rows + contact frames"] = rows + arrays["update"] + arrays["contact frames"]
    return {key: {"median": float(np.median(values)), "p90": float(np.percentile(values, 90))}
            for key, values in arrays.items()}


def measure_revision(revision: str, cycles: int, scenarios) -> dict:
    """The same measurement on the sources of ``revision``, in a subprocess."""
    with tempfile.TemporaryDirectory(prefix="bench_task_rows_") as folder:
        archive = subprocess.run(["git", "-C", str(REPOSITORY), "archive", revision, "src"],
                                 check=True, capture_output=True).stdout
        archive_path = Path(folder) / "src.tar"
        archive_path.write_bytes(archive)
        with tarfile.open(archive_path) as tar:
            tar.extractall(folder, filter="data")
        output = Path(folder) / "figures.json"
        environment = dict(os.environ, PYTHONPATH=str(Path(folder) / "src"))
        subprocess.run([sys.executable, __file__, "--cycles", str(cycles), "--scenarios",
                        *scenarios, "--json", str(output), "--expect-source",
                        str(Path(folder) / "src")], check=True, env=environment)
        return json.loads(output.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=300)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    parser.add_argument("--baseline", help="git revision to measure first, side by side")
    parser.add_argument("--json", help="write the figures to this file")
    parser.add_argument("--expect-source", help=argparse.SUPPRESS)
    arguments = parser.parse_args()
    import dynstack

    source = Path(dynstack.__file__).resolve().parent.parent
    if arguments.expect_source and source != Path(arguments.expect_source).resolve():
        raise SystemExit(f"dynstack imported from {source}, expected {arguments.expect_source}")
    baseline = (measure_revision(arguments.baseline, arguments.cycles, arguments.scenarios)
                if arguments.baseline else None)
    figures = {name: measure(name, arguments.cycles) for name in arguments.scenarios}
    if arguments.json:
        Path(arguments.json).write_text(json.dumps(figures, indent=2))
    if arguments.expect_source:
        return
    print("BLAS and numba pinned to one thread; RED, active set; "
          f"{arguments.cycles} cycles per scenario; µs")
    for name, rows in figures.items():
        print(f"\n{name}")
        if baseline is None:
            print(f"{'':34}{'median':>9}{'p90':>9}")
            for key, value in rows.items():
                print(f"{key:34}{value['median']:9.1f}{value['p90']:9.1f}")
            continue
        print(f"{'':34}{'before':>9}{'p90':>8}{'after':>9}{'p90':>8}{'after/before':>14}")
        for key, value in rows.items():
            before = baseline[name].get(key)
            if before is None:
                print(f"{key:34}{'':17}{value['median']:9.1f}{value['p90']:8.1f}")
                continue
            ratio = value["median"] / before["median"]
            print(f"{key:34}{before['median']:9.1f}{before['p90']:8.1f}"
                  f"{value['median']:9.1f}{value['p90']:8.1f}{ratio:14.2f}")


if __name__ == "__main__":
    main()
