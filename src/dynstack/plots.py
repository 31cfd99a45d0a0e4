"""The paper's figures from run logs, written as PNG (matplotlib, Agg backend, no display).

* :func:`plot_com_zmp` — Fig. 2: COM and ZMP (y and x) over time within the support bounds;
* :func:`plot_timings` — Figs. 3-5: formulation time (bold) and solver time (thin, dashed)
  per cycle, one colour per formulation;
* :func:`plot_forces` — normal force of each contact and their sum against m g;
* :func:`plot_task_errors` — ‖error‖ of each tracked task, log scale, phase boundaries;
* :func:`plot_torque_check` — ‖q̈(τ) − q̈_cmd‖ per cycle (``--check-torques``);
* :func:`plot_mujoco_check` — measured vs predicted ZMP, foot slip, base height
  (``--sim mujoco``).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from dynstack.summary import support_points  # noqa: E402

STANDARD_GRAVITY = 9.81  # m/s², for the m g line of plot_forces
#: One colour per formulation, the same in every figure.
FORMULATION_COLOURS = {"red": "tab:red", "hqp": "tab:blue", "pinv": "tab:green"}
DPI = 110


def _colour(formulation: str, index: int) -> str:
    return FORMULATION_COLOURS.get(formulation, f"C{index + 3}")


def _title(log, what: str) -> str:
    meta = log.meta
    return f"{meta.get('scenario', '')} — {meta.get('formulation', '')} — {what}".strip(" —")


def _phase_lines(ax, log) -> None:
    for phase in log.meta.get("phases", [])[1:]:
        start = float(phase["start"])
        if len(log) and start <= log["t"][-1]:
            ax.axvline(start, color="0.6", lw=0.8, ls=":")


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def support_bounds(log) -> np.ndarray:
    """(N, 2, 2) per cycle [[x_min, x_max], [y_min, y_max]] of the active ground contact
    points (NaN where a contact off the ground is active or none is)."""
    out = np.full((len(log), 2, 2), np.nan)
    for i in range(len(log)):
        points, on_ground = support_points(log, i)
        if on_ground:
            out[i, :, 0] = points[:, :2].min(axis=0)
            out[i, :, 1] = points[:, :2].max(axis=0)
    return out


def plot_com_zmp(log, path) -> Path:
    """Fig. 2: COM and ZMP, y (top) and x (bottom) over time, with the support bounds."""
    t = log["t"]
    bounds = support_bounds(log)
    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 5.5))
    for ax, axis, label in ((axes[0], 1, "y"), (axes[1], 0, "x")):
        ax.fill_between(t, bounds[:, axis, 0], bounds[:, axis, 1], color="0.85", step="mid",
                        label="support bounds")
        ax.plot(t, bounds[:, axis, 0], color="0.5", lw=0.8)
        ax.plot(t, bounds[:, axis, 1], color="0.5", lw=0.8)
        ax.plot(t, log["com"][:, axis], color="tab:blue", lw=1.6, label="COM")
        if "zmp" in log:
            ax.plot(t, log["zmp"][:, axis], color="tab:orange", lw=1.0, label="ZMP")
        _phase_lines(ax, log)
        ax.set_ylabel(f"{label} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[1].set_xlabel("time (s)")
    axes[0].set_title(_title(log, "COM and ZMP"))
    fig.tight_layout()
    return _save(fig, path)


TIMING_SCALE_PERCENTILE = 99.5
"""The linear timing plots scale to this percentile (× 1.5) of every series, so that a
few outliers (the first cycle compiles the numba kernels) do not flatten the figure."""


def _clip_outliers(ax, series) -> None:
    values = np.concatenate([np.asarray(s, dtype=float) for s in series])
    values = values[np.isfinite(values)]
    if values.size == 0:
        return
    top = 1.5 * np.percentile(values, TIMING_SCALE_PERCENTILE)
    off_scale = int(np.count_nonzero(values > top))
    ax.set_ylim(0.0, top)
    if off_scale:
        ax.text(0.01, 0.01, f"{off_scale} samples above the scale (max {values.max():.0f} ms; "
                "the first cycle includes the numba compilation)",
                transform=ax.transAxes, fontsize=7, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "lw": 0})


def plot_timings(logs, path, log_scale: bool = False) -> Path:
    """Figs. 3-5: per-cycle formulation time (bold, solid) and solver time (thin, dashed), ms."""
    logs = list(logs)
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, log in enumerate(logs):
        name = log.meta.get("formulation", f"run {i}")
        colour = _colour(name, i)
        t = log["t"]
        ax.plot(t, 1e3 * log["formulation_time"], color=colour, lw=2.0, label=f"{name} formulation")
        ax.plot(t, 1e3 * log["solver_time"], color=colour, lw=0.8, ls="--", label=f"{name} solver")
    if logs:
        _phase_lines(ax, logs[0])
        scenario = logs[0].meta.get("scenario", "")
        ax.set_title(f"{scenario} — formulation time (bold) and solver time (thin)".strip(" —"))
    if log_scale:
        ax.set_yscale("log")
    elif logs:
        _clip_outliers(ax, [1e3 * log[key] for log in logs for key in ("formulation_time", "solver_time")])
    ax.set_xlabel("time (s)")
    ax.set_ylabel("time per cycle (ms)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8, ncol=max(1, len(logs)), loc="upper right", framealpha=0.9)
    fig.tight_layout()
    return _save(fig, path)


def plot_forces(log, path) -> Path:
    """Normal force of each contact (sum over its points) and their sum, against m g."""
    t = log["t"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    total = np.zeros(len(log))
    for name in log.names("force"):
        normal = np.asarray(log.meta.get("normals", {}).get(name, (0.0, 0.0, 1.0)), dtype=float)
        normal_force = (log[f"force/{name}"] @ (normal / np.linalg.norm(normal))).sum(axis=1)
        ax.plot(t, normal_force, lw=1.2, label=name)
        total += np.nan_to_num(normal_force)
    ax.plot(t, total, color="k", lw=1.6, label="sum")
    mass = log.meta.get("mass")
    if mass:
        ax.axhline(mass * STANDARD_GRAVITY, color="k", ls="--", lw=0.8, label="m g")
    _phase_lines(ax, log)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("normal force (N)")
    ax.set_title(_title(log, "contact normal forces"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_task_errors(log, path) -> Path:
    """‖error/<task>‖ over time, log scale, phase boundaries as vertical lines."""
    t = log["t"]
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for name in log.names("error"):
        norm = np.linalg.norm(log[f"error/{name}"].reshape(len(log), -1), axis=1)
        ax.plot(t, np.maximum(norm, 1e-12), lw=1.2, label=name)
    _phase_lines(ax, log)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("task error norm")
    ax.set_title(_title(log, "task errors"))
    ax.grid(alpha=0.3, which="both")
    if log.names("error"):
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_torque_check(logs, path) -> Path:
    """‖q̈(τ) − q̈_cmd‖ per cycle (Pinocchio's rigid-contact dynamics), log scale."""
    logs = [log for log in logs if "torque_check" in log]
    fig, ax = plt.subplots(figsize=(8, 4))
    for i, log in enumerate(logs):
        name = log.meta.get("formulation", f"run {i}")
        ax.plot(log["t"], np.maximum(log["torque_check"], 1e-18), color=_colour(name, i), lw=1.0,
                label=name)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("‖q̈(τ) − q̈ commanded‖ (rad/s²)")
    ax.set_title("torque-driven check (pinocchio constraintDynamics)")
    ax.grid(alpha=0.3, which="both")
    if logs:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def plot_mujoco_check(log, path, rigid=None) -> Path:
    """A MuJoCo run (``--sim mujoco``): the ZMP of MuJoCo's contact forces next to the one
    the controller predicted (x, y), the foot slip of each contact and the base height
    (against the rigid simulation's when its log ``rigid`` is given)."""
    t = log["t"]
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 8.5))
    for ax, axis in ((axes[0], 0), (axes[1], 1)):
        ax.plot(t, log["zmp"][:, axis], color="tab:orange", lw=1.6, label="ZMP predicted")
        ax.plot(t, log["zmp_measured"][:, axis], color="k", lw=0.8, ls="--",
                label="ZMP measured (MuJoCo forces)")
        ax.set_ylabel(f"ZMP {'xy'[axis]} (m)")
    for name in log.names("foot_slip"):
        axes[2].plot(t, 1e3 * log[f"foot_slip/{name}"], lw=1.2, label=name)
    axes[2].set_ylabel("foot slip (mm)")
    axes[3].plot(t, log["base_height"], color="tab:blue", lw=1.4, label="MuJoCo")
    if rigid is not None:
        n = min(len(rigid), len(log))
        axes[3].plot(rigid["t"][:n], rigid["q"][:n, 2], color="tab:red", lw=0.9, ls="--",
                     label="rigid simulation")
    axes[3].set_ylabel("base height (m)")
    axes[3].set_xlabel("time (s)")
    for ax in axes:
        _phase_lines(ax, log)
        ax.grid(alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=8, loc="upper right")
    axes[0].set_title(_title(log, "MuJoCo: measured vs predicted ZMP, foot slip, base height"))
    fig.tight_layout()
    return _save(fig, path)
