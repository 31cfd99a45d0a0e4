"""One line per run: the numbers the paper's Sec. IV compares, read from a :class:`Log`.

``summarize(log) -> dict`` and ``format_table(summaries) -> str``. The ZMP criterion
(the ZMP stays in the support polygon, Fig. 2) is computed per cycle on the convex hull
of the active *ground* contact points (|z| <= ``GROUND_TOLERANCE``) projected on the
ground; when a contact off the ground is active (a hand on a table, Exp. C) the ZMP
criterion is not defined (Sec. IV-C) and the cycle is counted as N/A. The commanded
torques are compared with the robot's effort limits (``meta["effort_limit"]``, the URDF's):
every scenario bounds them by its first level (``torque_limits``), which RED and the
explicit HQP enforce; PINV drops every inequality level (``meta["dropped_levels"]``) and
the table says so, next to the effort it then exceeds.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

#: |z| (m) below which a contact point is on the ground plane z = 0.
GROUND_TOLERANCE = 5e-3
#: Columns that must never hold a NaN (force, CoP, support and ZMP columns are NaN by design
#: when a contact is inactive).
STATE_COLUMNS = ("q", "v", "qdd", "tau", "com", "formulation_time", "solver_time")
#: Relative slack on the effort limits (a torque bounded by a TorqueLimits level sits on them).
EFFORT_TOLERANCE = 1e-6


# -- 2D geometry ------------------------------------------------------------------------

def convex_hull_2d(points) -> np.ndarray:
    """Vertices (h, 2) of the convex hull of 2D ``points``, counter-clockwise (monotone chain).

    Degenerate sets give 1 (a point) or 2 (a segment) vertices.
    """
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) <= 2:
        return pts

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in pts[::-1]:
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def _segment_distance(p, a, b) -> float:
    ab = b - a
    denom = ab @ ab
    s = 0.0 if denom == 0 else np.clip((p - a) @ ab / denom, 0.0, 1.0)
    return float(np.linalg.norm(p - (a + s * ab)))


def signed_distance(point, hull) -> float:
    """Signed distance (m) of a 2D point to a convex polygon (CCW vertices, see
    :func:`convex_hull_2d`): > 0 outside (distance to the polygon), < 0 inside (minus the
    distance to the boundary). A degenerate polygon (point, segment) has no inside."""
    p = np.asarray(point, dtype=float)[:2]
    hull = np.asarray(hull, dtype=float)
    if len(hull) == 1:
        return float(np.linalg.norm(p - hull[0]))
    edges = [(hull[i], hull[(i + 1) % len(hull)]) for i in range(len(hull) if len(hull) > 2 else 1)]
    distance = min(_segment_distance(p, a, b) for a, b in edges)
    if len(hull) > 2:
        inside = all((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0
                     for a, b in edges)
        if inside:
            return -distance
    return distance


# -- per-cycle support and ZMP ----------------------------------------------------------

def support_points(log, i: int) -> tuple[np.ndarray, bool]:
    """(m, 3) world points of the contacts active at cycle ``i`` and whether they are all
    on the ground (``support/<contact>`` columns; NaN rows are inactive contacts)."""
    blocks = []
    for name in log.names("support"):
        points = np.asarray(log[f"support/{name}"][i], dtype=float).reshape(-1, 3)
        if np.isfinite(points).all():
            blocks.append(points)
    if not blocks:
        return np.zeros((0, 3)), False
    points = np.vstack(blocks)
    return points, bool(np.all(np.abs(points[:, 2]) <= GROUND_TOLERANCE))


def zmp_distances(log) -> np.ndarray:
    """(N,) signed distance (m) of the ZMP to the support polygon per cycle; NaN where the
    criterion is not defined (no contact, a contact off the ground, no ZMP)."""
    n = len(log)
    out = np.full(n, np.nan)
    if "zmp" not in log:
        return out
    zmp = log["zmp"]
    cache_key, hull = None, None
    for i in range(n):
        points, on_ground = support_points(log, i)
        if not on_ground or not np.isfinite(zmp[i, :2]).all():
            continue
        key = np.round(points[:, :2], 9).tobytes()
        if key != cache_key:
            cache_key, hull = key, convex_hull_2d(points[:, :2])
        out[i] = signed_distance(zmp[i, :2], hull)
    return out


# -- summary ----------------------------------------------------------------------------

def _normal_forces(log, name: str) -> np.ndarray:
    """(N, k) normal point forces of a contact (world normal from meta, default +z)."""
    normal = np.asarray(log.meta.get("normals", {}).get(name, (0.0, 0.0, 1.0)), dtype=float)
    return log[f"force/{name}"] @ (normal / np.linalg.norm(normal))


def _nanmax(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.max()) if values.size else float("nan")


def _nanmin(values) -> float:
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    return float(values.min()) if values.size else float("nan")


def _percentile(values, q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def effort_excess(log) -> tuple[float, int]:
    """(max over cycles and joints of |τ_j| / τ_max,j, number of cycles where some joint is
    above its limit by more than ``EFFORT_TOLERANCE``); (NaN, 0) without effort limits in
    the log's meta (None marks a joint without one)."""
    limits = log.meta.get("effort_limit")
    if limits is None or "tau" not in log or len(log) == 0:
        return float("nan"), 0
    limits = np.array([np.inf if value is None else value for value in limits], dtype=float)
    ratio = np.abs(np.asarray(log["tau"], dtype=float)) / limits
    worst = np.nanmax(ratio, axis=1, initial=0.0)
    return float(worst.max()), int(np.count_nonzero(worst > 1.0 + EFFORT_TOLERANCE))


