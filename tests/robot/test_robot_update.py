"""Robot.update against Pinocchio's own algorithms and against finite differences."""

import numpy as np
import pinocchio as pin
import pytest

from robot_test_states import random_state

from dynstack.robot import QUATERNION_NORM_TOLERANCE, load_robot
from dynstack.robot import model as model_module

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ROLES = ("left_foot", "right_foot", "left_hand", "right_hand", "waist", "head")


def _frames_in_use(robot):
    return [robot.frames[role] for role in ROLES if role in robot.frames]


@pytest.mark.parametrize("name", ["talos", "g1", "romeo", "ur5"])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("by_pinocchio", [False, True])
def test_update_matches_independent_pinocchio_algorithms(robots, name, seed, by_pinocchio):
    """With the joint views (the COM drift and the frames from data.a_gf, no
    forwardKinematics) and without (``by_pinocchio``: forwardKinematics, Pinocchio's COM
    and frame functions)."""
    robot = robots(name)
    q, v = random_state(robot, np.random.default_rng(seed))
    views = robot._joint_views
    robot._joint_views = None if by_pinocchio else views
    try:
        robot.update(q, v)
        _check_update(robot, q, v)
    finally:
        robot._joint_views = views


def _check_update(robot, q, v):
    model, reference = robot.model, robot.model.createData()

    inertia = pin.crba(model, reference, q)
    inertia = np.triu(inertia) + np.triu(inertia, 1).T
    np.testing.assert_allclose(robot.A, inertia, atol=1e-10)
    np.testing.assert_array_equal(robot.A, robot.A.T)
    # b by RNEA at q̈ = 0, an independent route to what update computes with nonLinearEffects
    np.testing.assert_allclose(robot.b, pin.rnea(model, reference, q, v, np.zeros(robot.nv)),
                               atol=1e-9)

    com = pin.centerOfMass(model, reference, q, v, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.com, com, atol=1e-12)
    np.testing.assert_allclose(robot.com_velocity, reference.vcom[0], atol=1e-12)
    np.testing.assert_allclose(robot.com_drift, reference.acom[0], atol=1e-10)
    np.testing.assert_allclose(robot.J_com, pin.jacobianCenterOfMass(model, reference, q),
                               atol=1e-12)

    pin.computeJointJacobians(model, reference, q)
    pin.forwardKinematics(model, reference, q, v, np.zeros(robot.nv))
    pin.updateFramePlacements(model, reference)
    for frame in _frames_in_use(robot):
        frame_id = model.getFrameId(frame)
        np.testing.assert_allclose(robot.placement(frame).homogeneous,
                                   reference.oMf[frame_id].homogeneous, atol=1e-12)
        np.testing.assert_allclose(robot.jacobian(frame),
                                   pin.getFrameJacobian(model, reference, frame_id, LWA),
                                   atol=1e-12)
        np.testing.assert_allclose(robot.velocity(frame),
                                   pin.getFrameVelocity(model, reference, frame_id, LWA).vector,
                                   atol=1e-12)
        np.testing.assert_allclose(
            robot.drift(frame),
            pin.getFrameClassicalAcceleration(model, reference, frame_id, LWA).vector, atol=1e-10)


