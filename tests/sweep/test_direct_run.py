"""``dynstack run ... --sim mujoco --push`` against the sweep's run of the same push."""

import re

import numpy as np
import pytest

from dynstack import cli
from dynstack.log import Log
from dynstack.sweep import Variation, run_variation

PUSH = dict(push_force=250.0, push_direction=90.0, push_start=0.1, push_duration=0.1)
"""The push of every run below: 250 N to the left at 0.1 s for 0.1 s, in 0.3 s runs."""


def _direct_run(out_dir, capsys, *options) -> str:
    """``dynstack run waist --sim mujoco`` with :data:`PUSH` and ``options``: its summary
    line of the push."""
    code = cli.main(["run", "waist", "--sim", "mujoco", "--duration", "0.3", "--push",
                     "250,90,0.1,0.1", *options, "--out", str(out_dir), "--no-report",
                     "--quiet"])
    assert code == 0
    return next(li for li in capsys.readouterr().out.splitlines() if li.startswith("push 250 N"))


def _sweep_row(**variation) -> dict:
    """The sweep's row of the same run, with the variation's other fields."""
    row = run_variation(Variation(scenario="waist", duration=0.3, **PUSH, **variation))
    assert row["error"] is None
    return row


def test_direct_run_reports_the_sweep_verdict(tmp_path, capsys):
    line = _direct_run(tmp_path, capsys)
    row = _sweep_row()
    assert line.endswith(": survived") == row["survived"]
    fraction, bound = re.search(r"([\d.]+) of the capture-point bound ([\d.]+) N·s", line).groups()
    assert float(fraction) == round(row["bound_fraction"], 2)
    assert float(bound) == float(f"{row['capture_bound']:.3g}")
    # the push acted: MuJoCo's base moved towards +y during it, as F Δt / m predicts
    log = Log.load(tmp_path / "waist_red_mujoco.npz")
    assert log.meta["push"]["force"] == 250.0
    v = np.asarray(log["v"])
    gained = v[200, 1] - v[100, 1]  # base lateral velocity, before and after the push
    assert gained > 0.5 * 25.0 / log.meta["mass"]


def test_direct_run_with_half_efforts_equals_the_sweeps(tmp_path, capsys):
    """``--effort-scale 0.5``: the controller's torques stay within half the URDF's
    efforts, reach them (the push saturates them), and the run's figures are the sweep's."""
    from dynstack.robot import load_robot
    line = _direct_run(tmp_path, capsys, "--effort-scale", "0.5")
    row = _sweep_row(effort_scale=0.5)
    assert line.endswith(": survived") == row["survived"]
    log = Log.load(tmp_path / "waist_red_mujoco.npz")
    urdf = np.asarray(load_robot("talos").effort_limit)
    assert log.meta["effort_limit"] == pytest.approx(list(0.5 * urdf))
    ratio = np.abs(np.asarray(log["tau"])) / (0.5 * urdf)
    assert ratio.max() == pytest.approx(row["effort_ratio_max"], rel=1e-7)
    assert 0.999 < row["effort_ratio_max"] < 1.0 + 1e-6  # at the halved efforts, not past
    slip = max(np.nanmax(log[f"foot_slip/{n}"]) for n in log.names("foot_slip"))
    assert slip == pytest.approx(row["max_slip"], rel=1e-7)


def test_direct_run_with_half_gains_equals_the_sweeps(tmp_path, capsys):
    """``--gain-scale 0.5``: the run's verdict and figures are the sweep's of the same
    variation, and its torques are not those of the scenario's gains (the option acts)."""
    line = _direct_run(tmp_path / "half", capsys, "--gain-scale", "0.5")
    _direct_run(tmp_path / "full", capsys)
    row = _sweep_row(gain_scale=0.5)
    assert line.endswith(": survived") == row["survived"]
    half = Log.load(tmp_path / "half" / "waist_red_mujoco.npz")
    full = Log.load(tmp_path / "full" / "waist_red_mujoco.npz")
    urdf = np.asarray(half.meta["effort_limit"])
    assert (np.abs(np.asarray(half["tau"])) / urdf).max() == pytest.approx(
        row["effort_ratio_max"], rel=1e-7)
    assert np.abs(np.asarray(half["tau"]) - np.asarray(full["tau"])).max() > 1.0  # N·m
