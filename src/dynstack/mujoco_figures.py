"""The figures of docs/mujoco.md: each scenario in MuJoCo and in the rigid simulation.

Kept out of :mod:`dynstack.sim` (a simulator knows no scenario): this module knows both.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from dynstack import plots
from dynstack.scenarios import make
from dynstack.sim.mujoco import format_mujoco_summary, mujoco_summary, run_in_mujoco


def main(argv=None) -> int:
    """``python -m dynstack.mujoco_figures [SCENARIO ...] [--solver daqp] [--out docs/img]``:
    each scenario in MuJoCo and in the rigid simulation (RED), the figure
    ``OUT/mujoco_<key>.png`` and the figures of :func:`mujoco_summary` in
    ``OUT/mujoco_figures.json`` under ``<key>`` (what docs/mujoco.md shows): the
    scenario's name for talos, ``<scenario>_<robot>`` for another ``--robot``."""
    parser = argparse.ArgumentParser(prog="python -m dynstack.mujoco_figures")
    parser.add_argument("scenarios", nargs="*", default=["waist", "lotus", "arm_step"])
    parser.add_argument("--robot", default="talos", help="catalogue name, URDF or TOML")
    parser.add_argument("--solver", default="daqp")
    parser.add_argument("--formulation", default="red")
    parser.add_argument("--duration", type=float, default=None)
    parser.add_argument("--out", default="docs/img")
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figures_path = out / "mujoco_figures.json"
    figures = json.loads(figures_path.read_text()) if figures_path.exists() else {}
    for name in args.scenarios:
        options = dict(robot=args.robot, formulation=args.formulation, solver=args.solver,
                       duration=args.duration)
        key = name if args.robot == "talos" else f"{name}_{Path(args.robot).stem}"
        try:
            log = run_in_mujoco(make(name, **options))
            error = None
        except FloatingPointError as failure:  # MuJoCo diverged: report it
            log, error = None, str(failure)
        rigid = make(name, **options).run()
        if log is None:
            figures[key] = {"error": error}
            print(f"{key}: {error}")
            continue
        plots.plot_mujoco_check(log, out / f"mujoco_{key}.png", rigid=rigid)
        summary = mujoco_summary(log, rigid)
        statuses, counts = np.unique(log["status"], return_counts=True)
        summary["statuses"] = dict(zip(statuses.tolist(), counts.tolist()))
        figures[key] = summary
        print(format_mujoco_summary([log], [rigid]))
    figures_path.write_text(json.dumps(figures, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
