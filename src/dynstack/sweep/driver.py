"""The sweep driver: one Ray task per variation, results streamed to a Parquet file.

:func:`run_sweep` starts Ray on the local machine (``ray.init(num_cpus=workers)``) or joins
a cluster (``address``), submits one task per variation not yet in the output file, and
writes each row as it arrives, as its own Parquet row group
(``pyarrow.parquet.ParquetWriter``), with a tqdm bar of the finished runs.

The output file is never left torn: the rows go to ``<out>.partial`` (the finished rows
of an earlier file copied first), which replaces ``out`` when the writer closes, at the
end, on an error or on Ctrl-C (KeyboardInterrupt: the rows so far are kept, then the
interrupt goes on). A rerun with the same output resumes: the rows whose ``key``
(:meth:`Variation.key`) is already in the file are skipped.

A task that raises records its error in its own row (:func:`run_variation`); a worker that
dies (a crash of the process) gives a row with Ray's error, and the sweep goes on.

Ray workers import ``dynstack`` as the driver does: the driver's ``PYTHONPATH`` (with the
folder this ``dynstack`` was imported from put first) is passed to them through the
runtime environment, with BLAS and numba on one thread per worker. A local Ray's workers
run at the driver's priority (``RAY_worker_niceness`` 0 unless set; Ray's default, 15,
leaves them only the time other jobs of the machine do not take).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from dynstack.sweep.grid import Variation, variation_fields
from dynstack.sweep.run_one import empty_figures, run_variation

WAIT_SECONDS = 0.5  # longest wait for a result before the driver looks at signals again
ONE_THREAD = {name: "1" for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                     "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")}


def result_schema() -> pa.Schema:
    """The Parquet schema of a row (:mod:`dynstack.sweep.run_one`)."""
    types = {name: pa.float64() for name in variation_fields()}
    for name in ("scenario", "robot", "formulation", "support", "stack"):
        types[name] = pa.string()
    figures = {"key": pa.string(), "survived": pa.bool_(), "reason": pa.string(),
               "cycles": pa.int64(), "error": pa.string(), "run_seconds": pa.float64()}
    for name in empty_figures():
        figures.setdefault(name, pa.float64())
    return pa.schema([(n, t) for n, t in {**types, **figures}.items()])


def read_results(path) -> pa.Table:
    """The rows of a sweep's Parquet file (an empty table when there is none). A file
    written before some variation fields existed gets them at their defaults (what
    its runs had) and its keys made again with them, so that a rerun resumes it."""
    path = Path(path)
    if not path.exists():
        return result_schema().empty_table()
    table = pq.read_table(path)
    missing = [name for name in variation_fields() if name not in table.column_names]
    if not missing:
        return table
    rows = table.to_pylist()
    for row in rows:
        row.update({name: getattr(Variation(), name) for name in missing})
        row["key"] = Variation(**{name: row[name] for name in variation_fields()}).key()
    return pa.Table.from_pylist(rows, schema=result_schema())


def _worker_environment() -> dict:
    import dynstack
    source = str(Path(dynstack.__file__).resolve().parents[1])
    paths = [source] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep)
                        if p and p != source]
    return {"env_vars": {"PYTHONPATH": os.pathsep.join(paths), **ONE_THREAD}}


def start_ray(workers: int | None = None, address: str | None = None) -> bool:
    """Start (or join, with ``address``) Ray unless it is up; True when this call started
    it (the caller then shuts it down)."""
    import ray
    if ray.is_initialized():
        return False
    options = dict(include_dashboard=False, log_to_driver=False,
                   runtime_env=_worker_environment(), configure_logging=False)
    if address is not None:
        ray.init(address=address, **options)
    else:
        if workers is not None and int(workers) < 1:
            raise ValueError(f"workers must be at least 1, got {workers!r}")
        os.environ.setdefault("RAY_worker_niceness", "0")  # read by the raylet it starts
        ray.init(num_cpus=workers, **options)
    return True


def _failed_row(variation: Variation, error: BaseException) -> dict:
    text = " ".join(f"{type(error).__name__}: {error}".split())[:2000]
    return {**variation.as_row(), "key": variation.key(), **empty_figures(), "error": text,
            "run_seconds": math.nan}


def run_sweep(variations, out, workers: int | None = None, address: str | None = None,
              progress: bool = True) -> pa.Table:
    """Run every variation not yet in ``out`` (module docstring); return all the rows.

    Args:
        variations: :class:`Variation` objects (duplicates run once).
        out: the Parquet file.
        workers: local Ray CPUs (default: all); ignored with ``address``.
        address: a Ray cluster to join instead of starting one.
        progress: a tqdm bar on stderr.
    """
    import ray
    from tqdm import tqdm
    out = Path(out)
    done = read_results(out)
    finished = set(done.column("key").to_pylist()) if done.num_rows else set()
    todo = list({v.key(): v for v in variations if v.key() not in finished}.values())
    started = start_ray(workers, address)
    partial = out.with_name(out.name + ".partial")
    writer = pq.ParquetWriter(partial, result_schema())
    bar = tqdm(total=len(todo), desc="sweep", unit="run", disable=not progress)
    try:
        if done.num_rows:
            writer.write_table(done.cast(result_schema()))
        remote = ray.remote(num_cpus=1, max_retries=0)(run_variation)
        pending = {remote.remote(v.as_row()): v for v in todo}
        while pending:
            # a bounded wait, so that Ctrl-C reaches this thread between two waits
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=WAIT_SECONDS)
            for ref in ready:
                variation = pending.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as error:  # the worker died or the task raised
                    row = _failed_row(variation, error)
                writer.write_table(pa.Table.from_pylist([row], schema=result_schema()))
                bar.update(1)
    finally:
        bar.close()
        writer.close()
        os.replace(partial, out)
        if started:
            ray.shutdown()
    return read_results(out)