def _frame_motion_along(robot, q, v, frame, t):
    """Position, rotation and Jacobian-predicted velocity of ``frame`` at integrate(q, v t)."""
    robot.update(pin.integrate(robot.model, q, v * t), v)
    placement = robot.placement(frame)
    return placement.translation.copy(), placement.rotation.copy(), robot.jacobian(frame) @ v


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_jacobian_velocity_and_drift_match_finite_differences(robots, name):
    robot = robots(name)
    q, v = random_state(robot, np.random.default_rng(7))
    step = 1e-6
    for frame in _frames_in_use(robot):
        robot.update(q, v)
        velocity, drift = robot.velocity(frame).copy(), robot.drift(frame).copy()
        np.testing.assert_allclose(robot.jacobian(frame) @ v, velocity, atol=1e-12)
        p_minus, r_minus, jv_minus = _frame_motion_along(robot, q, v, frame, -step)
        p_plus, r_plus, jv_plus = _frame_motion_along(robot, q, v, frame, step)
        linear_velocity = (p_plus - p_minus) / (2 * step)
        angular_velocity = pin.log3(r_plus @ r_minus.T) / (2 * step)
        np.testing.assert_allclose(velocity[:3], linear_velocity, atol=1e-6)
        np.testing.assert_allclose(velocity[3:], angular_velocity, atol=1e-6)
        # J̇ v with v constant: d/dt (J(q(t)) v) along q(t) = integrate(q, v t).
        np.testing.assert_allclose(drift, (jv_plus - jv_minus) / (2 * step), atol=1e-5)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_frame_linear_drift_is_second_derivative_of_position(robots, name):
    robot = robots(name)
    q, v = random_state(robot, np.random.default_rng(11))
    step = 1e-4
    frame = robot.frames["left_hand"]
    robot.update(q, v)
    drift = robot.drift(frame)[:3].copy()
    positions = [_frame_motion_along(robot, q, v, frame, t)[0] for t in (-step, 0.0, step)]
    second_derivative = (positions[0] - 2 * positions[1] + positions[2]) / step**2
    np.testing.assert_allclose(drift, second_derivative, atol=1e-4 * max(1.0, np.abs(drift).max()))


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_com_drift_matches_finite_differences(robots, name):
    robot = robots(name)
    q, v = random_state(robot, np.random.default_rng(3))
    step = 1e-6
    robot.update(q, v)
    drift, com_velocity = robot.com_drift.copy(), robot.com_velocity.copy()
    coms, predicted = [], []
    for t in (-step, step):
        robot.update(pin.integrate(robot.model, q, v * t), v)
        coms.append(robot.com.copy())
        predicted.append(robot.J_com @ v)
    np.testing.assert_allclose(com_velocity, (coms[1] - coms[0]) / (2 * step), atol=1e-7)
    np.testing.assert_allclose(drift, (predicted[1] - predicted[0]) / (2 * step), atol=1e-5)


@pytest.mark.parametrize("by_pinocchio", [False, True])
def test_drifts_do_not_depend_on_the_model_gravity(by_pinocchio):
    """The drifts (J̇q̇ of the frames, of the COM) are kinematic: with model.gravity set to
    the Moon's or to zero, they are those of Pinocchio's forwardKinematics, and b follows
    the new gravity. The views path reads g from data.a_gf[0], the evaluation's own."""
    robot = load_robot("talos")  # its own model: the gravity is changed
    views = robot._joint_views
    robot._joint_views = None if by_pinocchio else views
    q, v = random_state(robot, np.random.default_rng(61))
    for gravity in ((0.0, 0.0, -1.62), (0.0, 0.0, 0.0), (0.3, -0.2, -9.81)):
        robot.model.gravity.linear = np.array(gravity)
        robot.update(q, v)
        _check_update(robot, q, v)
        np.testing.assert_allclose(robot.b, pin.rnea(robot.model, robot.model.createData(), q, v,
                                                     np.zeros(robot.nv)), atol=1e-9)


def test_inertia_and_bias_satisfy_the_dynamics_of_aba(robots):
    robot = robots("talos")
    q, v = random_state(robot, np.random.default_rng(5))
    tau = np.random.default_rng(6).normal(size=robot.nv)
    robot.update(q, v)
    acceleration = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    np.testing.assert_allclose(robot.A @ acceleration + robot.b, tau, atol=1e-8)


def test_frame_registered_after_update_is_computed_on_the_spot_and_kept_up_to_date(robots):
    robot = robots("talos")
    q, v = random_state(robot, np.random.default_rng(8))
    robot.update(q, v)
    frame = "arm_left_4_link"
    reference = robot.model.createData()
    pin.framesForwardKinematics(robot.model, reference, q)
    np.testing.assert_allclose(robot.placement(frame).translation,
                               reference.oMf[robot.model.getFrameId(frame)].translation)
    assert frame in robot.registered_frames
    q2, v2 = random_state(robot, np.random.default_rng(9))
    robot.update(q2, v2)
    pin.framesForwardKinematics(robot.model, reference, q2)
    np.testing.assert_allclose(robot.placement(frame).translation,
                               reference.oMf[robot.model.getFrameId(frame)].translation)


@pytest.mark.parametrize("by_pinocchio", [False, True])
def test_cached_quantities_do_not_alias_the_next_update(robots, by_pinocchio):
    """Values kept from one update are not changed by the next, on both paths (update
    does not copy what Pinocchio's bindings already return as new arrays)."""
    robot = robots("talos")
    views = robot._joint_views
    robot._joint_views = None if by_pinocchio else views
    try:
        frame = robot.frames["left_hand"]
        q, v = random_state(robot, np.random.default_rng(12))
        robot.update(q, v)
        kept = (robot.A, robot.b, robot.J_com, robot.com, robot.com_velocity, robot.com_drift,
                robot.jacobian(frame), robot.velocity(frame), robot.drift(frame),
                robot.placement(frame))
        snapshot = [np.array(x.homogeneous if isinstance(x, pin.SE3) else x) for x in kept]
        robot.update(*random_state(robot, np.random.default_rng(13)))
        for before, value in zip(snapshot, kept):
            np.testing.assert_array_equal(before, value.homogeneous
                                          if isinstance(value, pin.SE3) else value)
    finally:
        robot._joint_views = views


