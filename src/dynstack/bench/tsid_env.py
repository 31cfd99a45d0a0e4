"""The TSID virtual environment of the benchmark (``.venv-tsid`` at the repository root).

TSID and dynstack cannot share a venv: the TSID wheel that installs and runs here,
``tsid==1.7.1``, is built against Pinocchio 3 (``pin==3.4.0``), dynstack uses
Pinocchio 4; and it needs the older ``cmeel-urdfdom<5`` and ``cmeel-tinyxml2<11``. numba
runs the integrator's projection, the kernel of dynstack's own integrator.
That wheel lacks ``tsid/__init__.py``: import it as ``from tsid import tsid_pywrap as
tsid``. (tsid 1.10.0 builds from source against pin 4 and aborts in RobotWrapper.)
"""

from __future__ import annotations

from dynstack.bench.peer_venv import PeerVenv

PACKAGES = (
    "tsid==1.7.1",
    "pin==3.4.0",
    "cmeel-urdfdom<5",
    "cmeel-tinyxml2<11",
    "example-robot-data",
    "numba",  # the integrator's projection kernel (peer_common.projection_kernels)
)
VENV_NAME = ".venv-tsid"
VENV = PeerVenv(VENV_NAME, "TSID", PACKAGES,
                "from tsid import tsid_pywrap; import pinocchio; import numba")

