"""The walk's figures, from a walk's log (``meta["walk"]``), as PNG:

* :func:`plot_walk_top` — top view: the footprints, the COM, the ZMP reference and the
  ZMP (MuJoCo's measured one too in a MuJoCo run);
* :func:`plot_walk_cops` — the centre of pressure of each sole (x and y over time), with
  the ZMP reference.

The contact forces are :func:`dynstack.plots.plot_forces`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynstack.plots import _phase_lines, _save, _title, plt

SIDE_COLOURS = {"left": "tab:blue", "right": "tab:orange"}


def _require_walk(log) -> dict:
    if "walk" not in log.meta:
        raise ValueError("the log is not a walk's (no meta['walk'])")
    return log.meta["walk"]


def plot_walk_top(log, path) -> Path:
    """Top view (x, y, equal axes) of the footprints, COM, ZMP reference and ZMP."""
    walk = _require_walk(log)
    fig, ax = plt.subplots(figsize=(9, 6))
    for i, footprint in enumerate(walk["footprints"]):
        polygon = np.asarray(footprint["polygon"], dtype=float)
        closed = np.vstack([polygon, polygon[:1]])
        colour = SIDE_COLOURS.get(footprint["side"], "0.4")
        ax.fill(closed[:, 0], closed[:, 1], color=colour, alpha=0.15, lw=0)
        ax.plot(closed[:, 0], closed[:, 1], color=colour, lw=0.8,
                label=f"{footprint['side']} footprints" if i < 2 else None)
    if "zmp_ref" in log:
        ax.plot(log["zmp_ref"][:, 0], log["zmp_ref"][:, 1], color="k", ls="--", lw=1.0,
                label="ZMP reference")
    ax.plot(log["zmp"][:, 0], log["zmp"][:, 1], color="tab:red", lw=0.8, alpha=0.8,
            label="ZMP (controller)")
    if "zmp_measured" in log:
        ax.plot(log["zmp_measured"][:, 0], log["zmp_measured"][:, 1], color="tab:purple",
                lw=0.6, alpha=0.7, label="ZMP (MuJoCo)")
    ax.plot(log["com"][:, 0], log["com"][:, 1], color="tab:green", lw=1.6, label="COM")
    base = np.asarray(walk["base_final"], dtype=float)
    ax.plot(*base, marker="x", color="k", ms=8, ls="", label="planned final base")
    ax.plot(*log["q"][-1, :2], marker="+", color="tab:green", ms=10, ls="", label="final base")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(log, "top view"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _save(fig, path)


def plot_walk_cops(log, path) -> Path:
    """x (top) and y (bottom) of each sole's centre of pressure over time, and the ZMP
    reference; a CoP is NaN (no line) while its sole carries no load."""
    _require_walk(log)
    t = log["t"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for axis, ax in enumerate(axes):
        for name in log.names("cop"):
            side = next((s for s in SIDE_COLOURS if name.startswith(s)), None)
            ax.plot(t, log[f"cop/{name}"][:, axis], lw=1.0, color=SIDE_COLOURS.get(side),
                    label=f"CoP {name}")
        if "zmp_ref" in log:
            ax.plot(t, log["zmp_ref"][:, axis], color="k", ls="--", lw=0.8,
                    label="ZMP reference")
        _phase_lines(ax, log)
        ax.set_ylabel(f"{'xy'[axis]} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    axes[0].set_title(_title(log, "centre of pressure of each sole"))
    axes[1].set_xlabel("time (s)")
    fig.tight_layout()
    return _save(fig, path)