def test_a_placement_changed_by_its_caller_changes_nothing_of_the_robots(robots):
    """``placement`` is a copy: a target made by shifting it in place (what a user does
    to build a reference) leaves the robot's placement, its homogeneous matrix and its
    frame batch as Pinocchio computes them."""
    robot = robots("talos")
    frame = robot.frames["left_hand"]
    robot.update(*random_state(robot, np.random.default_rng(14)))
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q)
    expected = data.oMf[robot.model.getFrameId(frame)].homogeneous
    target = robot.placement(frame)
    target.translation[2] += 0.05
    np.testing.assert_allclose(robot.placement(frame).homogeneous, expected, atol=1e-12)
    np.testing.assert_allclose(robot.frame_motion(frame)[0], expected, atol=1e-12)
    np.testing.assert_allclose(robot.frame_batch()[0][robot.frame_slot(frame)], expected,
                               atol=1e-12)


def test_update_validates_its_arguments(robots):
    robot = robots("talos")
    q, v = robot.q_ref.copy(), np.zeros(robot.nv)
    with pytest.raises(ValueError, match=r"q has shape \(38,\), expected \(39,\) for talos"):
        robot.update(q[:-1], v)
    with pytest.raises(ValueError, match=r"v has shape \(39,\), expected \(38,\) for talos"):
        robot.update(q, np.zeros(39))
    for bad in (np.nan, np.inf):
        broken = q.copy()
        broken[10] = bad
        with pytest.raises(ValueError, match="q contains NaN or inf"):
            robot.update(broken, v)
        broken_v = v.copy()
        broken_v[3] = bad
        with pytest.raises(ValueError, match="v contains NaN or inf"):
            robot.update(q, broken_v)


@pytest.mark.parametrize("scale", [1.0 - 0.9 * QUATERNION_NORM_TOLERANCE, 1.0 + 1e-7,
                                   1.0 + 0.9 * QUATERNION_NORM_TOLERANCE])
def test_a_quaternion_within_the_tolerance_is_normalised(robots, scale):
    robot = robots("talos")
    rng = np.random.default_rng(3)
    q, v = random_state(robot, rng)
    given = q.copy()
    given[3:7] *= scale
    passed = given.copy()
    robot.update(passed, v)
    np.testing.assert_array_equal(passed, given)  # the caller's array is not modified
    assert abs(np.linalg.norm(robot.q[3:7]) - 1.0) <= 1e-15
    np.testing.assert_allclose(robot.q[3:7], q[3:7], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(robot.q[:3], q[:3])
    np.testing.assert_array_equal(robot.q[7:], q[7:])
    # the cache is that of the unit quaternion (Pinocchio's own crba and rnea)
    data = robot.model.createData()
    A = pin.crba(robot.model, data, q)
    A = np.triu(A) + np.triu(A, 1).T
    np.testing.assert_allclose(robot.A, A, rtol=0, atol=1e-12 * np.abs(A).max())
    b = pin.rnea(robot.model, data, q, v, np.zeros(robot.nv))
    np.testing.assert_allclose(robot.b, b, rtol=0, atol=1e-12 * (1 + np.abs(b).max()))


@pytest.mark.parametrize("scale", [1.0 - 1.1 * QUATERNION_NORM_TOLERANCE,
                                   1.0 + 1.1 * QUATERNION_NORM_TOLERANCE, 2.0, 0.0])
def test_a_quaternion_beyond_the_tolerance_raises_before_any_change(robots, scale):
    robot = robots("talos")
    rng = np.random.default_rng(4)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    before = {name: np.copy(getattr(robot, name))
              for name in ("q", "v", "A", "b", "com", "com_velocity", "com_drift", "J_com")}
    hand = robot.frames["right_hand"]
    placement = robot.placement(hand).homogeneous.copy()
    jacobian = robot.jacobian(hand).copy()
    bad = q.copy()
    bad[3:7] *= scale
    with pytest.raises(ValueError, match=r"quaternion, its norm is .* expected 1 within 0\.001"):
        robot.update(bad, v)
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(robot, name), value, err_msg=name)
    np.testing.assert_array_equal(robot.placement(hand).homogeneous, placement)
    np.testing.assert_array_equal(robot.jacobian(hand), jacobian)


