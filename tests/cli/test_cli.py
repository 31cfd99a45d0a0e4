"""The command line: bad input is one line on stderr, exit 2, nothing written; a short run
writes the log, the figures and the table."""

import io
import subprocess
import sys
import time

import numpy as np
import pytest

from dynstack import cli
from dynstack.cli import RunProgress, main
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


def test_run_progress_bar_counts_cycles():
    stream = io.StringIO()
    bar = RunProgress("waist/red", 200, show=True, stream=stream)
    for fraction in (0.1, 0.52, 1.0):
        bar(fraction)
    assert bar.bar.n == 200
    bar.close()
    text = stream.getvalue()
    assert "waist/red" in text and "100%" in text and "200/200" in text


def test_run_progress_hidden_draws_nothing():
    stream = io.StringIO()
    bar = RunProgress("waist/red", 200, show=False, stream=stream)
    bar(0.5)
    bar(1.0)
    bar.close()
    assert stream.getvalue() == ""


def test_compile_notice_once_when_the_first_cycle_is_slow(monkeypatch):
    monkeypatch.setattr(cli, "_compile_announced", False)
    stream = io.StringIO()
    slow = RunProgress("waist/red", 10, show=False, stream=stream, notice_delay=0.05)
    time.sleep(0.5)  # the first cycle compiling
    slow(0.1)
    slow.close()
    again = RunProgress("waist/hqp", 10, show=False, stream=stream, notice_delay=0.0)
    time.sleep(0.2)
    again.close()
    fast = RunProgress("waist/pinv", 10, show=False, stream=io.StringIO(), notice_delay=0.3)
    fast(0.1)
    time.sleep(0.5)
    fast.close()
    assert stream.getvalue() == cli.COMPILE_NOTICE + "\n"
    monkeypatch.setattr(cli, "_compile_announced", False)
    quiet = io.StringIO()
    fast = RunProgress("waist/pinv", 10, show=False, stream=quiet, notice_delay=0.3)
    fast(0.1)  # the first cycle came in time: no notice
    time.sleep(0.5)
    assert quiet.getvalue() == ""


def test_bench_progress_counts_sections(capsys):
    stream = io.StringIO()
    progress = cli.BenchProgress(show=True, sections=3, stream=stream)
    for line in ("dynstack bench (quick)", "\n1. The paper's comparison", "  ran waist/red",
                 "\n2. HQP backends", "\n3. TSID"):
        progress(line)
    assert progress.bar.n == 2  # sections 1 and 2 are done, the third is running
    progress.close()
    assert "3/3" in stream.getvalue()
    out = capsys.readouterr().out  # the bench's lines still go to stdout, above the bar
    assert "  ran waist/red" in out and "2. HQP backends" in out


def test_bench_progress_hidden_prints_the_lines_alone(capsys):
    progress = cli.BenchProgress(show=False)
    progress("\n1. The paper's comparison")
    progress.close()
    assert capsys.readouterr().out == "\n1. The paper's comparison\n"


RUN = ["run", "waist", "--duration", "0.05", "--dt", "0.005", "--no-report"]


def test_not_a_terminal_prints_the_table_alone(tmp_path):
    """stdout and stderr pipes: stdout is the table and the file list, stderr is empty."""
    result = subprocess.run([sys.executable, "-m", "dynstack", *RUN, "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stderr.replace(cli.COMPILE_NOTICE + "\n", "") == ""
    lines = result.stdout.splitlines()
    assert lines[0].split()[:3] == ["scenario", "formulation", "solver"]
    assert "\r" not in result.stdout and "cycle/s" not in result.stdout


def test_a_terminal_shows_the_bar(tmp_path):
    """On a pseudo-terminal the tqdm bar of the run's 10 cycles is drawn."""
    import os
    import pty

    leader, follower = pty.openpty()
    process = subprocess.Popen([sys.executable, "-m", "dynstack", *RUN, "--out", str(tmp_path)],
                               stdin=follower, stdout=follower, stderr=follower, close_fds=True)
    os.close(follower)
    chunks = []
    while True:
        try:
            chunk = os.read(leader, 4096)
        except OSError:  # EIO: the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(leader)
    assert process.wait(timeout=600) == 0
    text = b"".join(chunks).decode(errors="replace")
    assert "waist/red" in text and "10/10" in text and "100%" in text, text
    assert "scenario" in text and "formulation" in text


def test_compile_notice_comes_during_a_numba_compile(monkeypatch):
    """The notice's timer thread runs while numba compiles (the compiler lets it have the
    GIL): the notice is written before the compile returns."""
    import numba

    monkeypatch.setattr(cli, "_compile_announced", False)
    stream = io.StringIO()

    @numba.njit(cache=False)
    def kernel(x):
        total = 0.0
        for i in range(x.shape[0]):
            total += np.sin(x[i]) * np.cos(x[i]) ** 2
        return total

    progress = RunProgress("waist/red", 10, show=False, stream=stream, notice_delay=0.02)
    start = time.perf_counter()
    kernel(np.arange(3.0))  # compiles now
    seen_during_compile = stream.getvalue()
    progress(0.1)
    progress.close()
    assert time.perf_counter() - start > 0.02  # the compile outlasted the delay
    assert seen_during_compile == cli.COMPILE_NOTICE + "\n"


def test_run_with_the_wrench_contact_model_logs_the_soles_wrenches(tmp_path, capsys):
    """--contact-model wrench: the soles' log holds their wrench (F, M) and, as force, its
    resultant F; arm_step, which has no wrench model, is a one-line exit 2."""
    out = tmp_path / "wrench"
    status = main(["run", "waist", "--duration", "0.01", "--out", str(out), "--quiet",
                   "--no-report", "--contact-model", "wrench"])
    assert status == 0, capsys.readouterr().err
    log = Log.load(out / "waist_red.npz")
    assert log.meta["contact_model"] == "wrench"
    wrench, force = log["wrench/left_sole"], log["force/left_sole"]
    assert wrench.shape == (10, 6) and force.shape == (10, 1, 3)
    np.testing.assert_array_equal(force[:, 0], wrench[:, :3])
    assert (wrench[:, 2] > 0).all()
    capsys.readouterr()
    status = main(["run", "arm_step", "--duration", "0.01", "--out", str(tmp_path / "arm"),
                   "--quiet", "--no-report", "--contact-model", "wrench"])
    assert status == 2
    assert "contact_model" in capsys.readouterr().err
