"""What the peers' runners of the benchmark (TSID, PlaCo) share: a placement from its
JSON entry, the placement error, and dynstack's rigid-contact integrator on the peer's
own Pinocchio. A standalone module of the peers' venvs: it imports nothing of dynstack
but the projection kernel, loaded by path (``sim/_projection_kernels.py`` and the one
module it imports); the runners import it by its folder.
"""

import importlib.util
import os
import sys
import types
from pathlib import Path

import numpy as np
import pinocchio as pin


def se3(entry):
    return pin.SE3(np.array(entry["rotation"], dtype=float), np.array(entry["translation"], float))


def placement_error(reference, placement):
    return np.concatenate(
        (
            reference.translation - placement.translation,
            pin.log3(reference.rotation @ placement.rotation.T),
        )
    )


def projection_kernels():
    """dynstack's ``sim/_projection_kernels.py``, loaded by path with the one dynstack
    module it imports (``_linalg_kernels``: ``dynstack`` is registered as a bare package
    of that folder, its ``__init__`` not run), its numba cache in this venv (not the one
    of dynstack's venv, next to the file)."""
    os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(sys.executable).parents[1] / "numba-cache"))
    root = Path(__file__).resolve().parents[1]
    if "dynstack" not in sys.modules:
        package = types.ModuleType("dynstack")
        package.__path__ = [str(root)]
        sys.modules["dynstack"] = package
    path = root / "sim" / "_projection_kernels.py"
    spec = importlib.util.spec_from_file_location("dynstack_projection_kernels", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # numba's cache imports the module back by name
    spec.loader.exec_module(module)
    return module


class Integrator:
    """dynstack's RigidContactIntegrator, on Pinocchio 3 (same equations, same kernel)."""

    def __init__(self, model, frames, dt):
        self.model, self.data, self.dt = model, model.createData(), dt
        self.frame_ids = [model.getFrameId(f) for f in frames]
        self.kernels = projection_kernels()

    def step(self, q, v, qdd):
        dt, model, data = self.dt, self.model, self.data
        v_next = v + dt * qdd
        q_next = pin.integrate(model, q, dt * (v + 0.5 * dt * qdd))
        pin.computeJointJacobians(model, data, q_next)
        pin.updateFramePlacements(model, data)
        A = pin.crba(model, data, q_next)
        A = np.triu(A) + np.triu(A, 1).T
        J6 = np.vstack(
            [pin.getFrameJacobian(model, data, i, pin.LOCAL_WORLD_ALIGNED) for i in self.frame_ids]
        )
        projected = np.empty(model.nv)
        if not self.kernels.contact_consistent_velocity(A, J6, v_next,
                                                        self.kernels.RANK_THRESHOLD, projected):
            raise SystemExit("the inertia is not positive definite")
        return q_next, projected
