"""Section II-A: a fixed-base arm (ur5) without contact, one position task.

Every formulation meets J q̈ = a (a = ë* − J̇ q̇, eq. 3) exactly; they differ in how they
spend the redundancy, each by a closed form of Sec. II-A (``docs/formulations.md``):

* ``pinv`` (default, W = I) and ``hqp`` (last level τ = 0, eq. 20): eq. (7),
  τ = (J A⁻¹)⁺ (a + J A⁻¹ b), the least ‖τ‖;
* ``pinv`` with ``weighting="paper"`` (eq. 14's W = S A⁻¹ N Sᵀ = A⁻¹ here): eq. (8),
  τ = Jᵀ Λ (a + J A⁻¹ b), Λ = (J A⁻¹ Jᵀ)⁻¹, the least τᵀ A⁻¹ τ;
* ``red`` (last freedom min ‖u‖ = ‖B⁻¹ q̈‖): the least q̈ᵀ A q̈,
  q̈ = A⁻¹ Jᵀ Λ a, i.e. τ = Jᵀ Λ a + b;
* ``red`` and ``hqp`` (``minimize_torque=False``) with a last level ‖C⁻¹ τ‖ = 0
  (A = C Cᵀ, a user's task): eq. (8).

The closed forms are computed here from Pinocchio on a private Data (crba, rnea, the
frame Jacobian and classical acceleration), not from the Robot's cache nor the task.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack import Controller
from dynstack.tasks import SE3Task
from dynstack.tasks.base import Task, TaskRows

KP = 30.0
TOLERANCE = 1e-9
"""Agreement of every law with its closed form, relative to 1 + max |τ|."""


@pytest.fixture(scope="module")
def arm(robots):
    robot = robots("ur5")
    rng = np.random.default_rng(2)
    q = robot.q_ref + 0.2 * rng.standard_normal(robot.nq)
    v = 0.3 * rng.standard_normal(robot.nv)
    robot.update(q, v)
    frame = robot.frames["tool"]
    placement = robot.placement(frame)
    reference = pin.SE3(placement.rotation, placement.translation + np.array([0.05, -0.02, 0.03]))
    return robot, q, v, frame, reference


@pytest.fixture(scope="module")
def closed_forms(arm):
    """A, b, J, a from Pinocchio and the three laws of Sec. II-A on them."""
    robot, q, v, frame, reference = arm
    model = robot.model
    data = model.createData()
    A = pin.crba(model, data, q)
    A = np.triu(A) + np.triu(A, 1).T
    b = pin.rnea(model, data, q, v, np.zeros(model.nv))
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    frame_id = model.getFrameId(frame)
    J = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
    drift = pin.getFrameClassicalAcceleration(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED).linear
    kd = 2.0 * np.sqrt(KP)
    a = KP * (reference.translation - data.oMf[frame_id].translation) - kd * (J @ v) - drift
    A_inv = np.linalg.inv(A)
    Lambda = np.linalg.inv(J @ A_inv @ J.T)
    return {
        "A": A, "b": b, "J": J, "a": a,
        "eq7": np.linalg.pinv(J @ A_inv) @ (a + J @ A_inv @ b),
        "eq8": J.T @ Lambda @ (a + J @ A_inv @ b),
        "inertia": J.T @ Lambda @ a + b,
    }


class InertiaWeightedEffort(Task):
    """C⁻¹ τ = 0 with A = C Cᵀ: as a last level, the least τᵀ A⁻¹ τ (a user's task)."""

    def __init__(self, robot):
        super().__init__(robot, "inertia_weighted_effort")

    def compute(self, robot, contacts, t):
        C = np.linalg.cholesky(robot.A)
        zero = np.zeros(robot.na)
        return TaskRows(E_tau=np.linalg.solve(C, np.eye(robot.na)), lower=zero, upper=zero)


def run(arm, formulation, last_level=False, **options):
    robot, q, v, frame, reference = arm
    task = SE3Task(robot, frame, reference=reference, kp=KP, mask=(1, 1, 1, 0, 0, 0), name="tool")
    controller = Controller(robot, formulation=formulation, **options)
    controller.push_level("tool", task)
    if last_level:
        controller.push_level("inertia_weighted_effort", InertiaWeightedEffort(robot))
    return controller.step(q, v, 0.0)


CASES = [
    ("pinv", {}, False, "eq7"),
    ("hqp", {}, False, "eq7"),
    ("pinv", {"weighting": "paper"}, False, "eq8"),
    ("red", {}, False, "inertia"),
    ("red", {}, True, "eq8"),
    ("hqp", {"minimize_torque": False}, True, "eq8"),
]


@pytest.mark.parametrize(
    "formulation, options, last_level, law", CASES,
    ids=[f"{f}-{'-'.join(f'{k}={w}' for k, w in o.items()) or 'default'}"
         f"{'-last_level' if l else ''}-{law}" for f, o, l, law in CASES],
)
def test_fixed_base_law_is_its_closed_form(arm, closed_forms, formulation, options, last_level, law):
    robot = arm[0]
    assert not robot.has_free_flyer and robot.na == robot.nv
    command = run(arm, formulation, last_level, **options)
    J, a, A, b = (closed_forms[key] for key in ("J", "a", "A", "b"))
    scale = 1.0 + np.abs(closed_forms["eq8"]).max()
    assert np.abs(J @ command.qdd - a).max() <= TOLERANCE * (1.0 + np.abs(a).max())
    assert np.abs(A @ command.qdd + b - command.tau).max() <= TOLERANCE * scale
    assert np.abs(command.tau - closed_forms[law]).max() <= TOLERANCE * scale


def test_the_three_laws_differ_on_this_state(closed_forms):
    """Guard: the state makes the laws distinguishable, so each test above can fail."""
    scale = 1.0 + np.abs(closed_forms["eq8"]).max()
    laws = ("eq7", "eq8", "inertia")
    for i, first in enumerate(laws):
        for second in laws[i + 1:]:
            assert np.abs(closed_forms[first] - closed_forms[second]).max() > 1e-2 * scale


def test_weighting_is_validated():
    from dynstack.formulations import make_formulation

    with pytest.raises(ValueError, match="weighting must be one of"):
        make_formulation("pinv", weighting="inertia")