def test_failed_update_keeps_the_previous_state(robots):
    robot = robots("talos")
    robot.update(robot.q_ref, np.zeros(robot.nv))
    with pytest.raises(ValueError):
        robot.update(np.full(robot.nq, np.nan), np.zeros(robot.nv))
    np.testing.assert_array_equal(robot.q, robot.q_ref)


def _eager_frame_quantities(robot, q, v, frame):
    """Placement, Jacobian, velocity and drift of ``frame`` evaluated right after the
    update's algorithms on a separate Data (the eager reference of the lazy cache)."""
    model, data = robot.model, robot.model.createData()
    zero = np.zeros(robot.nv)
    pin.forwardKinematics(model, data, q, v, zero)
    pin.crba(model, data, q, pin.Convention.WORLD)
    pin.nonLinearEffects(model, data, q, v)
    pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
    pin.jacobianCenterOfMass(model, data, False)
    frame_id = model.getFrameId(frame)
    return (pin.updateFramePlacement(model, data, frame_id).homogeneous,
            pin.getFrameJacobian(model, data, frame_id, LWA),
            pin.getFrameVelocity(model, data, frame_id, LWA).vector,
            pin.getFrameClassicalAcceleration(model, data, frame_id, LWA).vector)


@pytest.mark.parametrize("name", ["talos", "g1"])
def test_lazy_frame_quantities_equal_eager_ones_whatever_is_read_and_in_which_order(robots,
                                                                                     name):
    robot = robots(name)
    frames = _frames_in_use(robot)
    for frame in frames:
        robot.register_frame(frame)
    readers = (lambda f: robot.placement(f).homogeneous, robot.jacobian, robot.velocity,
               robot.drift)
    rng = np.random.default_rng(21)
    for _ in range(6):
        q, v = random_state(robot, rng)
        robot.update(q, v)
        for frame in frames:
            expected = _eager_frame_quantities(robot, q, v, frame)
            # A random subset in a random order: a quantity skipped at one update must be
            # recomputed (not the stale value) at the next one that reads it.
            for index in rng.permutation(4)[: rng.integers(1, 5)]:
                tolerance = 1e-13 * (1.0 + np.abs(expected[index]).max())  # rounding
                np.testing.assert_allclose(readers[index](frame), expected[index], rtol=0,
                                           atol=tolerance)
                np.testing.assert_array_equal(readers[index](frame), readers[index](frame))


def test_frame_quantities_are_computed_at_first_read_only(robots, monkeypatch):
    robot = robots("talos")
    frame = robot.frames["left_hand"]
    robot.register_frame(frame)
    calls = []
    original = model_module.frames_from_joints
    monkeypatch.setattr(model_module, "frames_from_joints",
                        lambda *args: calls.append(args[4]) or original(*args))
    robot.update(*random_state(robot, np.random.default_rng(22)))
    assert calls == []
    jacobian = robot.jacobian(frame)
    assert robot.jacobian(frame) is jacobian
    assert len(calls) == 1
    robot.update(*random_state(robot, np.random.default_rng(23)))
    assert robot.jacobian(frame) is not jacobian
    assert len(calls) == 2


def test_frame_motion_is_the_four_frame_quantities_of_the_update(robots):
    robot = robots("talos")
    frame = robot.frames["right_hand"]
    for seed in (21, 22):  # the second update must refresh all four
        q, v = random_state(robot, np.random.default_rng(seed))
        robot.update(q, v)
        homogeneous, jacobian, velocity, drift = robot.frame_motion(frame)
        model, reference = robot.model, robot.model.createData()
        frame_id = model.getFrameId(frame)
        pin.forwardKinematics(model, reference, q, v, np.zeros(robot.nv))
        pin.computeJointJacobians(model, reference, q)
        pin.updateFramePlacements(model, reference)
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        np.testing.assert_allclose(homogeneous, reference.oMf[frame_id].homogeneous, atol=1e-12)
        np.testing.assert_allclose(jacobian, pin.getFrameJacobian(model, reference, frame_id, lwa),
                                   atol=1e-12)
        np.testing.assert_allclose(velocity, jacobian @ v, atol=1e-10)
        drift_reference = pin.getFrameClassicalAcceleration(model, reference, frame_id, lwa)
        np.testing.assert_allclose(drift, drift_reference.vector, atol=1e-10)
        assert robot.placement(frame).homogeneous == pytest.approx(homogeneous)
        assert robot.jacobian(frame) is jacobian and robot.drift(frame) is drift


