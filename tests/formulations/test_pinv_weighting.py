"""PINV's torque metric on a floating base in double support, one task (Sec. II-B).

With the contacts eliminated (eq. 11-12), one task J1 q̈ = a1 reads X τ = r (eq. 13):

    X = J1 A⁻¹ N Sᵀ,   r = a1 + J1 A⁻¹ (N b + b_c),
    N = I − Jcᵀ Λc Jc A⁻¹,   Λc = (Jc A⁻¹ Jcᵀ)⁻¹,   b_c = −Jcᵀ Λc rhs_c,

with Jc the two soles' 6D Jacobians and rhs_c = −J̇c q̇ (eq. 10). ``weighting="identity"``
gives the least ‖τ‖, τ = X⁺ r; ``weighting="paper"`` eq. (14) with W = S A⁻¹ N Sᵀ, the
least τᵀ W τ with no component in ker W: τ = W⁺ Xᵀ (X W⁺ Xᵀ)⁺ r. Everything is computed
here from Pinocchio on a private Data.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynstack import Contact, Controller
from dynstack.formulations.pinv import torque_metric_basis
from dynstack.tasks import SE3Task

KP = 20.0
TOLERANCE = 1e-9
SOLES = ("left_sole", "right_sole")


def frame_quantities(model, data, frame_id):
    """(LWA Jacobian, LWA drift (classical linear, angular) at q̈ = 0, placement)."""
    J = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
    acceleration = pin.getFrameClassicalAcceleration(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
    return J, acceleration.vector.copy(), data.oMf[frame_id]


@pytest.fixture(scope="module")
def case(robots):
    robot = robots("talos")
    rng = np.random.default_rng(5)
    q = robot.q_ref.copy()
    q[7:] += 0.05 * rng.standard_normal(robot.na)
    v = 0.2 * rng.standard_normal(robot.nv)
    robot.update(q, v)
    contacts = [Contact.from_surface(robot, surface) for surface in SOLES]
    hand = robot.frames["right_hand"]
    placement = robot.placement(hand)
    reference = pin.SE3(placement.rotation, placement.translation + np.array([0.04, -0.03, 0.05]))

    model = robot.model
    data = model.createData()
    A = pin.crba(model, data, q)
    A = np.triu(A) + np.triu(A, 1).T
    b = pin.rnea(model, data, q, v, np.zeros(model.nv))
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    Jc, drift_c = [], []
    for contact in contacts:
        J, drift, _ = frame_quantities(model, data, model.getFrameId(contact.frame))
        Jc.append(J)
        drift_c.append(drift)
    Jc, rhs_c = np.vstack(Jc), -np.concatenate(drift_c)
    J, drift, current = frame_quantities(model, data, model.getFrameId(hand))
    J1 = J[:3]
    a1 = KP * (reference.translation - current.translation) - 2.0 * np.sqrt(KP) * (J1 @ v) - drift[:3]

    nv, na = robot.nv, robot.na
    S = np.eye(nv)[nv - na:]
    A_inv = np.linalg.inv(A)
    Lambda_c = np.linalg.inv(Jc @ A_inv @ Jc.T)
    N = np.eye(nv) - Jc.T @ Lambda_c @ Jc @ A_inv
    b_c = -Jc.T @ Lambda_c @ rhs_c
    X = J1 @ A_inv @ N @ S.T
    r = a1 + J1 @ A_inv @ (N @ b + b_c)
    W = S @ A_inv @ N @ S.T
    W_pinv = np.linalg.pinv(W, rcond=1e-10, hermitian=True)
    expected = {
        "identity": np.linalg.pinv(X) @ r,
        "paper": W_pinv @ X.T @ np.linalg.solve(X @ W_pinv @ X.T, r),
    }
    return robot, q, v, contacts, hand, reference, {"X": X, "r": r, "W": W, "A": A, "b": b,
                                                    "Jc": Jc, "tau": expected}


@pytest.mark.parametrize("weighting", ["identity", "paper"])
def test_one_task_in_double_support_is_the_closed_form(case, weighting):
    robot, q, v, contacts, hand, reference, forms = case
    controller = Controller(robot, formulation="pinv", weighting=weighting)
    for contact in contacts:
        controller.add_contact(contact)
    controller.push_level("hand", SE3Task(robot, hand, reference=reference, kp=KP,
                                          mask=(1, 1, 1, 0, 0, 0), name="hand"))
    command = controller.step(q, v, 0.0)
    expected = forms["tau"][weighting]
    scale = 1.0 + np.abs(expected).max()
    assert np.abs(forms["X"] @ command.tau - forms["r"]).max() <= TOLERANCE * (1 + np.abs(forms["r"]).max())
    assert np.abs(command.tau - expected).max() <= TOLERANCE * scale
    # the dynamics (9), with our sign of f: A q̈ + b = Sᵀ τ + Jcᵀ f6
    wrench = np.concatenate([command.wrenches[contact.name] for contact in contacts])
    torque = np.r_[np.zeros(6), command.tau]
    residual = forms["A"] @ command.qdd + forms["b"] - torque - forms["Jc"].T @ wrench
    assert np.abs(residual).max() <= 1e-8 * (1 + np.abs(forms["b"]).max())


def test_the_two_metrics_differ_and_paper_leaves_ker_w_alone(case):
    """Guard: the two closed forms differ on this state; W is singular (its kernel: the
    torques that only change the internal forces) and the paper's τ is in range(W)."""
    forms = case[-1]
    identity, paper = forms["tau"]["identity"], forms["tau"]["paper"]
    assert np.abs(identity - paper).max() > 1e-2 * (1 + np.abs(paper).max())
    eigenvalues, U = np.linalg.eigh(forms["W"])
    kernel = U[:, eigenvalues <= 1e-10 * eigenvalues[-1]]
    assert kernel.shape[1] > 0
    assert np.abs(kernel.T @ paper).max() <= 1e-9 * (1 + np.abs(paper).max())


