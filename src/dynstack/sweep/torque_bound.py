"""The capture-point bound with the actuators' efforts: how far the ZMP can go before a
joint needs more torque than it has.

The bound of :mod:`dynstack.sweep.capture` lets the ZMP p reach the support polygon's
edge. The joints must then carry the contact forces that put it there. Hold the robot
rigid at its posture q (every joint still, the centroidal angular momentum constant, as
the pendulum assumes) while its COM decelerates as the pendulum does with the ZMP at p:
every body has the horizontal acceleration a = g (c − p) / z. The joint torques are

    τ = rnea(q, 0, q̈_a)[joints] − Σ_i J_i[:, joints]ᵀ f_i,

q̈_a the free flyer's acceleration a (all joint accelerations 0), f_i the point forces of
the active contacts, which must give the free flyer's six rows of rnea (Newton–Euler:
the total force m (a − g) through the COM, so that the ZMP is p) and stay in their
friction pyramids (n·f ≥ 0, |t·f| ≤ μ n·f). :func:`effort_ratio` finds, by a linear
program (scipy's ``linprog``), the forces that need the least ``max_j |τ_j| / effort_j``;
:func:`torque_limited_reach` bisects the distance s of p = c + s u along the push
direction u where that ratio reaches 1: the ZMP's reach the efforts allow, and
m ω s the bound with them. Run ``python -m dynstack.sweep.torque_bound`` for the
waist scenario's table (docs/robustness.md).
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pinocchio as pin
from scipy.optimize import linprog

from dynstack.sweep.capture import edge_distance, support_polygon


def _contact_rows(robot, contacts):
    """(3n, nv) stacked point Jacobians, (n, 3) points, (n,) μ, normals (n, 3), tangents
    (n, 2, 3) of the active ``contacts`` at the robot's current state."""
    jacobian = np.vstack([c.jacobian(robot) for c in contacts])
    points = np.vstack([c.point_positions(robot) for c in contacts])
    mu = np.concatenate([[c.mu] * len(c.points) for c in contacts])
    normals = np.vstack([[c.normal] * len(c.points) for c in contacts])
    tangents = np.concatenate([[c.tangents] * len(c.points) for c in contacts])
    return jacobian, points, mu, normals, tangents


def effort_ratio(robot, q, contacts, acceleration) -> dict:
    """The least max_j |τ_j| / effort_j over the contact forces that hold ``robot`` rigid
    at ``q`` while every body accelerates by the world ``acceleration`` (3,) (module
    docstring): ``{"ratio", "joint": the joint at that ratio, "forces": (n, 3) the point
    forces, "points": (n, 3) where they act}``; ratio inf, joint "" and forces None when
    no admissible force does it (the ZMP outside the polygon). ``contacts``: the active
    :class:`~dynstack.contacts.Contact` objects (point forces)."""
    if not robot.has_free_flyer:
        raise ValueError(f"{robot.name} has a fixed base: no ZMP to bound")
    robot.update(q, np.zeros(robot.nv))
    qdd = np.zeros(robot.nv)
    rotation = pin.Quaternion(np.asarray(q[3:7])).toRotationMatrix()
    qdd[:3] = rotation.T @ np.asarray(acceleration, dtype=float)
    needed = pin.rnea(robot.model, robot.model.createData(), q, np.zeros(robot.nv), qdd)
    jacobian, points, mu, normals, tangents = _contact_rows(robot, contacts)
    n = len(mu)
    effort = np.asarray(robot.effort_limit, dtype=float)
    limited = np.isfinite(effort) & (effort > 0)
    joints_t = jacobian[:, 6:].T[limited]  # (na', 3n)
    tau0, scale = needed[6:][limited], effort[limited]
    # variables (f (3n), t): minimise t
    cost = np.zeros(3 * n + 1)
    cost[-1] = 1.0
    # |tau0 - J^T f| <= t effort
    upper = np.block([[-joints_t, -scale[:, None]], [joints_t, -scale[:, None]]])
    bound = np.concatenate([-tau0, tau0])
    pyramid = []
    for i in range(n):
        for tangent in tangents[i]:
            for sign in (1.0, -1.0):  # sign t·f - mu n·f <= 0
                row = np.zeros(3 * n + 1)
                row[3 * i:3 * i + 3] = sign * tangent - mu[i] * normals[i]
                pyramid.append(row)
        row = np.zeros(3 * n + 1)
        row[3 * i:3 * i + 3] = -normals[i]
        pyramid.append(row)
    upper = np.vstack([upper, pyramid])
    bound = np.concatenate([bound, np.zeros(len(pyramid))])
    equal = np.hstack([jacobian[:, :6].T, np.zeros((6, 1))])
    result = linprog(cost, A_ub=upper, b_ub=bound, A_eq=equal, b_eq=needed[:6],
                     bounds=[(None, None)] * (3 * n) + [(0, None)], method="highs")
    if result.status != 0:
        return {"ratio": math.inf, "joint": "", "forces": None, "points": points}
    forces = result.x[:-1]
    torque = np.abs(tau0 - joints_t @ forces) / scale
    names = np.asarray(robot.actuated_joint_names)[limited]
    return {"ratio": float(result.x[-1]), "joint": str(names[np.argmax(torque)]),
            "forces": forces.reshape(n, 3), "points": points}


