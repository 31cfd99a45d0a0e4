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


def model_agreement(robot, states: int = 5, seed: int = 0) -> dict:
    """MuJoCo's model of ``robot`` against Pinocchio's at ``states`` random states (base
    5 m up, random velocities, random torques within half the efforts): the largest
    |A − A_pin| / max |A_pin|, ‖b − b_pin‖ / ‖b_pin‖, ‖q̈ − aba‖ / ‖aba‖ and the largest
    distance between a site and its Pinocchio frame, m; the masses and sizes."""
    import mujoco
    import pinocchio as pin

    from dynstack.sim.mujoco import build_mujoco_model

    mj = build_mujoco_model(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(seed)
    pin.seed(seed)
    frames = set(robot.frames.values()) | {s.frame for s in robot.surfaces.values()}
    out = {"nv": mj.model.nv, "nu": mj.model.nu, "mass_mujoco": float(mj.model.body_mass.sum()),
           "mass_pinocchio": robot.mass, "A": 0.0, "b": 0.0, "qdd": 0.0, "sites": 0.0}
    effort = np.where(np.isfinite(robot.effort_limit), robot.effort_limit, 10.0)
    for _ in range(states):
        q = pin.randomConfiguration(model, np.clip(model.lowerPositionLimit, -3, 3),
                                    np.clip(model.upperPositionLimit, -3, 3))
        q[:2], q[2] = rng.normal(size=2), 5.0
        v = rng.normal(size=robot.nv)
        A, b = mj.dynamics(q, v)
        robot.update(q, v)
        out["A"] = max(out["A"], float(np.abs(A - robot.A).max() / np.abs(robot.A).max()))
        out["b"] = max(out["b"], float(np.linalg.norm(b - robot.b) / np.linalg.norm(robot.b)))
        tau = rng.uniform(-0.5, 0.5, size=robot.na) * effort
        mj.apply_torque(tau)
        mujoco.mj_forward(mj.model, mj.data)
        T = mj.state_map.velocity_map(q)
        qdd = np.linalg.solve(T, mj.data.qacc - mj.state_map.velocity_map_drift(q, v))
        generalized = np.concatenate([np.zeros(robot.nv - robot.na), tau])
        reference = pin.aba(model, data, q, v, generalized)
        out["qdd"] = max(out["qdd"], float(np.linalg.norm(qdd - reference)
                                           / np.linalg.norm(reference)))
        pin.framesForwardKinematics(model, data, q)
        for name in frames:
            site = mj.data.site_xpos[mj.model.site(name).id]
            out["sites"] = max(out["sites"], float(np.linalg.norm(
                site - data.oMf[model.getFrameId(name)].translation)))
    return out


def main(argv=None) -> int:
    """``python -m dynstack.mujoco_figures [SCENARIO ...] [--solver daqp] [--out docs/img]``
    (``--model ROBOT ...``: print :func:`model_agreement` instead):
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
    parser.add_argument("--model", nargs="+", metavar="ROBOT",
                        help="only print the model agreement table of these robots")
    args = parser.parse_args(argv)
    if args.model:
        from dynstack.robot import load_robot

        for name in args.model:
            print(name, json.dumps(model_agreement(load_robot(name))))
        return 0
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
