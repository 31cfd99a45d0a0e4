"""Every scenario on every catalogue humanoid: the robot × scenario table of docs/scenarios.md.

    python -m dynstack.scenarios.robot_matrix [--robots talos,g1,...] [--scenarios ...]
        [--formulation red] [--dt 0.001] [--jobs 1] [--json FILE] [--docs]

Each (robot, scenario) runs whole in the rigid simulation (``Scenario.run``), one process
per run. A cell gives the phase goals met, the cycles with NaN in the state or the
command, the failed cycles (a solver status other than OPTIMAL), the largest |τ|/τmax,
the solver's iterations per cycle (mean / max) and the rows of the levels (median
cycle); the goals missed are listed under the table with their phase. ``--docs``
rewrites the block between MARKERS of docs/scenarios.md.
"""

from __future__ import annotations

import argparse
import json
import sys
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROBOTS = ("talos", "g1", "romeo", "icub", "simple_humanoid")
SCENARIOS = ("waist", "lotus", "arm_step")
MARKERS = ("<!-- robot_matrix: begin -->", "<!-- robot_matrix: end -->")
DOCS = Path(__file__).resolve().parents[3] / "docs" / "scenarios.md"


def level_rows(t, q, v, command) -> dict:
    """Log columns: the number of rows of each task level and in all, hard levels included
    (a ``Scenario.column_hooks`` entry)."""
    sizes = {f"rows/{report.name}": len(report.violation) for report in command.levels}
    total = sum(sizes.values()) + sum(len(r.violation) for r in command.hard_levels)
    return {**sizes, "rows/all": total, "levels/count": len(command.levels)}


def _progress(label: str):
    """A ``Scenario.run`` progress callback printing ``label`` and each tenth on stderr."""
    tenths = [0]

    def report(fraction: float) -> None:
        report.fraction = fraction
        if fraction >= (tenths[0] + 1) / 10:
            tenths[0] = int(fraction * 10)
            print(f"{label}: {tenths[0] * 10} %", file=sys.stderr, flush=True)

    report.fraction = 0.0
    return report


def run_one(robot: str, scenario: str, formulation: str = "red", dt: float = 1e-3) -> dict:
    """The figures of one whole run (or the error that stopped it)."""
    from dynstack.scenarios import make
    from dynstack.summary import summarize

    result = {"robot": robot, "scenario": scenario, "formulation": formulation, "dt": dt}
    progress = _progress(f"{robot}/{scenario}")
    try:
        run = make(scenario, robot=robot, formulation=formulation, dt=dt)
        run.column_hooks.append(level_rows)
        log = run.run(progress=progress)
    except Exception as error:  # noqa: BLE001 (a run that stops is a result of the table)
        if "run" in locals():
            t = progress.fraction * run.duration
            result["stopped_at"] = f"t ≈ {t:.1f} s ({run.phase_at(t)})"
        result["error"] = f"{type(error).__name__}: {error}"
        result["traceback"] = traceback.format_exc(limit=3)
        return result
    summary = summarize(log)
    iterations = np.asarray(log["iterations"], dtype=float)
    state = np.concatenate([np.asarray(log[k], dtype=float).reshape(len(log), -1)
                            for k in ("q", "v", "qdd", "tau")], axis=1)
    result.update(
        cycles=len(log),
        goals_passed=summary["goals_passed"],
        goals_total=summary["goals_passed"] + summary["goals_failed"],
        goals_not_reached=summary["goals_not_reached"],
        failed_goals=[g for g in summary["goals"] if g["passed"] is False],
        nan_cycles=int((~np.isfinite(state)).any(axis=1).sum()),
        failed_cycles=int(sum(n for s, n in summary["statuses"].items() if s != "OPTIMAL")),
        effort_ratio_max=summary["effort_ratio_max"],
        zmp_outside_mm=summary["zmp_outside_mm"],
        iterations_mean=float(iterations.mean()),
        iterations_max=int(iterations.max()),
        solver_us_median=summary["solver_us_median"],
        formulation_us_median=summary["formulation_us_median"],
        rows_median=float(np.median(log["rows/all"])),
        levels_median=float(np.median(log["levels/count"])),
        nv=run.robot.nv,
    )
    return result


def cell(result: dict) -> str:
    """One cell of the table."""
    if "error" in result:
        return f"stopped at {result.get('stopped_at', '?')}"
    text = (f"{result['goals_passed']}/{result['goals_total']} goals, "
            f"{result['nan_cycles']} NaN, {result['failed_cycles']} failed, "
            f"{result['effort_ratio_max']:.2f} τmax, "
            f"{result['iterations_mean']:.1f}/{result['iterations_max']} it., "
            f"{result['rows_median']:.0f} rows")
    return text


