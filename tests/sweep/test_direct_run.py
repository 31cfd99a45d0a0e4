"""``dynstack run ... --sim mujoco --push`` against the sweep's run of the same push."""

import re

import numpy as np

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