def torque_limited_reach(robot, q, contacts, direction_deg: float, steps: int = 30) -> dict:
    """How far the ZMP can go from the COM towards ``direction_deg`` with the efforts:
    ``{"reach": s m, "distance": d(u) m (the polygon's edge), "ratio_at_edge": the
    effort ratio with the ZMP on the edge, "joint_at_edge": the joint at that ratio,
    "omega": 1/s}``, s found by bisection on
    [0, d(u)] (``steps`` halvings) of :func:`effort_ratio` ≤ 1."""
    robot.update(q, np.zeros(robot.nv))
    points = np.vstack([c.point_positions(robot) for c in contacts])
    com = robot.com.copy()
    height = com[2] - points[:, 2].mean()
    gravity = float(np.linalg.norm(robot.gravity))
    u = np.array([math.cos(math.radians(direction_deg)), math.sin(math.radians(direction_deg))])
    distance = edge_distance(support_polygon(points), com[:2], u)

    def solve(s: float) -> dict:
        acceleration = np.zeros(3)
        acceleration[:2] = gravity * (-s * u) / height  # g (c − p) / z, p = c + s u
        return effort_ratio(robot, q, contacts, acceleration)

    def ratio(s: float) -> float:
        return solve(s)["ratio"]

    edge = solve(distance * (1 - 1e-9))
    at_edge = edge["ratio"]
    if at_edge <= 1.0:
        reach = distance
    else:
        low, high = 0.0, distance
        for _ in range(steps):
            middle = 0.5 * (low + high)
            low, high = (middle, high) if ratio(middle) <= 1.0 else (low, middle)
        reach = low
    return {"reach": reach, "distance": distance, "ratio_at_edge": at_edge,
            "joint_at_edge": edge["joint"], "omega": math.sqrt(gravity / height)}


def main(argv=None) -> int:
    """Print the table of the waist scenario at rest (its t = 0 posture)."""
    from dynstack.sweep import Variation
    from dynstack.sweep.run_one import build_run
    parser = argparse.ArgumentParser(prog="python -m dynstack.sweep.torque_bound")
    parser.add_argument("--scenario", default="waist")
    parser.add_argument("--support", default="sole", choices=("scenario", "ankle", "sole"))
    parser.add_argument("--effort-scale", type=float, default=1.0)
    args = parser.parse_args(argv)
    scenario, _, _, mass = build_run(Variation(scenario=args.scenario, support=args.support,
                                               effort_scale=args.effort_scale))
    contacts = list(scenario.controller.contacts.values())
    print("direction  edge d mm  reach mm  effort ratio at the edge (joint)        bound N·s  "
          "with efforts N·s")
    for direction in range(0, 360, 45):
        out = torque_limited_reach(scenario.robot, scenario.q0, contacts, direction)
        print(f"{direction:8d}°  {out['distance'] * 1e3:9.1f}  {out['reach'] * 1e3:8.1f}  "
              f"{out['ratio_at_edge']:5.2f} ({out['joint_at_edge']:>18})  "
              f"{'':11}{mass * out['omega'] * out['distance']:9.2f}  "
              f"{mass * out['omega'] * out['reach']:16.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
