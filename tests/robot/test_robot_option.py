"""`dynstack run ... --robot FILE` reaches load_robot: a missing file is one line, exit 2;
a TOML description runs."""

from __future__ import annotations

from dynstack.cli import main
from dynstack.log import Log


def test_a_missing_robot_file_is_one_line_exit_2(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["run", "waist", "--robot", str(tmp_path / "mine.toml"), "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 2 and not out.exists()
    assert captured.err.strip() == f"dynstack: error: robot file not found: {tmp_path / 'mine.toml'}"


def test_a_toml_robot_runs(tmp_path, capsys):
    description = tmp_path / "mine.toml"
    description.write_text('robot = "talos"\nname = "my_talos"\n')
    out = tmp_path / "out"
    status = main(["run", "waist", "--robot", str(description), "--duration", "0.01",
                   "--out", str(out), "--quiet", "--no-report"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    log = Log.load(out / "waist_red.npz")
    assert log.meta["robot"] == "my_talos"
