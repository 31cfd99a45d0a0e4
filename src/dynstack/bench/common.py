"""Shared pieces of the benchmark: BLAS pinning, the machine description, statistics."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess

BLAS_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
WARMUP_CYCLES = 20
"""Cycles left out of every timing (first calls: numba's cache load, allocations)."""


def pin_blas_env() -> None:
    """One BLAS thread for this process (if numpy is not loaded yet) and its children."""
    for variable in BLAS_VARIABLES:
        os.environ[variable] = "1"


def json_from_child(command: list[str], what: str, timeout: float = 1800.0,
                    keep_pythonpath: bool = True, pythonpath: str | None = None):
    """The JSON that ``command`` prints, run as a child process with BLAS on one thread
    (and without PYTHONPATH unless ``keep_pythonpath``: a venv of its own must not see
    ours; with ``pythonpath``, that one: another version's ``src``); RuntimeError naming
    ``what`` with the end of its stderr when it fails."""
    env = dict(os.environ)
    for variable in BLAS_VARIABLES:
        env[variable] = "1"
    if not keep_pythonpath:
        env.pop("PYTHONPATH", None)
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    result = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=env,
                            check=False)
    if result.returncode != 0:
        raise RuntimeError(f"{what} failed: {result.stderr.strip()[-2000:]}")
    return json.loads(result.stdout)


def pin_blas() -> int:
    """Pin BLAS to one thread at run time (threadpoolctl) and return the thread count
    every BLAS of the process now reports (1 expected)."""
    pin_blas_env()
    from threadpoolctl import threadpool_info, threadpool_limits

    threadpool_limits(limits=1, user_api="blas")
    counts = [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]
    return max(counts) if counts else 1


def machine(blas_threads: int) -> dict:
    """cpu model, cores, BLAS threads, date, Python and package versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    from importlib import metadata

    versions = {}
    for package in ("numpy", "scipy", "pin", "daqp", "numba"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "blas_threads": blas_threads,
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "load_average_1min": round(load, 2),
        "versions": versions,
    }


def stats(samples) -> dict:
    """median, p90, mean, max of finite samples (NaN when there are none)."""
    import numpy as np

    samples = np.asarray(samples, dtype=float)
    samples = samples[np.isfinite(samples)]
    if samples.size == 0:
        return {
            "median": float("nan"),
            "p90": float("nan"),
            "mean": float("nan"),
            "max": float("nan"),
        }
    return {
        "median": float(np.median(samples)),
        "p90": float(np.percentile(samples, 90)),
        "mean": float(np.mean(samples)),
        "max": float(np.max(samples)),
    }
