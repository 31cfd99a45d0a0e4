"""Ctrl-C during a sweep leaves a Parquet file that reads, with the rows finished so far."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq

import dynstack

SOURCE = str(Path(dynstack.__file__).resolve().parents[1])


def test_interrupted_sweep_leaves_a_readable_file(tmp_path):
    out = tmp_path / "r.parquet"
    partial = tmp_path / "r.parquet.partial"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([SOURCE, os.environ.get("PYTHONPATH", "")]))
    command = [sys.executable, "-m", "dynstack", "sweep", "waist", "--push-force", "0:300:10",
               "--push-direction", "0", "--push-start", "0.1", "--duration", "0.3",
               "--workers", "1", "--quiet", "--out", str(out)]
    # as a terminal's Ctrl-C: SIGINT to a process that does not ignore it
    process = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 180
        while not (partial.exists() and partial.stat().st_size > 1000):  # a row group written
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.2)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert "interrupted" in err
    rows = pq.read_table(out).to_pylist()
    assert 1 <= len(rows) < 31
    assert not partial.exists()
    assert all(r["error"] is None for r in rows)