def test_torque_metric_basis_whitens_the_completed_metric():
    """Tᵀ M T = I with M = W + ‖W‖ Π (Π the projector on ker W): ‖y‖² = τᵀ W τ on
    range(W), ‖W‖ ‖τ‖² on ker W; an all-zero W gives T = I."""
    rng = np.random.default_rng(7)
    n, rank = 8, 5
    R = rng.standard_normal((n, rank))
    W = R @ R.T
    T = torque_metric_basis(W, 1e-8)
    eigenvalues, U = np.linalg.eigh(W)
    kernel = U[:, :n - rank]
    M = W + eigenvalues[-1] * kernel @ kernel.T
    np.testing.assert_allclose(T.T @ M @ T, np.eye(n), atol=1e-10)
    y = rng.standard_normal(n)
    tau = T @ y
    range_part = tau - kernel @ (kernel.T @ tau)
    np.testing.assert_allclose(range_part @ W @ range_part + eigenvalues[-1] * np.sum((kernel.T @ tau) ** 2),
                               y @ y, rtol=1e-10)
    np.testing.assert_array_equal(torque_metric_basis(np.zeros((3, 3)), 1e-8), np.eye(3))


def test_on_a_full_stack_the_weighting_does_not_change_the_torques(robots):
    """Exp. A's 7-level stack ends with damping, which fixes q̈: the levels fix τ up to
    ker W, on which both metrics are Euclidean, so both weightings give one τ."""
    from formulation_cases import random_state, seven_level_controller

    robot = robots("talos")
    torques = {}
    for weighting in ("identity", "paper"):
        rng = np.random.default_rng(11)
        q, v = random_state(robot, rng)
        controller = seven_level_controller(robot, q, v, rng, formulation="pinv",
                                            drop_inequalities=True, weighting=weighting)
        torques[weighting] = controller.step(q, v, 0.0).tau
    scale = 1.0 + np.abs(torques["identity"]).max()
    assert np.abs(torques["identity"] - torques["paper"]).max() <= 1e-8 * scale
