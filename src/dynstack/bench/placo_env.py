"""The PlaCo virtual environment of the benchmark (``.venv-placo`` at the repository root).

PlaCo and dynstack cannot share a venv: the ``placo==0.10.2`` wheel bundles its own
Pinocchio 3 (``pin`` 3.8), dynstack uses Pinocchio 4; nor can PlaCo share TSID's venv
(``pin==3.4.0``). numba runs the integrator's projection, the kernel of dynstack's own
integrator, as in the TSID venv (:mod:`dynstack.bench.tsid_env`).
"""

from __future__ import annotations

from pathlib import Path

from dynstack.bench.peer_venv import PeerVenv, repo_root

PACKAGES = (
    "placo==0.10.2",
    "example-robot-data",
    "numba",  # the integrator's projection kernel (placo_runner.projection_kernels)
)
VENV_NAME = ".venv-placo"
VENV = PeerVenv(VENV_NAME, "PlaCo", PACKAGES,
                "import placo; import pinocchio; import numba")


def venv_python(root: Path | None = None) -> Path:
    return VENV.python(root)


def works(python: Path) -> bool:
    """True when ``python`` imports PlaCo, Pinocchio and numba."""
    return VENV.works(python)


def ensure(create: bool = True, log=print) -> tuple[Path | None, str]:
    """The PlaCo venv's Python, made if missing (and ``create``); or (None, why not)."""
    return VENV.ensure(create, log)


__all__ = ["PACKAGES", "VENV", "VENV_NAME", "ensure", "repo_root", "venv_python", "works"]
