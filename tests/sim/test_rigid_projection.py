"""The rigid-contact integrator's velocity projection (numba, no LAPACK) against the dense
formula computed with numpy: v⁺ = v − A⁻¹ J6ᵀ (J6 A⁻¹ J6ᵀ)⁺ J6 v."""

import numpy as np
import pytest

import dynstack
from dynstack.sim import RigidContactIntegrator
from dynstack.sim._projection_kernels import RANK_THRESHOLD, contact_consistent_velocity
from tests.shared_references import random_state

STATES = 4


def dense_projection(A, J6, v):
    """The A-metric projection of v on {J6 v = 0}, by numpy's solve and pseudo-inverse."""
    Ainv_Jt = np.linalg.solve(A, J6.T)
    return v - Ainv_Jt @ np.linalg.pinv(J6 @ Ainv_Jt, rcond=1e-12) @ (J6 @ v)


def projected(A, J6, v):
    out = np.full(v.shape, np.nan)
    assert contact_consistent_velocity(A, J6, v, RANK_THRESHOLD, out)
    return out


def contact_jacobian(robot, surfaces):
    return np.vstack([robot.jacobian(robot.surfaces[s].frame) for s in surfaces])


@pytest.mark.parametrize("name", ["talos", "g1", "romeo"])
def test_projection_matches_the_dense_formula(name):
    robot = dynstack.load_robot(name)
    rng = np.random.default_rng(7)
    feet = [s for s in robot.surfaces if s.endswith("sole") or "foot" in s][:2]
    assert len(feet) == 2, list(robot.surfaces)
    for _ in range(STATES):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        for surfaces in (feet[:1], feet):
            J6 = contact_jacobian(robot, surfaces)
            expected = dense_projection(robot.A, J6, v)
            actual = projected(robot.A, J6, v)
            scale = max(1.0, np.abs(expected).max())
            assert np.abs(actual - expected).max() <= 1e-10 * scale
            assert np.abs(J6 @ actual).max() <= 1e-10 * scale  # the contacts do not move


def test_redundant_and_absent_contact_rows():
    robot = dynstack.load_robot("talos")
    q, v = random_state(robot, np.random.default_rng(3))
    robot.update(q, v)
    J6 = contact_jacobian(robot, ["left_sole", "right_sole"])
    once = projected(robot.A, J6, v)
    # the left foot's rows twice: a singular J6 A⁻¹ J6ᵀ, the same projection
    twice = projected(robot.A, np.vstack([J6, J6[:6]]), v)
    assert np.abs(twice - once).max() <= 1e-10 * max(1.0, np.abs(once).max())
    # a velocity that already keeps the contacts is left as it is (idempotent)
    again = projected(robot.A, J6, once)
    assert np.abs(again - once).max() <= 1e-10 * max(1.0, np.abs(once).max())
    # no contact row: v itself (through L⁻ᵀ Lᵀ, to round-off)
    free = projected(robot.A, np.zeros((0, robot.nv)), v)
    assert np.abs(free - v).max() <= 1e-12 * max(1.0, np.abs(v).max())


def test_projection_is_the_inertia_metric_one():
    """v − v⁺ is A-orthogonal to every contact-consistent velocity (A⁻¹ J6ᵀ λ): the
    Euclidean projection would fail this."""
    robot = dynstack.load_robot("talos")
    q, v = random_state(robot, np.random.default_rng(5))
    robot.update(q, v)
    J6 = contact_jacobian(robot, ["left_sole"])
    out = projected(robot.A, J6, v)
    null = np.linalg.svd(J6)[2][J6.shape[0]:].T  # a basis of ker J6
    assert np.abs(null.T @ robot.A @ (v - out)).max() <= 1e-9 * max(1.0, np.abs(v).max())


def test_inertia_not_positive_definite_is_refused():
    robot = dynstack.load_robot("talos")
    robot.update(robot.q_ref, np.zeros(robot.nv))
    A = robot.A.copy()
    A[5, 5] = -1.0
    out = np.zeros(robot.nv)
    J6 = contact_jacobian(robot, ["left_sole"])
    assert not contact_consistent_velocity(A, J6, np.ones(robot.nv), RANK_THRESHOLD, out)
    assert not out.any()


def test_integrator_step_keeps_the_contacts():
    robot = dynstack.load_robot("talos")
    controller = dynstack.Controller(robot)
    for surface in ("left_sole", "right_sole"):
        controller.add_contact(dynstack.Contact.from_surface(robot, surface))
    q, v = random_state(robot, np.random.default_rng(11))
    qdd = np.random.default_rng(12).standard_normal(robot.nv)
    integrator = RigidContactIntegrator(robot, 1e-3)
    q_next, v_next = integrator.step(q, v, qdd, controller.contacts.values())
    robot.update(q_next, v_next)
    J6 = contact_jacobian(robot, ["left_sole", "right_sole"])
    assert np.abs(J6 @ v_next).max() <= 1e-10 * max(1.0, np.abs(v_next).max())
    expected = dense_projection(robot.A, J6, v + 1e-3 * qdd)
    assert np.abs(v_next - expected).max() <= 1e-10 * max(1.0, np.abs(expected).max())


def test_a_diverged_state_is_named_as_such():
    """A non-finite commanded q̈ (a run that diverged) is reported as a diverged state, not
    as the non-positive-definite inertia its NaN configuration would give."""
    robot = dynstack.load_robot("talos")
    integrator = RigidContactIntegrator(robot, dt=1e-3)
    qdd = np.zeros(robot.nv)
    qdd[8] = np.inf
    with pytest.raises(ValueError, match="not finite after the step: the run diverged"):
        integrator.step(robot.q_ref, np.zeros(robot.nv), qdd, [])


def test_a_diverged_velocity_is_named_when_the_inertia_breaks():
    """A finite but astronomical configuration (a diverged run) overflows the inertia:
    the error says the run diverged, with the velocity."""
    robot = dynstack.load_robot("talos")
    integrator = RigidContactIntegrator(robot, dt=1e-3)
    q = robot.q_ref.copy()
    q[:3] = 1e200  # the base far away: Pinocchio's inertia overflows
    v = np.zeros(robot.nv)
    v[0] = 1e205
    contacts = [dynstack.Contact.from_surface(robot, "left_sole")]
    with pytest.raises(ValueError, match="the run of talos diverged: the largest velocity is 1e"):
        integrator.project_on_contacts(q, v, contacts)
