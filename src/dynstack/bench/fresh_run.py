"""One scenario run in a process of its own: its cycle statistics printed as JSON.

    python -m dynstack.bench.fresh_run SCENARIO FORMULATION SOLVER CYCLES [replay]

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
                         replay: bool = False, timeout: float = 1800.0) -> dict:
    """{"cycles", "cycle_us"} (cycle_us: the bench's stats) of
    :func:`dynstack.bench.paper.run_case` in a new Python process, BLAS on one thread;
    with ``replay``, also "replayed_cycle_us": the same process then steps a fresh
    controller through the run's states back to back
    (:func:`dynstack.bench.paper.replayed_times`, the controller alone)."""
    return json_from_child([sys.executable, "-m", "dynstack.bench.fresh_run", scenario,
                            formulation, solver, str(cycles)] + (["replay"] if replay else []),
                           "fresh run", timeout)


def main(argv: list[str] | None = None) -> None:
    scenario, formulation, solver, cycles, *replay = argv if argv is not None else sys.argv[1:]
    from dynstack.bench.common import pin_blas

    pin_blas()
    from dynstack.bench.paper import replayed_times, run_case

    row, log = run_case(scenario, formulation, solver, int(cycles))
    out = {"cycles": row["cycles"], "cycle_us": row["cycle_us"]}
    if replay == ["replay"]:
        out["replayed_cycle_us"] = replayed_times(log)["cycle_us"]
    elif replay:
        raise SystemExit(f"unknown argument {' '.join(replay)!r} (expected: replay)")
    json.dump(out, sys.stdout, default=float)


if __name__ == "__main__":
    main()
