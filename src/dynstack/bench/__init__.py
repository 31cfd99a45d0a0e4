"""The benchmark suite (issue 6): ``dynstack bench [--quick] [--json FILE] [--docs]``.

* :mod:`~dynstack.bench.paper` — the paper's cost comparison per scenario and formulation;
* :mod:`~dynstack.bench.backends` — HQP backends replayed on captured scenario problems;
* :mod:`~dynstack.bench.tsid_compare` (+ the standalone :mod:`~dynstack.bench.tsid_runner`
  run in the TSID venv made by :mod:`~dynstack.bench.tsid_env`) — TSID on the same stack;
* :mod:`~dynstack.bench.growth` — cost vs robot, levels and contacts;
* :mod:`~dynstack.bench.report` — docs/benchmarks.md and docs/img/bench_*.png.

BLAS is pinned to one thread (:func:`~dynstack.bench.common.pin_blas`).
"""

from dynstack.bench.run import main

__all__ = ["main"]
