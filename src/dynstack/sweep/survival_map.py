"""The survival map of a sweep: push impulse × direction, one polar panel per formulation.

Each run is a marker at (direction, impulse): a filled green disc survived, a red cross
did not, a grey square ended on an error; the black line is the capture-point bound of
each direction (:mod:`dynstack.sweep.capture`, the median over the runs of that
direction). A sweep over several supports, stacks, effort scales or pressure margins
gets one row of panels per (support, stack, effort scale, f_min).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_survival_map(rows, path) -> Path:
    """Write the survival map of ``rows`` (dicts, or a pyarrow Table of a sweep) to
    ``path`` (PNG); ValueError when there is no row."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if hasattr(rows, "to_pylist"):
        rows = rows.to_pylist()
    rows = list(rows)
    if not rows:
        raise ValueError("no sweep row to plot")
    formulations = sorted({r["formulation"] for r in rows})
    groups = sorted({_group(r) for r in rows})
    figure, axes = plt.subplots(len(groups), len(formulations), squeeze=False,
                                subplot_kw={"projection": "polar"},
                                figsize=(4.2 * len(formulations), 4.2 * len(groups)))
    for i, group in enumerate(groups):
        for j, formulation in enumerate(formulations):
            cell = [r for r in rows if _group(r) == group and r["formulation"] == formulation]
            extra = ("" if group[3] == 1.0 else f", efforts × {group[3]:g}") + (
                "" if group[4] == 0.0 else f", f_min {group[4]:g} N")
            _panel(axes[i][j], cell, f"{group[0]} {formulation} ({group[1]}, {group[2]}"
                   f"{extra}): impulse, N·s")
    figure.tight_layout()
    path = Path(path)
    figure.savefig(path, dpi=90)
    plt.close(figure)
    return path


def _group(row) -> tuple:
    """(scenario, support, stack, effort scale, f_min) of a row (1 and 0 in the rows of
    sweeps made before those axes)."""
    return (row["scenario"], row["support"], row["stack"], row.get("effort_scale", 1.0),
            row.get("f_min", 0.0))


def _panel(ax, rows, title: str) -> None:
    ax.set_title(title, fontsize=9)
    ax.set_theta_zero_location("E")
    if not rows:
        return
    angle = np.radians([r["push_direction"] for r in rows])
    impulse = np.array([r["push_force"] * r["push_duration"] for r in rows])
    error = np.array([r["error"] is not None for r in rows])
    survived = np.array([bool(r["survived"]) for r in rows]) & ~error
    failed = ~survived & ~error
    ax.scatter(angle[survived], impulse[survived], c="tab:green", s=22, label="survived")
    ax.scatter(angle[failed], impulse[failed], c="tab:red", marker="x", s=22, label="fell")
    if error.any():
        ax.scatter(angle[error], impulse[error], c="grey", marker="s", s=18, label="error")
    directions = sorted({r["push_direction"] % 360 for r in rows})
    bound = [np.nanmedian([r["capture_bound"] for r in rows
                           if r["push_direction"] % 360 == d] or [np.nan]) for d in directions]
    if np.isfinite(bound).any():
        closed = directions + directions[:1]
        ax.plot(np.radians(closed), bound + bound[:1], "k-", lw=1, label="capture bound")
    ax.set_rlabel_position(112)
    ax.tick_params(labelsize=7)
    ax.legend(loc="lower left", fontsize=6, bbox_to_anchor=(-0.15, -0.15))
