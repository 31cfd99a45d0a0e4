"""The PlaCo virtual environment of the benchmark (``.venv-placo`` at the repository root).

PlaCo and dynstack cannot share a venv: the ``placo==0.10.2`` wheel bundles its own
Pinocchio 3 (``pin`` 3.8), dynstack uses Pinocchio 4; nor can PlaCo share TSID's venv
(``pin==3.4.0``). numba runs the integrator's projection, the kernel of dynstack's own
integrator, as in the TSID venv (:mod:`dynstack.bench.tsid_env`).
"""

from __future__ import annotations

from dynstack.bench.peer_venv import PeerVenv

PACKAGES = (
    "placo==0.10.2",
    "example-robot-data",
    "numba",  # the integrator's projection kernel (peer_common.projection_kernels)
)
VENV_NAME = ".venv-placo"
VENV = PeerVenv(VENV_NAME, "PlaCo", PACKAGES,
                "import placo; import pinocchio; import numba")

