"""``dynstack run ... --sim mujoco --push`` against the sweep's run of the same push."""

import re

import numpy as np
import pytest

from dynstack import cli
from dynstack.log import Log
from dynstack.sweep import Variation, run_variation


def test_direct_run_reports_the_sweep_verdict(tmp_path, capsys):
    push = dict(push_force=250.0, push_direction=90.0, push_start=0.1, push_duration=0.1)
    code = cli.main(["run", "waist", "--sim", "mujoco", "--duration", "0.3", "--push",
                     "250,90,0.1,0.1", "--out", str(tmp_path), "--no-report", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    line = next(li for li in out.splitlines() if li.startswith("push 250 N"))
    row = run_variation(Variation(scenario="waist", duration=0.3, **push))
    assert row["error"] is None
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
    code = cli.main(["run", "waist", "--sim", "mujoco", "--duration", "0.3", "--push",
                     "250,90,0.1,0.1", "--effort-scale", "0.5", "--out", str(tmp_path),
                     "--no-report", "--quiet"])
    out = capsys.readouterr().out
    assert code == 0
    row = run_variation(Variation(scenario="waist", duration=0.3, push_force=250.0,
                                  push_direction=90.0, push_start=0.1, push_duration=0.1,
                                  effort_scale=0.5))
    assert row["error"] is None
    line = next(li for li in out.splitlines() if li.startswith("push 250 N"))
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
    args = ["run", "waist", "--sim", "mujoco", "--duration", "0.3", "--push",
            "250,90,0.1,0.1", "--no-report", "--quiet"]
    assert cli.main(args + ["--gain-scale", "0.5", "--out", str(tmp_path / "half")]) == 0
    out = capsys.readouterr().out
    assert cli.main(args + ["--out", str(tmp_path / "full")]) == 0
    row = run_variation(Variation(scenario="waist", duration=0.3, push_force=250.0,
                                  push_direction=90.0, push_start=0.1, push_duration=0.1,
                                  gain_scale=0.5))
    assert row["error"] is None
    line = next(li for li in out.splitlines() if li.startswith("push 250 N"))
    assert line.endswith(": survived") == row["survived"]
    half = Log.load(tmp_path / "half" / "waist_red_mujoco.npz")
    full = Log.load(tmp_path / "full" / "waist_red_mujoco.npz")
    urdf = np.asarray(half.meta["effort_limit"])
    assert (np.abs(np.asarray(half["tau"])) / urdf).max() == pytest.approx(
        row["effort_ratio_max"], rel=1e-7)
    assert np.abs(np.asarray(half["tau"]) - np.asarray(full["tau"])).max() > 1.0  # N·m
