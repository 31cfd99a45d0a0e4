"""The command line: bad input is one line on stderr, exit 2, nothing written; a short run
writes the log, the figures and the table."""

import io
import subprocess
import sys

import pytest

from dynstack.cli import ProgressBar, main
from dynstack.log import Log

BAD_ARGUMENTS = [
    ["run", "no_such_scenario"],
    ["run", "waist", "--dt", "-0.001"],
    ["run", "waist", "--dt", "0"],
    ["run", "waist", "--dt", "nan"],
    ["run", "waist", "--duration", "-1"],
    ["run", "waist", "--formulation", "qp"],
    ["run", "waist", "--solver", "gurobi"],
    ["run", "waist", "--robot", "asimo"],
    ["run", "waist", "--no-such-option"],
    ["compare", "waist", "--formulations", "red,nope"],
    ["compare", "waist", "--formulations", ","],
    [],
]


@pytest.mark.parametrize("arguments", BAD_ARGUMENTS, ids=lambda a: " ".join(a) or "empty")
def test_bad_input_is_one_line_exit_2_and_no_output(arguments, tmp_path, capsys):
    out = tmp_path / "out"
    status = main(arguments + ["--out", str(out)] if arguments else [])
    captured = capsys.readouterr()
    assert status == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("dynstack: error: ")
    assert captured.out == ""
    assert not out.exists()


def test_python_dash_m_exit_status(tmp_path):
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "dynstack", "run", "waist", "--robot", "asimo",
                             "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "asimo" in result.stderr
    assert not out.exists()


def test_run_writes_log_figures_and_table(tmp_path, capsys):
    out = tmp_path / "tmp"
    status = main(["run", "waist", "--duration", "0.02", "--out", str(out), "--quiet",
                   "--no-report"])  # the report and replay: tests/report
    captured = capsys.readouterr()
    assert status == 0, captured.err
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["waist_red.npz", "waist_red_com_zmp.png", "waist_red_forces.png",
                            "waist_red_task_errors.png", "waist_red_timings.png"])
    for name in names:
        if name.endswith(".png"):
            assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    log = Log.load(out / "waist_red.npz")
    assert len(log) == 20 and log.meta["formulation"] == "red"
    table = captured.out.splitlines()
    assert table[0].split()[:3] == ["scenario", "formulation", "solver"]
    assert table[2].split()[:4] == ["waist", "red", "active_set", "20"]
    assert str(out) in captured.out


def test_progress_bar_format():
    stream = io.StringIO()
    bar = ProgressBar("waist/red", stream=stream, delay=0.0, animated=True)
    bar(0.52)
    bar.close()
    text = stream.getvalue()
    assert "waist/red [" in text and "] 52%" in text
    filled = text.split("[")[1].split("]")[0]
    assert len(filled) == 30 and filled.count("#") == round(0.52 * 30)


def test_progress_bar_silent_on_short_runs():
    stream = io.StringIO()
    bar = ProgressBar("waist/red", stream=stream, delay=10.0, animated=True)
    bar(1.0)
    bar.close()
    assert stream.getvalue() == ""


def test_progress_bar_one_line_when_not_a_terminal():
    stream = io.StringIO()  # isatty() is False: a log file, CI
    bar = ProgressBar("waist/red", stream=stream, delay=0.0)
    for fraction in (0.1, 0.5, 1.0):
        bar(fraction)
    bar.close()
    text = stream.getvalue()
    assert "[" not in text and "\r" not in text
    assert text.startswith("waist/red done  (") and text.endswith(" s)\n")
