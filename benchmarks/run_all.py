"""The whole benchmark suite, as `make bench` runs it: `dynstack bench --docs --json out/bench.json`.

BLAS is pinned to one thread here, before numpy is imported (the bench also pins it at
run time with threadpoolctl and prints "BLAS threads: 1").

    python benchmarks/run_all.py [--quick] [--json FILE] [--docs]   (default: --docs --json out/bench.json)
"""

import os
import sys

for _variable in (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMBA_NUM_THREADS",
):
    os.environ[_variable] = "1"

from dynstack.cli import main

if __name__ == "__main__":
    arguments = sys.argv[1:] or ["--docs", "--json", "out/bench.json"]
    sys.exit(main(["bench", *arguments]))
