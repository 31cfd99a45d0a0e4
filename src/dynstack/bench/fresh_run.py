"""One scenario run in a process of its own: its cycle statistics printed as JSON.

    python -m dynstack.bench.fresh_run SCENARIO FORMULATION SOLVER CYCLES

The paired RED / TSID runs behind the goals (:func:`dynstack.bench.run.paired_section`)
run RED through this, so that both sides are measured in a fresh process: TSID's runner
is a process of its own, and a run late in the bench's process, after the dozens of runs
before it, was 17-28 % slower (waist RED, 3683 cycles, two runs each: 216 and 223 µs
fresh against 254 and 286 µs after the paper section's runs).
"""

from __future__ import annotations

import json
import sys

from dynstack.bench.common import json_from_child


def run_in_fresh_process(scenario: str, formulation: str, solver: str, cycles: int,
                         timeout: float = 1800.0) -> dict:
    """{"cycles", "cycle_us"} (cycle_us: the bench's stats) of
    :func:`dynstack.bench.paper.run_case` in a new Python process, BLAS on one thread."""
    return json_from_child([sys.executable, "-m", "dynstack.bench.fresh_run", scenario,
                            formulation, solver, str(cycles)], "fresh run", timeout)


def main(argv: list[str] | None = None) -> None:
    scenario, formulation, solver, cycles = argv if argv is not None else sys.argv[1:]
    from dynstack.bench.common import pin_blas

    pin_blas()
    from dynstack.bench.paper import run_case

    row, _ = run_case(scenario, formulation, solver, int(cycles))
    json.dump({"cycles": row["cycles"], "cycle_us": row["cycle_us"]}, sys.stdout, default=float)


if __name__ == "__main__":
    main()