def _reference_frames(model, q, v, frame_ids):
    """Placement, Jacobian, velocity and classical acceleration (LWA) of the frames from
    Pinocchio's frame functions on fresh data evaluated at (q, v)."""
    reference = model.createData()
    pin.forwardKinematics(model, reference, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, reference, q)
    return (np.array([pin.updateFramePlacement(model, reference, i).homogeneous
                      for i in frame_ids]),
            np.array([pin.getFrameJacobian(model, reference, i, LWA) for i in frame_ids]),
            np.array([pin.getFrameVelocity(model, reference, i, LWA).vector for i in frame_ids]),
            np.array([pin.getFrameClassicalAcceleration(model, reference, i, LWA).vector
                      for i in frame_ids]))


def _read_frames(robot, frame_ids):
    n = len(frame_ids)
    out = (np.full((n, 4, 4), np.nan), np.full((n, 6, robot.nv), np.nan),
           np.full((n, 6), np.nan), np.full((n, 6), np.nan))
    robot.read_frames(frame_ids, *out)
    return out


@pytest.mark.parametrize("name", ["talos", "romeo", "g1", "ur5"])
@pytest.mark.parametrize("by_pinocchio", [False, True])
def test_read_frames_matches_pinocchio_frame_functions_for_every_frame(robots, name,
                                                                       by_pinocchio):
    """Every frame of the model (bodies, joints, fixed frames, the universe's), at random
    states one after the other: the numba reading of the joints' views of ``data``
    (``by_pinocchio`` False) and the fallback by Pinocchio's frame functions (True)."""
    robot = robots(name)
    frame_ids = robot.frame_ids([frame.name for frame in robot.model.frames])
    views = robot._joint_views
    assert views is not None, "the joint views of data must be available with this Pinocchio"
    robot._joint_views = None if by_pinocchio else views
    try:
        for seed in (31, 32, 33):
            q, v = random_state(robot, np.random.default_rng(seed))
            robot.update(q, v)
            got = _read_frames(robot, frame_ids)
            for what, actual, expected in zip(("placement", "jacobian", "velocity", "drift"),
                                              got, _reference_frames(robot.model, q, v,
                                                                     frame_ids)):
                scale = 1.0 + np.abs(expected).max()
                np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-13 * scale,
                                           err_msg=f"{name} seed {seed}: {what}")
    finally:
        robot._joint_views = views


def test_joint_views_follow_data_and_cannot_be_written(robots):
    """The views are of ``data`` itself (a new update shows through them) and read-only."""
    robot = robots("talos")
    placements, velocities, accelerations, jacobians = robot._joint_views
    joint = robot.model.getJointId("arm_left_7_joint")
    for seed in (41, 42):
        robot.update(*random_state(robot, np.random.default_rng(seed)))
        placement = robot.data.oMi[joint]
        np.testing.assert_array_equal(placements[joint, :9].reshape(3, 3).T, placement.rotation)
        np.testing.assert_array_equal(placements[joint, 9:], placement.translation)
        np.testing.assert_array_equal(velocities[joint], robot.data.v[joint].vector)
        np.testing.assert_array_equal(accelerations[joint], robot.data.a_gf[joint].vector)
        np.testing.assert_array_equal(jacobians, robot.data.J)
    for view in robot._joint_views:
        with pytest.raises(ValueError):
            view[0, 0] = 1.0


def test_frames_follow_a_replaced_data(robots):
    """The joint views are of the Data they were made from: a Data assigned to
    ``robot.data`` gets views of its own (the old ones would point at freed memory)."""
    robot = robots("g1")
    frame = robot.frames["left_hand"]
    try:
        robot.data = robot.model.createData()
        q, v = random_state(robot, np.random.default_rng(51))
        robot.update(q, v)
        expected = _reference_frames(robot.model, q, v, robot.frame_ids([frame]))
        np.testing.assert_allclose(robot.jacobian(frame), expected[1][0], atol=1e-12)
        np.testing.assert_allclose(robot.drift(frame), expected[3][0], atol=1e-10)
    finally:
        robot.update(robot.q_ref, np.zeros(robot.nv))
