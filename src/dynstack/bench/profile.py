"""Where the time of a control cycle goes: a py-spy profile of ``Controller.step``.

``python -m dynstack.bench.profile FORMULATION SOLVER CYCLES`` is the profiled program:
it records the states of CYCLES cycles of the waist scenario (untimed), then replays
``Controller.step`` on them three times. :func:`profile` runs it under ``py-spy record``
(raw, 500 Hz; py-spy must be installed: ``pip install py-spy``) and splits the samples
that fall inside ``Controller.step`` into the phases of the cycle.
"""

from __future__ import annotations

import collections
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

TARGET_MARK = "profile.py"
PHASES = (  # (phase, pattern on the frames under Controller.step), first match wins
    ("solver (HQP call)", r"^(Formulation|PseudoInverse\w*|\w+)\.solve \("),
    ("Robot.update (Pinocchio)", r"^Robot\.update \("),
    ("levels, solve and decoding in one call (RED, active_set)", r"^SolvedCycle\.run \("),
    ("the stack's plan: is it still valid, or made again", r"^(StackPlan\.fits|StackPlan\.__init__|plan_key) \("),
    ("frames (numba on Pinocchio's joint data)", r"^Robot\.frame_batch \("),
    ("task rows (Task.write_rows, Task.compute)", r"^StackPlan\.write_task_rows \("),
    ("levels: maps (B, V, K), projection, stacking", r"^\w+\.build_levels \("),
    ("contact set", r"^ContactSet\.update \("),
    ("wrenches, CoPs, ZMP", r"^ContactSet\.diagnostics \("),
    ("level reports (violations)", r"^StackedProblem\.violations \("),
    ("decode", r"\.decode \("),
)


def _target(formulation: str, solver: str, cycles: int) -> None:
    from dynstack.bench.common import pin_blas

    pin_blas()
    from dynstack.scenarios import make

    scenario = make("waist", formulation=formulation, solver=solver)
    controller = scenario.controller
    q, v = scenario.q0.copy(), scenario.v0.copy()
    states = []
    for i in range(cycles):
        scenario.on_cycle(i * scenario.dt)
        command = controller.step(q, v, i * scenario.dt)
        states.append((i * scenario.dt, q.copy(), v.copy()))
        q, v = scenario.integrator.step(q, v, command.qdd, controller.contacts.values())
    for _ in range(3):
        _replay(controller, states)


def _replay(controller, states):
    for t, q, v in states:
        controller.step(q, v, t)


def py_spy() -> str | None:
    candidate = Path(sys.executable).with_name("py-spy")
    return str(candidate) if candidate.exists() else shutil.which("py-spy")


def profile(formulation: str = "red", solver: str = "active_set", cycles: int = 300) -> dict:
    """Share of the samples inside ``Controller.step`` per phase (py-spy), or a reason."""
    spy = py_spy()
    if spy is None:
        return {"ran": False, "reason": "py-spy is not installed (pip install py-spy)"}
    with tempfile.TemporaryDirectory() as folder:
        raw = Path(folder) / "profile.txt"
        command = [
            spy,
            "record",
            "-r",
            "500",
            "-f",
            "raw",
            "-o",
            str(raw),
            "--",
            sys.executable,
            "-m",
            "dynstack.bench.profile",
            formulation,
            solver,
            str(cycles),
        ]
        result = subprocess.run(command, capture_output=True, text=True, check=False)
        if result.returncode != 0 or not raw.exists():
            return {"ran": False, "reason": f"py-spy failed: {result.stderr.strip()[-300:]}"}
        lines = raw.read_text().splitlines()
    counts: collections.Counter = collections.Counter()
    total = 0
    for line in lines:
        stack, _, n = line.rpartition(" ")
        frames = stack.split(";")
        if not any(f.startswith("_replay (") for f in frames):
            continue
        inside = [i for i, f in enumerate(frames) if f.startswith("Controller.step (")]
        if not inside:
            continue
        total += int(n)
        below = frames[inside[0] + 1 :]
        phase = "the rest of Controller.step"
        for name, pattern in PHASES:
            if any(re.search(pattern, f) for f in below[:3]):
                phase = name
                break
        counts[phase] += int(n)
    shares = {k: v / total for k, v in counts.most_common()} if total else {}
    return {
        "ran": bool(total),
        "formulation": formulation,
        "solver": solver,
        "samples": total,
        "shares": shares,
        "tool": "py-spy record -r 500 (raw)",
    }


if __name__ == "__main__":
    _target(sys.argv[1], sys.argv[2], int(sys.argv[3]))
