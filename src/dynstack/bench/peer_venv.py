"""The virtual environment of a peer of the benchmark (TSID, PlaCo): its own venv at the
repository root, for a peer whose wheels pin another Pinocchio than dynstack's."""

from __future__ import annotations

import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path


def repo_root() -> Path:
    """The repository root (the folder holding pyproject.toml above this file), else cwd."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "pyproject.toml").is_file():
            return parent
    return Path.cwd()


@dataclass(frozen=True)
class PeerVenv:
    """A peer's venv: its folder ``name`` at the repository root, the ``packages`` pip
    installs into it (the peer's pinned wheel first) and the ``check`` statement that must
    import there."""

    name: str
    peer: str
    packages: tuple[str, ...]
    check: str

    def python(self, root: Path | None = None) -> Path:
        return (root or repo_root()) / self.name / "bin" / "python"

    def works(self, python: Path) -> bool:
        """True when ``python`` runs the check (imports the peer, Pinocchio and numba)."""
        if not python.exists():
            return False
        command = [str(python), "-c", self.check]
        return subprocess.run(command, capture_output=True, check=False).returncode == 0

    def ensure(self, create: bool = True, log=print) -> tuple[Path | None, str]:
        """The venv's Python, made if missing (and ``create``, with python3.11); or (None,
        why not)."""
        root = repo_root()
        python = self.python(root)
        if self.works(python):
            return python, "ok"
        if not create:
            return None, f"{self.name} is missing (run `dynstack bench` once to create it)"
        base = shutil.which("python3.11") or sys.executable
        log(f"creating {root / self.name} ({self.peer} {self.packages[0]}), once ...")
        commands = [
            [base, "-m", "venv", str(root / self.name)],
            [str(python), "-m", "pip", "install", "--quiet", *self.packages],
        ]
        for command in commands:
            result = subprocess.run(command, capture_output=True, text=True, check=False)
            if result.returncode != 0:
                tail = " ".join((result.stderr or result.stdout).strip().splitlines()[-3:])
                return None, f"could not create {self.name} ({' '.join(command[:4])} ...): {tail}"
        if not self.works(python):
            return None, (f"{self.name} was created but {self.peer}, Pinocchio or numba does "
                          "not import")
        return python, "created"