def markdown(results: list[dict]) -> str:
    """The robot × scenario table and the list of the goals missed."""
    robots = list(dict.fromkeys(r["robot"] for r in results))
    scenarios = list(dict.fromkeys(r["scenario"] for r in results))
    by_key = {(r["robot"], r["scenario"]): r for r in results}
    lines = ["| robot (nv) | " + " | ".join(scenarios) + " |",
             "| --- | " + " | ".join("---" for _ in scenarios) + " |"]
    for robot in robots:
        nv = next((r["nv"] for r in results if r["robot"] == robot and "nv" in r), "?")
        cells = [cell(by_key[(robot, s)]) if (robot, s) in by_key else "–" for s in scenarios]
        lines.append(f"| {robot} ({nv}) | " + " | ".join(cells) + " |")
    missed = [(r, g) for r in results for g in r.get("failed_goals", [])]
    if missed:
        lines += ["", "Goals missed (phase: task, error at the phase end > goal):", ""]
        lines += [f"- {r['robot']} / {r['scenario']}, {g['phase']}: {g['task']} "
                  f"{g['error']:.3g} > {g['goal']:.3g}" for r, g in missed]
    stopped = [r for r in results if "error" in r]
    if stopped:
        lines += ["", "Runs that stopped:", ""]
        lines += [f"- {r['robot']} / {r['scenario']} at {r.get('stopped_at', '?')}: {r['error']}"
                  for r in stopped]
    return "\n".join(lines)


def sizes_markdown(robots) -> str:
    """The sizes the scenarios measure on each robot (:class:`Body`), one row each."""
    from dynstack.robot import load_robot
    from dynstack.scenarios.body import Body

    lines = [("| robot | mass kg | height m | leg m | arm m | sole m | shoulder z m | knee z m | "
              "arm, leg, trunk, neck joints |"),
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name in robots:
        robot = load_robot(name)
        body = Body(robot)
        sole = body.soles["left"]
        joints = (len(body.arms["left"].joints), len(body.legs["left"].joints),
                  len(body.trunk), len(body.neck))
        lines.append(f"| {name} | {robot.mass:.1f} | {body.height:.2f} | {body.leg_length:.3f} | "
                     f"{body.arm_length:.3f} | {sole.length:.3f} × {sole.width:.3f} | "
                     f"{body.shoulder('left')[2]:.3f} | {body.knee('left')[2]:.3f} | "
                     f"{', '.join(map(str, joints))} |")
    return "\n".join(lines)


def write_docs(text: str, path: Path = DOCS) -> None:
    """Replace the block between MARKERS of ``path`` with ``text``."""
    content = path.read_text()
    begin, end = (content.index(marker) for marker in MARKERS)
    path.write_text(content[:begin + len(MARKERS[0])] + "\n" + text + "\n" + content[end:])


def _names(text: str, known) -> list[str]:
    names = [name.strip() for name in text.split(",") if name.strip()]
    unknown = [name for name in names if name not in known]
    if unknown or not names:
        raise argparse.ArgumentTypeError(f"unknown {unknown or text!r}; expected among {list(known)}")
    return names


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dynstack.scenarios.robot_matrix",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=lambda t: _names(t, ROBOTS), default=list(ROBOTS))
    parser.add_argument("--scenarios", type=lambda t: _names(t, SCENARIOS),
                        default=list(SCENARIOS))
    parser.add_argument("--formulation", choices=("red", "hqp", "pinv"), default="red")
    parser.add_argument("--dt", type=float, default=1e-3)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--json", help="write every figure to this file")
    parser.add_argument("--docs", action="store_true", help="rewrite docs/scenarios.md's table")
    args = parser.parse_args(argv)
    if not (args.dt > 0 and args.jobs >= 1):
        parser.error("--dt must be positive and --jobs at least 1")
    sizes = sizes_markdown(args.robots)
    print(sizes)
    pairs = [(robot, scenario) for robot in args.robots for scenario in args.scenarios]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_one, robot, scenario, args.formulation, args.dt)
                   for robot, scenario in pairs]
        results = []
        for future in futures:
            results.append(future.result())
            print(json.dumps({k: v for k, v in results[-1].items() if k != "traceback"}),
                  file=sys.stderr, flush=True)
    text = sizes + "\n\n" + markdown(results)
    print(markdown(results))
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=1))
    if args.docs:
        write_docs(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
