"""The PlaCo virtual environment of the benchmark (``.venv-placo`` at the repository root).

PlaCo and dynstack cannot share a venv: the ``placo==0.10.2`` wheel bundles its own
Pinocchio 3 (``pin`` 3.8), dynstack uses Pinocchio 4; nor can PlaCo share TSID's venv
(``pin==3.4.0``). numba runs the integrator's projection, the kernel of dynstack's own
integrator, as in the TSID venv (:mod:`dynstack.bench.tsid_env`).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

from dynstack.bench.tsid_env import repo_root

PACKAGES = (
    "placo==0.10.2",
    "example-robot-data",
    "numba",  # the integrator's projection kernel (placo_runner.projection_kernels)
)
VENV_NAME = ".venv-placo"


def venv_python(root: Path | None = None) -> Path:
    return (root or repo_root()) / VENV_NAME / "bin" / "python"


def works(python: Path) -> bool:
    """True when ``python`` imports PlaCo, Pinocchio and numba."""
    if not python.exists():
        return False
    check = "import placo; import pinocchio; import numba"
    return (
        subprocess.run([str(python), "-c", check], capture_output=True, check=False).returncode == 0
    )


def ensure(create: bool = True, log=print) -> tuple[Path | None, str]:
    """The PlaCo venv's Python, made if missing (and ``create``); or (None, why not)."""
    root = repo_root()
    python = venv_python(root)
    if works(python):
        return python, "ok"
    if not create:
        return None, f"{VENV_NAME} is missing (run `dynstack bench` once to create it)"
    base = shutil.which("python3.11") or sys.executable
    log(f"creating {root / VENV_NAME} (PlaCo {PACKAGES[0]}), once ...")
    commands = [
        [base, "-m", "venv", str(root / VENV_NAME)],
        [str(python), "-m", "pip", "install", "--quiet", *PACKAGES],
    ]
    for command in commands:
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            tail = " ".join((result.stderr or result.stdout).strip().splitlines()[-3:])
            return None, f"could not create {VENV_NAME} ({' '.join(command[:4])} ...): {tail}"
    if not works(python):
        return None, f"{VENV_NAME} was created but PlaCo, Pinocchio or numba does not import"
    return python, "created"
