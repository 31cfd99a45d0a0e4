"""The walk's targets, read from a run's log (rigid or MuJoCo).

``walk_targets(log) -> dict`` with:

* ``fell``: the base went below ``FALL_HEIGHT_FRACTION`` of its initial height;
* ``base_error``: horizontal distance (m) of the final base position to the plan's
  (``meta["walk"]["base_final"]``);
* ``max_slip``: the largest horizontal slip (m) of a sole during one stance (the MuJoCo
  log's ``foot_slip/<contact>``, reset at each touchdown; 0 in the rigid simulation, which
  holds the contacts);
* ``zmp_inside``: the fraction of the cycles with a defined ZMP (MuJoCo's measured one,
  else the controller's) inside the support polygon of the active contacts, within
  ``ZMP_TOLERANCE``;
* ``effort_exceeded_cycles``: cycles with some |τ_j| above its effort limit;
* ``optimal``: every cycle's solver status is OPTIMAL;

and ``met`` (all of them met, with ``BASE_TOLERANCE`` and ``SLIP_TOLERANCE``, ``ZMP_INSIDE``).
"""

from __future__ import annotations

import numpy as np

from dynstack.summary import convex_hull_2d, effort_excess, signed_distance, support_points

FALL_HEIGHT_FRACTION = 0.8
BASE_TOLERANCE = 0.05  # m
SLIP_TOLERANCE = 5e-3  # m per stance
ZMP_INSIDE = 0.98  # fraction of the cycles
#: m outside the polygon still counted inside: a sole that landed holds its contact at the
#: landing clearance (1 mm) above the ground in the rigid simulation, which moves the ZMP on
#: z = 0 by up to μ × 1 mm from the centre of pressure of its points
ZMP_TOLERANCE = 1e-3


def zmp_inside_fraction(log, zmp) -> tuple[float, int]:
    """(fraction of the cycles with a finite ``zmp`` (N, ≥ 2) inside the support polygon of
    the log's active contacts, number of such cycles)."""
    inside = defined = 0
    key, hull = None, None
    for i in range(len(log)):
        points, on_ground = support_points(log, i)
        if not on_ground or not np.isfinite(zmp[i, :2]).all():
            continue
        cache = np.round(points[:, :2], 9).tobytes()
        if cache != key:
            key, hull = cache, convex_hull_2d(points[:, :2])
        defined += 1
        inside += signed_distance(zmp[i, :2], hull) <= ZMP_TOLERANCE
    return (inside / defined if defined else float("nan")), defined


def walk_targets(log) -> dict:
    """The targets of a walk's log (module docstring)."""
    if "walk" not in log.meta:
        raise ValueError("the log is not a walk's (no meta['walk'])")
    q = np.asarray(log["q"], dtype=float)
    base_height = q[:, 2]
    fell = bool(base_height.min() < FALL_HEIGHT_FRACTION * base_height[0])
    base_error = float(np.linalg.norm(q[-1, :2] - np.asarray(log.meta["walk"]["base_final"])))
    slips = [np.nanmax(log[f"foot_slip/{n}"]) for n in log.names("foot_slip")
             if np.isfinite(log[f"foot_slip/{n}"]).any()]
    max_slip = float(max(slips)) if slips else 0.0
    zmp = log["zmp_measured"] if "zmp_measured" in log else log["zmp"]
    inside, defined = zmp_inside_fraction(log, np.asarray(zmp, dtype=float))
    _, exceeded = effort_excess(log)
    statuses = np.asarray(log["status"]).astype(str)
    optimal = int(np.count_nonzero(statuses == "OPTIMAL"))
    out = {
        "cycles": len(log), "fell": fell, "base_error": base_error, "max_slip": max_slip,
        "zmp_inside": inside, "zmp_cycles": defined, "effort_exceeded_cycles": exceeded,
        "optimal_cycles": optimal, "optimal": optimal == len(log),
        "duration": float(log["t"][-1] + log.meta.get("dt", 0.0)) if len(log) else 0.0,
    }
    out["met"] = bool(not fell and base_error <= BASE_TOLERANCE and max_slip <= SLIP_TOLERANCE
                      and inside >= ZMP_INSIDE and exceeded == 0 and out["optimal"])
    return out


def format_walk_targets(targets: dict, label: str = "walk") -> str:
    """One line: the targets and whether they are met."""
    t = targets
    return (f"{label}: {'MET' if t['met'] else 'MISSED'}  fell {t['fell']}  "
            f"final base {1e3 * t['base_error']:.1f} mm from the plan (<= "
            f"{1e3 * BASE_TOLERANCE:.0f})  slip {1e3 * t['max_slip']:.2f} mm/stance (<= "
            f"{1e3 * SLIP_TOLERANCE:.0f})  ZMP inside {100 * t['zmp_inside']:.2f} % of "
            f"{t['zmp_cycles']} cycles (>= {100 * ZMP_INSIDE:.0f})  |τ| > effort on "
            f"{t['effort_exceeded_cycles']} cycles  OPTIMAL {t['optimal_cycles']}/{t['cycles']}")
