"""A tiny sweep on a local Ray with 2 CPUs, checked against the same runs made directly.

The runs are 0.3 s of the waist scenario in MuJoCo, pushed at 0.1 s for 0.1 s. They are
first run in this process, which compiles the numba kernels into their cache if need
be; the direct runs are then made by :func:`run_variation` in a fresh Python process,
which loads the kernels from that cache as the Ray workers do (kernels compiled in the
process and kernels loaded from the cache give runs that differ at round-off, which 300
cycles of a pushed robot amplify to 1e-3). The simulation is deterministic, so every
figure but the timings must agree to round-off, and the verdicts exactly.
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import dynstack
from dynstack.sweep import Variation, grid, run_variation
from dynstack.sweep.driver import read_results, run_sweep, start_ray
from dynstack.sweep.run_one import FIGURES

TIMINGS = ("cycle_us_median", "run_seconds")
BASE = dict(scenario="waist", duration=0.3, push_start=0.1, push_duration=0.1)


def _same(a, b):
    if isinstance(a, float) or isinstance(b, float):
        if math.isnan(a) and math.isnan(b):
            return True
        return a == pytest.approx(b, rel=1e-7, abs=1e-10)
    return a == b


def _direct_runs(variations) -> dict:
    """key -> row of each variation, run by run_variation in a fresh Python process."""
    source = str(Path(dynstack.__file__).resolve().parents[1])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([source, os.environ.get("PYTHONPATH", "")]))
    script = ("import json, sys\n"
              "from dynstack.sweep import Variation, run_variation\n"
              "rows = [run_variation(Variation(**v)) for v in json.load(sys.stdin)]\n"
              "print(json.dumps(rows))\n")
    done = subprocess.run([sys.executable, "-c", script], input=json.dumps(
        [v.as_row() for v in variations]), env=env, capture_output=True, text=True, check=True)
    return {row["key"]: row for row in json.loads(done.stdout.splitlines()[-1])}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    variations = grid(push_force=[0.0, 250.0], push_direction=[0.0, 90.0], **{
        k: [v] for k, v in BASE.items()})
    broken = Variation(**BASE, push_force=10.0, support="no_such_support")
    for variation in variations:  # the kernels compiled (and cached) before any worker
        run_variation(variation)
    direct = _direct_runs(variations)
    out = tmp_path_factory.mktemp("sweep") / "results.parquet"
    import ray
    assert start_ray(workers=2)  # kept up for the module's sweeps, shut down at its end
    try:
        table = run_sweep(variations + [broken], out, progress=False)
        yield variations, broken, direct, out, table
    finally:
        ray.shutdown()


def test_rows_match_the_direct_runs(swept):
    variations, broken, direct, out, table = swept
    rows = {row["key"]: row for row in table.to_pylist()}
    assert len(rows) == len(variations) + 1
    assert pq.ParquetFile(out).metadata.num_row_groups == len(variations) + 1
    for key, expected in direct.items():
        row = rows[key]
        assert row["error"] is None, row["error"]
        for name in FIGURES:
            if name not in TIMINGS:
                assert _same(row[name], expected[name]), (name, row[name], expected[name])
    # the push must matter: the same direction with and without a push differ
    pushed = [r for r in rows.values() if r["push_force"] == 250.0 and r["error"] is None]
    still = [r for r in rows.values() if r["push_force"] == 0.0]
    assert min(r["zmp_excursion"] for r in pushed) > 10 * max(r["zmp_excursion"] for r in still)
    # the bound is the same for both forces of a direction (the state before the push)
    for r in pushed:
        twin = next(s for s in still if s["push_direction"] == r["push_direction"])
        assert r["capture_bound"] == pytest.approx(twin["capture_bound"], rel=1e-9)
        assert r["bound_fraction"] == pytest.approx(25.0 / r["capture_bound"])


def test_failing_variation_is_recorded_and_the_sweep_goes_on(swept):
    variations, broken, direct, out, table = swept
    row = next(r for r in table.to_pylist() if r["key"] == broken.key())
    assert row["survived"] is False
    assert "support must be one of" in row["error"]
    assert all(np.isnan(row[n]) for n in ("max_slip", "capture_bound"))


def test_resume_skips_finished_rows(swept):
    variations, broken, direct, out, table = swept
    before = {r["key"]: r["run_seconds"] for r in table.to_pylist()}
    extra = Variation(**BASE, push_force=50.0, push_direction=180.0)
    resumed = run_sweep(variations + [broken, extra], out, progress=False)
    after = {r["key"]: r["run_seconds"] for r in resumed.to_pylist()}
    assert set(after) == set(before) | {extra.key()}
    assert all(after[k] == before[k] or (np.isnan(after[k]) and np.isnan(before[k]))
               for k in before)  # the old rows were copied, not rerun
    assert read_results(out).num_rows == len(before) + 1
    assert not out.with_name(out.name + ".partial").exists()


def test_command_line_sweep_writes_rows_and_the_survival_map(swept, tmp_path, capsys):
    from dynstack import cli
    out = tmp_path / "cli.parquet"
    code = cli.main(["sweep", "waist", "--push-force", "0,100", "--push-direction", "0:360:180",
                     "--push-start", "0.1", "--duration", "0.3", "--out", str(out), "--quiet"])
    printed = capsys.readouterr().out
    assert code == 0
    rows = read_results(out).to_pylist()
    # 0:360:180 is 0, 180 and 360 = 0: two directions
    assert sorted((r["push_force"], r["push_direction"]) for r in rows) == [
        (0.0, 0.0), (0.0, 180.0), (100.0, 0.0), (100.0, 180.0)]
    survived = sum(r["survived"] for r in rows)
    assert f"4 runs in {out}: {survived} survived" in printed
    png = out.with_name("cli_survival.png")
    assert png.stat().st_size > 10_000


def test_bisection_brackets_the_largest_survived_push(swept, tmp_path):
    from dynstack.sweep.bisection import bisect_pushes
    cell = Variation(**BASE, push_direction=0.0)
    (result,) = bisect_pushes([cell], tmp_path / "bisect.parquet", low=0.0, high=1600.0,
                              steps=2, progress=False)
    by_force = {r["push_force"]: r for r in result["rows"]}
    assert sorted(by_force) in ([400.0, 800.0, 1600.0], [800.0, 1200.0, 1600.0])
    assert by_force[1600.0]["survived"] is False  # 160 N·s, 25 × the bound
    lo, hi = result["largest_survived"], result["smallest_failed"]
    assert lo == 0.0 or by_force[lo]["survived"]
    assert by_force[hi]["survived"] is False and hi > lo
    assert all(r["survived"] == (r["push_force"] <= lo) for r in result["rows"])
    assert result["bound_fraction"] == pytest.approx(lo * 0.1 / by_force[hi]["capture_bound"])
