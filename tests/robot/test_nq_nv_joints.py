"""Joints with nq != nv (a continuous wheel, a spherical joint) in the Robot: limits in
velocity order, the update against Pinocchio and finite differences on the manifold, the
normalisation of their unit coordinates, and a URDF with a continuous joint."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from urdf_samples import FEET, biped_urdf, random_state, wheel_and_ball_model

from dynstack.robot import QUATERNION_NORM_TOLERANCE, Robot, load_robot
from dynstack.robot.joints import unit_norm_slices


def make_robot(free_flyer: bool = False) -> Robot:
    model = wheel_and_ball_model(free_flyer)
    return Robot("wheel_and_ball", model, pin.neutral(model), {"tool": "tip"}, {})


def test_sizes_and_limits_in_velocity_order():
    robot = make_robot()
    assert (robot.nq, robot.nv, robot.na) == (7, 5, 5)
    assert robot.actuated_joint_names == ["wheel", "ball", "ball", "ball", "elbow"]
    np.testing.assert_array_equal(robot.lower_position_limit, [-np.inf] * 4 + [-1.5])
    np.testing.assert_array_equal(robot.upper_position_limit, [np.inf] * 4 + [2.0])
    np.testing.assert_array_equal(robot.velocity_limit, np.full(5, 5.0))
    assert robot.source is None and robot.urdf_path is None and robot.package_dirs == []


@pytest.mark.parametrize("free_flyer", [False, True])
def test_update_matches_pinocchio_and_finite_differences_on_the_manifold(free_flyer):
    robot = make_robot(free_flyer)
    model = robot.model
    q, v = random_state(model, 11)
    robot.update(q, v)
    data = model.createData()
    np.testing.assert_allclose(robot.A, pin.crba(model, data, q), atol=1e-12)
    np.testing.assert_allclose(robot.b, pin.rnea(model, data, q, v, np.zeros(model.nv)),
                               atol=1e-10)

    def tip_and_com(point):
        pin.framesForwardKinematics(model, data, point)
        return (data.oMf[model.getFrameId("tip")].translation.copy(),
                pin.centerOfMass(model, data, point))

    h = 1e-6
    for i in range(model.nv):
        step = np.zeros(model.nv)
        step[i] = h
        (tip_plus, com_plus), (tip_minus, com_minus) = (
            tip_and_com(pin.integrate(model, q, sign * step)) for sign in (1, -1))
        np.testing.assert_allclose(robot.jacobian("tip")[:3, i], (tip_plus - tip_minus) / (2 * h),
                                   atol=1e-6)
        np.testing.assert_allclose(robot.J_com[:, i], (com_plus - com_minus) / (2 * h), atol=1e-6)
    # q(t) = q ⊕ v t has zero acceleration: its tip's second derivative is the drift
    h = 1e-4
    tips = [tip_and_com(pin.integrate(model, q, v * s))[0] for s in (-h, 0.0, h)]
    np.testing.assert_allclose(robot.drift("tip")[:3], (tips[0] - 2 * tips[1] + tips[2]) / h**2,
                               rtol=1e-4, atol=1e-4)


def test_unit_coordinates_are_normalised_within_the_tolerance_and_refused_beyond():
    robot = make_robot(free_flyer=True)
    slices = {name: (start, stop) for name, start, stop in unit_norm_slices(robot.model, 2)}
    assert slices == {"wheel": (7, 9), "ball": (9, 13)}
    q, v = random_state(robot.model, 12)
    scaled = q.copy()
    scaled[7:9] *= 1 + 0.5 * QUATERNION_NORM_TOLERANCE
    scaled[9:13] *= 1 - 0.5 * QUATERNION_NORM_TOLERANCE
    robot.update(scaled, v)
    np.testing.assert_allclose(robot.q, pin.normalize(robot.model, scaled), atol=1e-15)
    np.testing.assert_allclose(robot.q, q, atol=1e-12)
    before = robot.q
    for start, stop, joint in ((7, 9, "wheel"), (9, 13, "ball")):
        bad = q.copy()
        bad[start:stop] *= 1.01
        with pytest.raises(ValueError, match=f"unit coordinates of joint '{joint}'"):
            robot.update(bad, v)
        assert robot.q is before


def test_a_urdf_with_continuous_knees_loads_stands_and_has_unbounded_knees(tmp_path):
    path = tmp_path / "wheely.urdf"
    path.write_text(biped_urdf(knee_kind="continuous"))
    robot = load_robot(path, frames=FEET)
    assert (robot.nq, robot.nv) == (15, 12)
    model = robot.model
    for side in ("l", "r"):
        knee = model.joints[model.getJointId(f"{side}_knee")]
        assert knee.shortname().startswith("JointModelRUB") or "Unbounded" in knee.shortname()
        np.testing.assert_array_equal(robot.q_ref[knee.idx_q:knee.idx_q + 2], [1.0, 0.0])
        dof = knee.idx_v - 6
        assert robot.lower_position_limit[dof] == -np.inf
        assert robot.upper_position_limit[dof] == np.inf
        assert robot.velocity_limit[dof] == 10.0
    data = model.createData()
    pin.framesForwardKinematics(model, data, robot.q_ref)
    for role in FEET.values():
        np.testing.assert_allclose(data.oMf[model.getFrameId(role)].rotation, np.eye(3),
                                   atol=1e-12)


def test_a_composite_joint_is_refused_by_name():
    model = pin.Model()
    composite = pin.JointModelComposite(pin.JointModelRX())
    composite.addJoint(pin.JointModelRY())
    joint = model.addJoint(0, composite, pin.SE3.Identity(), "gimbal")
    model.appendBodyToJoint(joint, pin.Inertia.FromBox(1.0, 0.1, 0.1, 0.1), pin.SE3.Identity())
    with pytest.raises(ValueError, match=r"gimbal has unsupported joints: gimbal \(JointModelComposite"):
        Robot("gimbal", model, pin.neutral(model), {}, {})
