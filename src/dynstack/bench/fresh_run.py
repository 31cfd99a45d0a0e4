"""One scenario run in a process of its own: its cycle statistics printed as JSON.

    python -m dynstack.bench.fresh_run SCENARIO FORMULATION SOLVER CYCLES [replay]
        [without=LEVEL,...]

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
                         replay: bool = False, timeout: float = 1800.0,
                         without_levels: tuple[str, ...] = (),
                         pythonpath: str | None = None) -> dict:
    """{"cycles", "cycle_us"} (cycle_us: the bench's stats) of
    :func:`dynstack.bench.paper.run_case` (the scenario's levels ``without_levels``
    removed) in a new Python process, BLAS on one thread, on the dynstack of
    ``pythonpath`` (None: this one); with ``replay``, also "replayed_cycle_us": the same
    process then steps a fresh controller through the run's states back to back
    (:func:`dynstack.bench.paper.replayed_times`, the controller alone)."""
    options = (["replay"] if replay else []) + (
        [f"without={','.join(without_levels)}"] if without_levels else [])
    return json_from_child([sys.executable, "-m", "dynstack.bench.fresh_run", scenario,
                            formulation, solver, str(cycles)] + options,
                           "fresh run", timeout, pythonpath=pythonpath)


def main(argv: list[str] | None = None) -> None:
    scenario, formulation, solver, cycles, *options = argv if argv is not None else sys.argv[1:]
    replay, without = False, ()
    for option in options:
        if option == "replay":
            replay = True
        elif option.startswith("without="):
            without = tuple(name for name in option[len("without="):].split(",") if name)
        else:
            raise SystemExit(f"unknown argument {option!r} (expected: replay, without=LEVEL,...)")
    from dynstack.bench.common import pin_blas

    pin_blas()
    from dynstack.bench.paper import replayed_times, run_case

    row, log = run_case(scenario, formulation, solver, int(cycles), without_levels=without)
    out = {"cycles": row["cycles"], "cycle_us": row["cycle_us"]}
    if replay:
        out["replayed_cycle_us"] = replayed_times(log, without_levels=without)["cycle_us"]
    json.dump(out, sys.stdout, default=float)


if __name__ == "__main__":
    main()
