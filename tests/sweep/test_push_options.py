"""The --push text, the sweep's ranges, and the command line's errors for them."""

import math

import pytest

from dynstack import cli
from dynstack.sim.push import Push, parse_push
from dynstack.sweep.grid import Variation, grid, parse_range, sample


def test_parse_push_reads_the_four_numbers():
    push = parse_push(" 150, 90 ,1.0,0.1")
    assert push == Push(150.0, 90.0, 1.0, 0.1)
    assert push.impulse == pytest.approx(15.0)
    assert push.vector == pytest.approx([0.0, 150.0, 0.0], abs=1e-12)
    assert list(push.cycles(1e-3)) == list(range(1000, 1100))


@pytest.mark.parametrize("text, match", [
    ("150,90,1.0", "FORCE,DIRECTION,START,DURATION"),
    ("150,90,1.0,0.1,3", "FORCE,DIRECTION,START,DURATION"),
    ("150,left,1.0,0.1", "four numbers"),
    ("-5,0,1,0.1", "force must be >= 0"),
    ("5,0,-1,0.1", "start must be >= 0"),
    ("5,0,1,0", "duration must be > 0"),
    ("5,nan,1,0.1", "finite"),
])
def test_parse_push_rejects_bad_text(text, match):
    with pytest.raises(ValueError, match=match):
        parse_push(text)


def test_cli_push_errors_exit_2(capsys):
    assert cli.main(["run", "waist", "--sim", "mujoco", "--push", "1,2,3"]) == cli.EXIT_USAGE
    assert "--push takes FORCE,DIRECTION,START,DURATION" in capsys.readouterr().err
    assert cli.main(["run", "waist", "--push", "100,0,0.3,0.1"]) == cli.EXIT_USAGE
    assert "needs --sim mujoco" in capsys.readouterr().err


def test_ranges_and_grid():
    assert parse_range("50:400:50") == [50.0 * k for k in range(1, 9)]
    assert parse_range("0:1:0.3") == pytest.approx([0.0, 0.3, 0.6, 0.9])
    assert parse_range("1,2.5") == [1.0, 2.5]
    for bad in ("1:2", "a:b:c", "3:1:1", "0:1:0", ""):
        with pytest.raises(ValueError):
            parse_range(bad, "push-force")
    variations = grid(push_force=[1.0, 2.0], push_direction=[0.0, 90.0, 180.0])
    assert len(variations) == 6 and len({v.key() for v in variations}) == 6
    assert variations[1] == Variation(push_force=1.0, push_direction=90.0)  # NaN durations
    assert variations[1] != variations[2] and len(set(variations + variations)) == 6
    drawn = sample(20, seed=1, push_force=(10.0, 20.0), formulation=["red", "hqp"])
    assert all(10.0 <= v.push_force <= 20.0 for v in drawn)
    assert {v.formulation for v in drawn} == {"red", "hqp"}
    assert drawn == sample(20, seed=1, push_force=(10.0, 20.0), formulation=["red", "hqp"])
    with pytest.raises(ValueError, match="unknown sweep parameter"):
        grid(push_magnitude=[1.0])
    assert math.isnan(Variation().duration)


def test_cli_sweep_errors_exit_2(capsys, tmp_path):
    out = str(tmp_path / "r.parquet")
    assert cli.main(["sweep", "waist", "--push-force", "3:1:1", "--out", out]) == 2
    assert "STOP >= START" in capsys.readouterr().err
    assert cli.main(["sweep", "waist", "--push-force", "1", "--formulations", "red,foo",
                     "--out", out]) == 2
    assert "unknown value(s) ['foo']" in capsys.readouterr().err
    assert cli.main(["sweep", "waist", "--push-force", "1", "--out",
                     str(tmp_path / "r.csv")]) == 2
    assert ".parquet" in capsys.readouterr().err


def test_effort_scale_and_f_min_options(capsys, tmp_path):
    from dynstack.sweep.command import sweep_axes
    args = cli.build_parser().parse_args(
        ["sweep", "waist", "--push-force", "100", "--effort-scale", "0.5:1:0.5",
         "--f-min", "0,5", "--out", "r.parquet"])
    axes = sweep_axes(args)
    assert axes["effort_scale"] == [0.5, 1.0] and axes["f_min"] == [0.0, 5.0]
    out = str(tmp_path / "r.parquet")
    assert cli.main(["sweep", "waist", "--push-force", "1", "--f-min", "-2",
                     "--out", out]) == 2
    assert "--f-min" in capsys.readouterr().err
    assert cli.main(["run", "waist", "--effort-scale", "0"]) == 2
    assert "effort-scale must be a positive number, got '0'" in capsys.readouterr().err
    assert cli.main(["run", "waist", "--sim", "mujoco", "--f-min", "-1"]) == 2
    assert "f_min must be a number of newtons >= 0" in capsys.readouterr().err