def phase_goals(log) -> list[dict]:
    """For each phase of ``meta["phases"]`` and each of its goals: the error norm of the
    task at the last cycle of the phase, the threshold and ``passed`` (None when the run
    stopped before the end of the phase or the task logs no error)."""
    t = log["t"]
    if len(t) == 0:
        return []
    dt = float(log.meta.get("dt", t[1] - t[0] if len(t) > 1 else 0.0))
    results = []
    for phase in log.meta.get("phases", []):
        start, end = float(phase["start"]), float(phase["end"])
        inside = np.nonzero((t >= start - 1e-9) & (t < end - 1e-9))[0]
        complete = len(inside) > 0 and t[-1] + dt >= end - 1e-9
        for task, goal in phase.get("goals", {}).items():
            entry = {"phase": phase["name"], "task": task, "goal": float(goal),
                     "error": float("nan"), "passed": None}
            column = f"error/{task}"
            if complete and column in log:
                error = float(np.linalg.norm(log[column][inside[-1]]))
                entry["error"] = error
                entry["passed"] = bool(error <= goal)
            results.append(entry)
    return results


def summarize(log) -> dict:
    """The figures of one run (times in µs, distances in mm, forces in N)."""
    meta = log.meta
    formulation_us = np.asarray(log["formulation_time"], dtype=float) * 1e6
    solver_us = np.asarray(log["solver_time"], dtype=float) * 1e6
    distances = zmp_distances(log)
    defined = np.isfinite(distances)
    contacts = log.names("force")
    # per point normal forces (the unilaterality rows) and per contact resultant norms;
    # NaN (inactive contact) cells are skipped.
    min_normal = _nanmin([_nanmin(_normal_forces(log, c)) for c in contacts] or [np.nan])
    max_force = _nanmax([_nanmax(np.linalg.norm(log[f"force/{c}"].sum(axis=1), axis=1))
                         for c in contacts] or [np.nan])
    goals = phase_goals(log)
    statuses = Counter(str(s) for s in log["status"]) if "status" in log else Counter()
    nan_columns = [k for k in STATE_COLUMNS
                   if k in log and np.isnan(np.asarray(log[k], dtype=float)).any()]
    effort_ratio_max, effort_exceeded_cycles = effort_excess(log)
    summary = {
        "scenario": meta.get("scenario", ""),
        "formulation": meta.get("formulation", ""),
        "solver": meta.get("solver", ""),
        "robot": meta.get("robot", ""),
        "cycles": len(log),
        "formulation_us_median": _percentile(formulation_us, 50),
        "formulation_us_p90": _percentile(formulation_us, 90),
        "solver_us_median": _percentile(solver_us, 50),
        "solver_us_p90": _percentile(solver_us, 90),
        # max(0, ·): a ZMP inside the polygon is 0 mm outside.
        "zmp_outside_mm": max(0.0, _nanmax(distances) * 1e3) if defined.any() else float("nan"),
        "zmp_defined_cycles": int(defined.sum()),
        "zmp_na_cycles": int((~defined).sum()),
        "min_normal_force": min_normal,
        "max_contact_force": max_force,
        "goals": goals,
        "goals_passed": sum(1 for g in goals if g["passed"] is True),
        "goals_failed": sum(1 for g in goals if g["passed"] is False),
        "goals_not_reached": sum(1 for g in goals if g["passed"] is None),
        "effort_ratio_max": effort_ratio_max,
        "effort_exceeded_cycles": effort_exceeded_cycles,
        "dropped_levels": dict(meta.get("dropped_levels", {})),
        "nan": bool(nan_columns),
        "nan_columns": nan_columns,
        "statuses": dict(statuses),
    }
    if "torque_check" in log:
        summary["torque_check_max"] = _nanmax(log["torque_check"])
    return summary


