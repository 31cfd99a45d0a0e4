"""``dynstack run walk`` with its options: the walk's figures are written, and the walk's
options are refused for another scenario."""

import pytest

from dynstack.cli import main
from dynstack.log import Log


def test_run_walk_writes_its_figures(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["run", "walk", "--steps", "1", "--stride", "0.1", "--lateral", "0.03",
                   "--turn", "10",
                   "--duration", "0.02", "--out", str(out), "--quiet", "--no-report"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    names = {p.name for p in out.iterdir()}
    assert {"walk_red_walk_top.png", "walk_red_walk_cop.png", "walk_red_forces.png"} <= names
    assert "walk targets" in captured.out
    plan = Log.load(out / "walk_red.npz").meta["walk"]["plan"]
    first = plan["steps"][0]  # --lateral 0.03: the centreline moves left
    assert first["y"] > plan["initial"][first["side"]][1] + 0.03


@pytest.mark.parametrize("arguments", [
    ["run", "waist", "--steps", "2"], ["run", "walk", "--steps", "0"],
    ["run", "walk", "--stride", "nan"], ["run", "walk", "--turn", "left"],
    ["run", "walk", "--lateral", "inf"], ["run", "lotus", "--lateral", "0.05"],
])
def test_bad_walk_options_are_one_line_exit_2(arguments, tmp_path, capsys):
    status = main(arguments + ["--out", str(tmp_path / "out")])
    captured = capsys.readouterr()
    assert status == 2
    assert len(captured.err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
