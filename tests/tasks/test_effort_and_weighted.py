"""EffortRegularization rows and effect; Weighted rows."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import null_space
from shared_references import assert_close, standing_soles

from dynstack import Controller
from dynstack.tasks import (ComTask, EffortRegularization, ForceRegularization, PostureTask,
                            SE3Task, TorqueLimits, Weighted)



def test_effort_rows_are_the_torques_over_the_urdf_efforts(robot):
    rows = EffortRegularization(robot).compute(robot, {}, 0.0)
    assert rows.E_qdd is None and rows.E_f is None and rows.is_equality
    effort = np.asarray(robot.model.effortLimit[robot.nv - robot.na :], dtype=float)
    expected = np.diag(np.where(effort > 0, 1.0 / np.where(effort > 0, effort, 1.0), 0.0))
    assert_close(rows.E_tau, expected)
    assert_close(rows.lower, np.zeros(robot.na))


def _standing_step(robot, with_effort: bool):
    """One RED step standing on both feet, COM moved 3 cm to the left, posture below it
    (it fixes what is left of q̈): the internal forces between the feet are left free."""
    controller = Controller(robot, formulation="red")
    for contact in standing_soles(robot).values():
        controller.add_contact(contact)
    com = robot.com.copy()
    com[1] += 0.03
    controller.push_level("com", ComTask(robot, reference=com, kp=10.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=10.0, kd=5.0))
    if with_effort:
        controller.push_level("effort", EffortRegularization(robot))
    command = controller.step(robot.q_ref, np.zeros(robot.nv), 0.0)
    assert command.ok
    return controller, command


def _improvement_left(robot, controller, command) -> float:
    """How much Σ (τ/τmax)² could still drop by changing the internal forces alone (q̈ and
    the base dynamics fixed), computed from the dynamics: τ − J_aᵀ K ψ for ψ in the null
    space K of the base rows J_bᵀ, least squares in the torques over the efforts."""
    nv, na = robot.nv, robot.na
    J = np.vstack([contact.jacobian(robot) for contact in controller.contacts.values()])
    f = np.concatenate([command.forces[name].ravel() for name in controller.contacts])
    residual = robot.A @ command.qdd + robot.b - J.T @ f
    assert_close(residual, np.concatenate([np.zeros(nv - na), command.tau]), atol=1e-7,
                 what="the dynamics")
    weights = 1.0 / robot.effort_limit
    K = null_space(J[:, : nv - na].T)
    torques = weights * command.tau
    M = weights[:, None] * (J[:, nv - na :].T @ K)
    psi = np.linalg.lstsq(M, torques, rcond=None)[0]
    best = torques - M @ psi
    return float(torques @ torques - best @ best) / float(torques @ torques)


def test_effort_level_picks_the_least_normalized_torques(robot):
    controller, command = _standing_step(robot, with_effort=True)
    assert _improvement_left(robot, controller, command) < 1e-8
    free_controller, free = _standing_step(robot, with_effort=False)
    assert _improvement_left(robot, free_controller, free) > 1e-3  # the check can fail
    for a, b in zip(free.levels, command.levels):  # com and posture: unchanged
        assert a.name == b.name
        assert abs(a.norm - b.norm) <= 1e-7 * (1.0 + a.norm)
    assert_close(command.qdd, free.qdd, atol=1e-7, what="q̈, fixed by the posture")


def test_weighted_rows_are_the_task_rows_times_the_weight(robot):
    contacts = standing_soles(robot)
    hand = SE3Task(robot, robot.frames["right_hand"], kp=10.0)
    for task in (hand, TorqueLimits(robot), ForceRegularization(robot)):
        plain = task.compute(robot, contacts, 0.0)
        weighted = Weighted(robot, task, 3.0).compute(robot, contacts, 0.0)
        for block in ("E_qdd", "E_tau"):
            a, b = getattr(plain, block), getattr(weighted, block)
            assert (a is None) == (b is None)
            if a is not None:
                assert_close(b, 3.0 * a)
        if plain.E_f is not None:
            for name in plain.E_f:
                assert_close(weighted.E_f[name], 3.0 * plain.E_f[name])
        finite = np.isfinite(plain.lower)
        assert_close(weighted.lower[finite], 3.0 * plain.lower[finite])
    weighted_hand = Weighted(robot, hand, 3.0)
    assert weighted_hand.name == hand.name and weighted_hand.frames == hand.frames
    assert_close(weighted_hand.error(robot, 0.0), hand.error(robot, 0.0))
    with pytest.raises(ValueError, match="weight"):
        Weighted(robot, hand, 0.0)