def _number(value, digits: int = 1) -> str:
    if value is None or not np.isfinite(value):
        return "N/A"
    return f"{round(value, digits) + 0.0:.{digits}f}"  # + 0.0: no "-0.0"


def format_table(summaries) -> str:
    """A plain-text table, one row per run, then the goals that failed."""
    summaries = list(summaries)
    with_check = any("torque_check_max" in s for s in summaries)
    header = ["scenario", "formulation", "solver", "cycles", "form. med/p90 µs",
              "solver med/p90 µs", "ZMP out mm", "min fn N", "max |f| N", "|τ|/τmax",
              "goals", "NaN", "statuses"]
    if with_check:
        header.insert(-1, "torque chk")
    rows = []
    for s in summaries:
        goals = f"{s['goals_passed']}/{s['goals_passed'] + s['goals_failed']}"
        if s["goals_not_reached"]:
            goals += f" (+{s['goals_not_reached']} n/r)"
        zmp = _number(s["zmp_outside_mm"], 2)
        if s["zmp_na_cycles"] and s["zmp_defined_cycles"]:
            zmp += f" ({s['zmp_na_cycles']} N/A)"
        row = [s["scenario"], s["formulation"], s["solver"], str(s["cycles"]),
               f"{_number(s['formulation_us_median'], 0)}/{_number(s['formulation_us_p90'], 0)}",
               f"{_number(s['solver_us_median'], 0)}/{_number(s['solver_us_p90'], 0)}",
               zmp, _number(s["min_normal_force"]), _number(s["max_contact_force"]),
               _number(s.get("effort_ratio_max", float("nan")), 2), goals,
               "yes" if s["nan"] else "no",
               ", ".join(f"{k}×{v}" for k, v in sorted(s["statuses"].items()))]
        if with_check:
            value = s.get("torque_check_max")
            row.insert(-1, "-" if value is None else f"{value:.1e}")
        rows.append(row)
    widths = [max([len(h)] + [len(r[j]) for r in rows]) for j, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths)),
             "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.ljust(w) for c, w in zip(r, widths)) for r in rows]
    for s in summaries:
        if s.get("dropped_levels"):
            dropped = ", ".join(f"{name} ({rows} rows)"
                                for name, rows in sorted(s["dropped_levels"].items()))
            lines.append(f"  levels dropped: {s['scenario']}/{s['formulation']} takes "
                         f"equalities only and dropped {dropped}")
        if s.get("effort_exceeded_cycles"):
            lines.append(f"  effort exceeded: {s['scenario']}/{s['formulation']} on "
                         f"{s['effort_exceeded_cycles']}/{s['cycles']} cycles, up to "
                         f"{s['effort_ratio_max']:.3g} × the effort limit")
    failures = [(s, g) for s in summaries for g in s["goals"] if g["passed"] is False]
    for s, g in failures:
        lines.append(f"  goal failed: {s['scenario']}/{s['formulation']} phase {g['phase']!r}: "
                     f"‖error/{g['task']}‖ = {g['error']:.3g} > {g['goal']:.3g}")
    return "\n".join(line.rstrip() for line in lines)
