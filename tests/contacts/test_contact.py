"""Contact: X, Jacobian, motion rows, force rows, CoP and ZMP."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from contact_references import frame_placement, frame_velocity
from shared_references import assert_close, random_state

from dynstack.contacts import INNER_PYRAMID_FACTOR, Contact, zmp

SOLES = ("left_sole", "right_sole")


def test_X_transpose_is_the_wrench_sum(robot):
    rng = np.random.default_rng(11)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    contact = Contact.from_surface(robot, "left_hand")
    placement = frame_placement(robot, q, contact.frame)
    offsets = contact.points @ placement.rotation.T
    forces = rng.standard_normal((contact.n_points, 3))
    expected = np.concatenate((forces.sum(axis=0), np.cross(offsets, forces).sum(axis=0)))
    assert_close(contact.X(robot).T @ forces.ravel(), expected, what="Xᵀ f")
    assert_close(contact.wrench(robot, forces.ravel()), expected, what="wrench")
    assert_close(contact.point_positions(robot), placement.translation + offsets, what="points")


def test_jacobian_is_the_derivative_of_the_point_positions(robot):
    rng = np.random.default_rng(12)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    contact = Contact.from_surface(robot, "right_sole")

    def points(qq):
        placement = frame_placement(robot, qq, contact.frame)
        return (placement.translation + contact.points @ placement.rotation.T).ravel()

    step = 1e-5
    columns = [
        (
            points(pin.integrate(robot.model, q, step * e))
            - points(pin.integrate(robot.model, q, -step * e))
        )
        / (2 * step)
        for e in np.eye(robot.nv)
    ]
    assert_close(contact.jacobian(robot), np.array(columns).T, what="X J6")


def test_motion_rows_drift_and_corrector(robot):
    rng = np.random.default_rng(13)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    frame = robot.surfaces["left_sole"].frame
    reference = frame_placement(robot, q, frame)
    contact = Contact.from_surface(robot, "left_sole")
    assert_close(contact.error(robot), np.zeros(6), what="error right after the contact is made")
    J6, rhs = contact.motion_rows(robot)
    step = 1e-5
    derivative = (
        frame_velocity(robot, pin.integrate(robot.model, q, step * v), v, frame)
        - frame_velocity(robot, pin.integrate(robot.model, q, -step * v), v, frame)
    ) / (2 * step)
    assert_close(rhs, -derivative, what="J6 q̈ = −J̇6 q̇")
    assert_close(J6 @ v, frame_velocity(robot, q, v, frame), what="J6 v = v6")

    drifted = pin.SE3(
        pin.exp3(np.array([0.01, -0.02, 0.03])) @ reference.rotation,
        reference.translation + [0.01, 0.0, -0.005],
    )
    corrected = Contact.from_surface(robot, "left_sole", kp=30.0, kd=4.0, reference=drifted)
    _, rhs_corrected = corrected.motion_rows(robot)
    error = np.concatenate(
        (
            drifted.translation - reference.translation,
            pin.log3(drifted.rotation @ reference.rotation.T),
        )
    )
    expected = rhs + 30.0 * error - 4.0 * frame_velocity(robot, q, v, frame)
    assert_close(rhs_corrected, expected, what="PD corrector")


def test_force_inequality_normal_and_friction_pyramid():
    contact = Contact(
        "c", "frame", [[0, 0, 0], [1, 0, 0]], mu=0.5, normal=(0, 0, 2), f_min=3.0, friction=True
    )
    C, lower = contact.force_inequality()
    assert C.shape == (10, 6) and lower.shape == (10,)
    assert_close(contact.normal, [0, 0, 1])
    inside = np.array([0.1, -0.1, 10.0, 0.0, 0.0, 5.0])
    assert (C @ inside >= lower).all()
    too_light = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 5.0])
    assert not (C @ too_light >= lower).all()
    tangent = contact.tangents[0]
    sliding = np.concatenate(
        (10.0 * contact.normal + 1.01 * 0.5 * INNER_PYRAMID_FACTOR * 10.0 * tangent, inside[3:])
    )
    assert not (C @ sliding >= lower).all()
    rng = np.random.default_rng(14)
    for force in rng.standard_normal((2000, 3)) * [3, 3, 1] + [0, 0, 5]:
        if (C[:5, :3] @ force >= lower[:5]).all():
            assert np.linalg.norm(force[:2]) <= 0.5 * force[2] + 1e-12, (
                "the pyramid is inside the cone"
            )
    plain, plain_lower = Contact(
        "c", "frame", [[0, 0, 0]], normal=(1, 0, 0), f_min=1.0, friction=False
    ).force_inequality()
    assert_close(plain, [[1, 0, 0]])
    default, _ = Contact("c", "frame", [[0, 0, 0], [1, 0, 0]]).force_inequality()
    assert default.shape == (10, 6)  # the friction pyramid unless friction=False
    assert_close(plain_lower, [1.0])


def test_cop_and_zmp_closed_forms(robot):
    robot.update(robot.q_ref, np.zeros(robot.nv))
    contacts = {name: Contact.from_surface(robot, name) for name in SOLES}
    left, right = contacts["left_sole"], contacts["right_sole"]
    equal = np.tile([0.0, 0.0, 100.0], left.n_points)
    left_centre = left.point_positions(robot).mean(axis=0)
    right_centre = right.point_positions(robot).mean(axis=0)
    assert_close(left.cop(robot, equal), left_centre, what="symmetric forces: centre")
    corner = np.zeros(left.n_forces)
    corner[2] = 50.0
    assert_close(left.cop(robot, corner), left.point_positions(robot)[0], what="one loaded corner")
    assert np.isnan(left.cop(robot, np.zeros(left.n_forces))).all()
    midpoint = 0.5 * (left_centre + right_centre)
    assert_close(
        zmp(robot, contacts, {"left_sole": equal, "right_sole": equal})[:2],
        midpoint[:2],
        what="ZMP mid",
    )

    rng = np.random.default_rng(15)
    forces = rng.uniform(0.0, 1.0, (left.n_points + right.n_points, 3)) * [20, 20, 100]
    point = zmp(robot, list(contacts.values()), forces.ravel())
    positions = np.vstack((left.point_positions(robot), right.point_positions(robot)))
    moment = np.cross(positions - point, forces).sum(axis=0)
    assert abs(point[2]) < 1e-12
    assert_close(moment[:2], [0.0, 0.0], what="no horizontal moment about the ZMP")
    pressure_centre = forces[:, 2] @ positions / forces[:, 2].sum()
    assert_close(point[:2], pressure_centre[:2], what="feet on z = 0: ZMP = pressure centre")
    raised = zmp(robot, contacts, forces.ravel(), ground_height=0.3)
    moment = np.cross(positions - raised, forces).sum(axis=0)
    assert_close(moment[:2], [0.0, 0.0], what="ZMP on a raised plane")
    with pytest.raises(ValueError, match="forces"):
        zmp(robot, contacts, np.zeros(5))


def test_validation_of_the_constructor(robot):
    points = [[0.0, 0.0, 0.0]]
    for kwargs, argname in [
        ({"points": np.zeros((2, 2))}, "points"),
        ({"points": np.zeros((0, 3))}, "points"),
        ({"points": [[0.0, np.nan, 0.0]]}, "points"),
        ({"mu": 0.0}, "mu"),
        ({"mu": -0.3}, "mu"),
        ({"normal": (0.0, 0.0, 0.0)}, "normal"),
        ({"normal": (0.0, np.inf, 1.0)}, "normal"),
        ({"kp": -1.0}, "kp"),
        ({"kd": -1.0}, "kd"),
        ({"f_min": -1.0}, "f_min"),
    ]:
        arguments = {"points": points, **kwargs}
        with pytest.raises(ValueError, match=argname):
            Contact("c", "frame", **arguments)
    frame = robot.surfaces["left_sole"].frame
    misspelt = frame.replace("sole", "sol")
    with pytest.raises(ValueError, match=frame):
        Contact("c", misspelt, points).set_reference(robot)
    with pytest.raises(ValueError, match="surface_name"):
        Contact.from_surface(robot, "left_foot_plate")


def test_from_surface_uses_the_world_normal(robot):
    rng = np.random.default_rng(16)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    surface = robot.surfaces["right_hand"]
    contact = Contact.from_surface(robot, "right_hand", mu=0.4, name="hand")
    rotation = frame_placement(robot, q, surface.frame).rotation
    assert contact.name == "hand" and contact.mu == 0.4 and contact.frame == surface.frame
    assert_close(contact.normal, rotation @ surface.normal_in_frame, what="world normal")
    assert_close(contact.points, surface.points)
    assert contact.n_forces == 3 * len(surface.points)


def test_force_rows_follow_their_parameters():
    contact = Contact("c", "frame", [[0.0, 0.0, 0.0]], mu=0.5, friction=True)
    rows, _ = contact.force_inequality()
    contact.mu = 1.0
    wider, _ = contact.force_inequality()
    assert_close(
        wider[1],
        [0.0, 0.0, 0.0] + (1.0 * INNER_PYRAMID_FACTOR) * contact.normal - contact.tangents[0],
    )
    assert not np.allclose(rows, wider)
    contact.f_min = 2.0
    contact.friction = False
    C, lower = contact.force_inequality()
    assert C.shape == (1, 3) and lower[0] == 2.0
    contact.normal = (1.0, 0.0, 1.0)
    assert_close(contact.force_inequality()[0], [np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)])
    assert abs(contact.tangents @ contact.normal).max() < 1e-12
    with pytest.raises(ValueError, match="mu"):
        contact.mu = -1.0
    with pytest.raises(ValueError, match="f_min"):
        contact.f_min = np.nan
