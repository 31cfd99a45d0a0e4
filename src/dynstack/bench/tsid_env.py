"""The TSID virtual environment of the benchmark (``.venv-tsid`` at the repository root).

TSID and dynstack cannot share a venv: the TSID wheel that installs and runs here,
``tsid==1.7.1``, is built against Pinocchio 3 (``pin==3.4.0``), dynstack uses
Pinocchio 4; and it needs the older ``cmeel-urdfdom<5`` and ``cmeel-tinyxml2<11``. numba
runs the integrator's projection, the kernel of dynstack's own integrator.
That wheel lacks ``tsid/__init__.py``: import it as ``from tsid import tsid_pywrap as
tsid``. (tsid 1.10.0 builds from source against pin 4 and aborts in RobotWrapper.)
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

PACKAGES = (
    "tsid==1.7.1",
    "pin==3.4.0",
    "cmeel-urdfdom<5",
    "cmeel-tinyxml2<11",
    "example-robot-data",
    "numba",  # the integrator's projection kernel (tsid_runner.projection_kernels)
)
VENV_NAME = ".venv-tsid"


def repo_root() -> Path:
    """The repository root (the folder holding pyproject.toml above this file), else cwd."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "pyproject.toml").is_file():
            return parent
    return Path.cwd()


def venv_python(root: Path | None = None) -> Path:
    return (root or repo_root()) / VENV_NAME / "bin" / "python"


def works(python: Path) -> bool:
    """True when ``python`` imports TSID, Pinocchio and numba."""
    if not python.exists():
        return False
    check = "from tsid import tsid_pywrap; import pinocchio; import numba"
    return (
        subprocess.run([str(python), "-c", check], capture_output=True, check=False).returncode == 0
    )


def ensure(create: bool = True, log=print) -> tuple[Path | None, str]:
    """The TSID venv's Python, made if missing (and ``create``); or (None, why not)."""
    root = repo_root()
    python = venv_python(root)
    if works(python):
        return python, "ok"
    if not create:
        return None, f"{VENV_NAME} is missing (run `dynstack bench` once to create it)"
    base = shutil.which("python3.11") or sys.executable
    log(f"creating {root / VENV_NAME} (TSID {PACKAGES[0]}), once ...")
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
        return None, f"{VENV_NAME} was created but TSID, Pinocchio or numba does not import"
    return python, "created"
