"""SurfaceContact: its contact wrench cone against the four corner pyramids (an LP), its
maps against finite differences, and its solutions against the four-point contact's."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from contact_references import frame_placement
from scipy.optimize import linprog
from shared_references import assert_close, random_state

from dynstack import Contact, Controller
from dynstack.contacts import INNER_PYRAMID_FACTOR
from dynstack.scenarios import make
from dynstack.surface_contact import SurfaceContact
from dynstack.tasks import ComTask, CoPTask, DampingTask, ForceRegularization, PostureTask
from dynstack.tasks.base import RowLayout, Task, TaskRows

SOLES = ("left_sole", "right_sole")


def sole_geometry(robot, q, contact):
    """Independent of the contact's code: the world corners (Pinocchio), the centre, the
    unit normal and the edge directions t_x (back to front), t_y = n × t_x."""
    placement = frame_placement(robot, q, contact.frame)
    corners = placement.translation + contact.points @ placement.rotation.T
    normal = placement.rotation @ robot.surfaces[contact.name].normal_in_frame
    t_x = corners[0] - corners[3]
    t_x /= np.linalg.norm(t_x)
    return corners, corners.mean(axis=0), normal, t_x, np.cross(normal, t_x)


def wrench_at(point, positions, forces):
    """(Σ f_i, Σ (x_i − point) × f_i)."""
    return np.concatenate((forces.sum(axis=0), np.cross(positions - point, forces).sum(axis=0)))


def corner_generators(corners, centre, normal, t_x, t_y, mu):
    """(6, 16) the wrenches at the centre of the edges of the corner pyramids
    |f·t_x|, |f·t_y| ≤ μ f·n."""
    columns = []
    for corner in corners:
        for sx in (1.0, -1.0):
            for sy in (1.0, -1.0):
                edge = normal + mu * (sx * t_x + sy * t_y)
                columns.append(wrench_at(centre, corner[None], edge[None]))
    return np.array(columns).T


def in_cone(generators, wrench, free=None) -> bool:
    """Whether ``wrench`` = generators λ (+ free μ) with λ ≥ 0 (an LP feasibility problem)."""
    matrix = generators if free is None else np.hstack((generators, free))
    n_free = matrix.shape[1] - generators.shape[1]
    bounds = [(0, None)] * generators.shape[1] + [(None, None)] * n_free
    result = linprog(np.zeros(matrix.shape[1]), A_eq=matrix, b_eq=wrench, bounds=bounds,
                     method="highs")
    assert result.status in (0, 2), result.message
    return result.status == 0


@pytest.mark.parametrize("friction", [True, False])
def test_the_cone_is_the_minkowski_sum_of_the_corner_pyramids(robot, friction):
    """A wrench meets the CWC rows iff four corner forces in their pyramids (each point's
    unilateral row alone without friction) make it, at random sole placements."""
    rng = np.random.default_rng(41 + friction)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    contact = Contact.from_surface(robot, "left_sole", model="wrench", mu=0.8, friction=friction)
    corners, centre, normal, t_x, t_y = sole_geometry(robot, q, contact)
    mu = 0.8 * INNER_PYRAMID_FACTOR
    if friction:
        generators, free = corner_generators(corners, centre, normal, t_x, t_y, mu), None
    else:
        generators = np.array([wrench_at(centre, c[None], normal[None]) for c in corners]).T
        free = np.array([wrench_at(centre, c[None], t[None]) for c in corners
                         for t in (t_x, t_y)]).T
    C, lower = contact.force_inequality()
    assert not lower.any()
    row_norms = np.linalg.norm(C, axis=1)
    counts = {True: 0, False: 0}
    for _ in range(400):
        inside = generators @ rng.exponential(size=generators.shape[1])
        wrench = inside + 0.1 * np.linalg.norm(inside) * rng.standard_normal(6) * rng.uniform()
        slack = (C @ wrench) / (row_norms * np.linalg.norm(wrench))
        if np.abs(slack).min() < 1e-7:  # on a facet to rounding: either answer is right
            continue
        meets_rows = bool((slack > 0).all())
        assert meets_rows == in_cone(generators, wrench, free), (wrench, slack.min())
        counts[meets_rows] += 1
    assert min(counts.values()) >= 50, counts


def test_wrench_map_is_the_centre_velocity_and_the_frame_angular_velocity(robot):
    """X J6 v = (velocity of the centre, ω) by finite differences; Xᵀ w the wrench at the
    frame origin."""
    rng = np.random.default_rng(42)
    q, v = random_state(robot, rng)
    robot.update(q, v)
    contact = Contact.from_surface(robot, "right_sole", model="wrench")
    step = 1e-6

    def centre(qq):
        return sole_geometry(robot, qq, contact)[1]

    velocity = (centre(pin.integrate(robot.model, q, step * v))
                - centre(pin.integrate(robot.model, q, -step * v))) / (2 * step)
    J = contact.jacobian(robot)
    assert_close(J[:3] @ v, velocity, what="centre velocity")
    assert_close(J[3:], robot.jacobian(contact.frame)[3:], what="angular rows")
    w = rng.standard_normal(6)
    origin = frame_placement(robot, q, contact.frame).translation
    expected = np.concatenate((w[:3], w[3:] + np.cross(centre(q) - origin, w[:3])))
    assert_close(contact.wrench(robot, w), expected, what="wrench at the frame origin")


def test_rectangle_checks():
    with pytest.raises(ValueError, match="4 corners"):
        SurfaceContact("s", "f", np.zeros((3, 3)))
    with pytest.raises(ValueError, match="orthogonal to the normal"):
        SurfaceContact("s", "f", [[0.1, 0.05, 0.0], [0.1, -0.05, 0.01], [-0.1, -0.05, 0.0],
                                  [-0.1, 0.05, 0.0]])
    with pytest.raises(ValueError, match="parallelogram"):
        SurfaceContact("s", "f", [[0.1, 0.05, 0.0], [0.1, -0.05, 0.0], [-0.1, 0.05, 0.0],
                                  [-0.1, -0.05, 0.0]])
    with pytest.raises(ValueError, match="normal_in_frame"):
        Contact.from_surface(_FakeRobot(), "left_sole", model="wrench", normal=(0, 0, 1))
    contact = SurfaceContact("s", "f", [[0.1, 0.05, 0.0], [0.1, -0.05, 0.0],
                                        [-0.1, -0.05, 0.0], [-0.1, 0.05, 0.0]])
    assert contact.half_lengths == pytest.approx((0.1, 0.05))
    with pytest.raises(ValueError, match="no reference placement"):
        contact.force_inequality()


class _FakeRobot:
    """Enough of a Robot for from_surface to reach its argument checks."""

    class _Surface:
        frame, points, normal_in_frame = "f", np.zeros((4, 3)), np.array([0.0, 0.0, 1.0])

    surfaces = {"left_sole": _Surface()}
    name = "fake"

    def register_frame(self, frame):
        pass


class WrenchAtCentre(Task):
    """Test task: the wrench of contact ``name`` at its sole's centre equals ``target``
    (E_f maps the contact's block, point forces or wrench, to that wrench)."""

    def __init__(self, robot, name, target):
        super().__init__(robot, f"wrench_{name}")
        self.contact, self.target = name, np.asarray(target, dtype=float)

    def row_layout(self, robot, contacts):
        return RowLayout(6, on_forces=True, on_qdd=False)

    def compute(self, robot, contacts, t):
        contact = contacts[self.contact]
        if isinstance(contact, SurfaceContact):
            E = np.eye(6)
        else:
            positions = contact.point_positions(robot)
            centre = positions.mean(axis=0)
            E = np.zeros((6, contact.n_forces))
            for i, x in enumerate(positions):
                E[:3, 3 * i : 3 * i + 3] = np.eye(3)
                r = x - centre
                E[3:, 3 * i : 3 * i + 3] = [[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]]
        return TaskRows(E_f={self.contact: E}, lower=self.target, upper=self.target)


def centre_wrench(robot, contact, block):
    """The wrench at the sole's centre of a contact's block of f."""
    if isinstance(contact, SurfaceContact):
        return np.asarray(block)
    positions = contact.point_positions(robot)
    return wrench_at(positions.mean(axis=0), positions, np.asarray(block).reshape(-1, 3))


def first_command(scenario_name, formulation, models, split=None, seed=43):
    """One control cycle of the scenario at its initial posture with a random velocity,
    the soles of ``models`` (left, right); with ``split``, a last level holding the left
    sole's wrench at its centre there. A level of ForceRegularization is removed (a point
    contact's reference shares the load among points, a wrench's is the corners' wrench:
    the two differ in the internal forces, as they may)."""
    scenario = make(scenario_name, formulation=formulation, contact_model=models[0])
    robot, controller = scenario.robot, scenario.controller
    if models[1] != models[0]:
        other = make(scenario_name, robot=robot, contact_model=models[1]).controller
        controller.remove_contact("right_sole")
        controller.add_contact(other.contacts["right_sole"])
    v = 0.05 * np.random.default_rng(seed).standard_normal(robot.nv)
    for level in list(controller.stack):  # the two models' regularisations differ by design
        if any(isinstance(task, ForceRegularization) for task in level.tasks):
            controller.remove_level(level.name)
    if split is not None:
        controller.push_level("split", WrenchAtCentre(robot, "left_sole", split))
    command = controller.step(scenario.q0, v, 0.0)
    assert command.ok, command.status
    return robot, controller, command


@pytest.mark.parametrize("scenario_name", ["waist", "lotus"])
@pytest.mark.parametrize("formulation", ["red", "hqp", "pinv"])
def test_same_motion_torques_and_wrenches_as_the_four_points(scenario_name, formulation):
    """With the left sole's wrench held by a last level (the split between the feet is then
    fixed, the stack's own levels fix q̈), the 6D soles give the 4-point soles' q̈, τ, the
    wrenches, the CoPs and the ZMP; a 4-point and a 6D sole together too."""
    robot, controller, reference = first_command(scenario_name, formulation, ("points",) * 2)
    split = centre_wrench(robot, controller.contacts["left_sole"], reference.forces["left_sole"])
    robot, controller, points = first_command(scenario_name, formulation, ("points",) * 2, split)
    for models in (("wrench", "wrench"), ("points", "wrench")):
        robot, controller, command = first_command(scenario_name, formulation, models, split)
        what = f"{models}"
        assert_close(command.qdd, points.qdd, rtol=1e-6, what=f"{what} q̈")
        assert_close(command.tau, points.tau, rtol=1e-6, what=f"{what} τ")
        for name in SOLES:
            assert_close(command.wrenches[name], points.wrenches[name], rtol=1e-6,
                         what=f"{what} wrench of {name}")
            assert_close(command.cops[name], points.cops[name], rtol=1e-6, atol=1e-8,
                         what=f"{what} CoP of {name}")
        assert_close(command.zmp, points.zmp, rtol=1e-6, atol=1e-8, what=f"{what} ZMP")


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_cop_is_the_wrench_cop_and_stays_in_the_sole(robot, formulation):
    """A CoP task asking for a point beyond the left sole's front-left corner, the sole
    carrying at least f_min (else unloading it would meet the task): the CoP of the
    command is the wrench's (computed here from the wrench at the frame origin and
    Pinocchio's placement), inside the sole and on its boundary."""
    q = robot.q_ref
    robot.update(q, np.zeros(robot.nv))
    controller = Controller(robot, formulation=formulation)
    f_min = 0.3 * robot.mass * 9.81
    for name in SOLES:
        controller.add_contact(Contact.from_surface(robot, name, model="wrench",
                                                    f_min=f_min if name == "left_sole" else 0.0))
    left = controller.contacts["left_sole"]
    corners, centre, normal, t_x, t_y = sole_geometry(robot, q, left)
    target = centre + 2.0 * (corners[0] - centre)
    controller.push_level("cop", CoPTask(robot, "left_sole", reference=target))
    controller.push_level("com", ComTask(robot, kp=10.0))
    controller.push_level("posture", PostureTask(robot, robot.q_ref, kp=1.0, kd=2.0))
    command = controller.step(q, np.zeros(robot.nv), 0.0)
    assert command.ok
    wrench = command.wrenches["left_sole"]  # at the frame origin
    origin = frame_placement(robot, q, left.frame).translation
    moment = wrench[3:] - np.cross(centre - origin, wrench[:3])
    cop = centre + np.cross(normal, moment) / (normal @ wrench[:3])
    assert_close(command.cops["left_sole"], cop, atol=1e-9, what="CoP")
    along = np.array([(cop - centre) @ t_x, (cop - centre) @ t_y])
    half = np.array([(corners[0] - centre) @ t_x, (corners[0] - centre) @ t_y])
    assert (np.abs(along) <= np.abs(half) + 1e-9).all(), (along, half)
    assert np.isclose(np.abs(along), np.abs(half), atol=1e-9).any(), "CoP off the boundary"
    assert normal @ wrench[:3] >= f_min * (1 - 1e-9)


@pytest.mark.parametrize("formulation", ["red", "hqp"])
def test_a_yaw_torque_request_meets_the_yaw_bound(robot, formulation):
    """A level asking for far more yaw torque than the left sole can give: the command's
    yaw torque is the largest the four corner pyramids allow with its (F, τ_x, τ_y),
    found here by an LP over the corner forces."""
    q = robot.q_ref
    robot.update(q, np.zeros(robot.nv))
    controller = Controller(robot, formulation=formulation)
    for name in SOLES:
        controller.add_contact(Contact.from_surface(robot, name, model="wrench"))
    left = controller.contacts["left_sole"]
    corners, centre, normal, t_x, t_y = sole_geometry(robot, q, left)
    yaw = np.concatenate((np.zeros(3), normal))[None, :]
    demand = 1e3  # N·m
    controller.push_level("com", ComTask(robot, kp=10.0))  # fixes the total normal force
    controller.push_level("yaw", _RowsOnForces(robot, "left_sole", yaw, demand))
    controller.push_level("damping", DampingTask(robot, kd=2.0))
    command = controller.step(q, np.zeros(robot.nv), 0.0)
    assert command.ok
    w = command.forces["left_sole"]  # (F, M) at the centre
    generators = corner_generators(corners, centre, normal, t_x, t_y,
                                   left.mu * INNER_PYRAMID_FACTOR)
    bases = np.zeros((5, 6))
    bases[:3, :3] = np.eye(3)
    bases[3, 3:], bases[4, 3:] = t_x, t_y
    result = linprog(-(yaw @ generators).ravel(), A_eq=bases @ generators, b_eq=bases @ w,
                     bounds=[(0, None)] * generators.shape[1], method="highs")
    assert result.status == 0
    largest = -result.fun
    assert (yaw @ w)[0] == pytest.approx(largest, rel=1e-6, abs=1e-6)
    assert 0 < largest < demand


class _RowsOnForces(Task):
    """Test task: rows E w = target on one contact's block (an equality)."""

    def __init__(self, robot, name, E, target):
        super().__init__(robot, f"rows_{name}")
        self.contact, self.E = name, E
        self.target = np.full(E.shape[0], float(target))

    def row_layout(self, robot, contacts):
        return RowLayout(self.E.shape[0], on_forces=True, on_qdd=False)

    def compute(self, robot, contacts, t):
        return TaskRows(E_f={self.contact: self.E}, lower=self.target, upper=self.target)


def test_cop_task_rows_on_a_wrench(robot):
    """E_f w = weight (n·F) T (cop(w) − p_ref) on a surface contact's wrench."""
    rng = np.random.default_rng(44)
    robot.update(*random_state(robot, rng))
    contacts = {name: Contact.from_surface(robot, name, model="wrench") for name in SOLES}
    left = contacts["left_sole"]
    target = left.centre(robot) + [0.03, -0.02, 0.2]
    rows = CoPTask(robot, "left_sole", reference=target, weight=1.5).compute(robot, contacts, 0.0)
    assert not rows.E_f["right_sole"].any()
    for _ in range(5):
        w = rng.normal(size=6) + np.concatenate((60.0 * left.normal, np.zeros(3)))
        expected = 1.5 * (w[:3] @ left.normal) * left.tangents @ (left.cop(robot, w) - target)
        np.testing.assert_allclose(rows.E_f["left_sole"] @ w, expected, rtol=1e-10, atol=1e-9)


def test_release_ramp_bounds_the_normal_force():
    """Releasing a loaded 6D sole: its n·F follows the controller's ramp from the load it
    had down to 0 (the bound binds: the COM task would load both feet)."""
    scenario = make("waist", contact_model="wrench", dt=2e-3)
    controller, robot = scenario.controller, scenario.robot
    q, v = scenario.q0.copy(), scenario.v0.copy()
    first = controller.step(q, v, 0.0)
    initial = first.forces["right_sole"][:3] @ controller.contacts["right_sole"].normal
    duration = 0.02
    controller.release_contact("right_sole", duration)
    for i in range(1, 10):
        t = i * 2e-3
        command = controller.step(q, v, t)
        fraction = (t - 2e-3) / duration
        if fraction >= 1.0 - 1e-9:
            assert "right_sole" not in command.forces
            break
        load = command.forces["right_sole"][:3] @ controller.contacts["right_sole"].normal
        assert load == pytest.approx(initial * (1.0 - fraction), rel=1e-6, abs=1e-6)
        q, v = scenario.integrator.step(q, v, command.qdd, controller.contacts.values())
    assert robot.nv == len(v)
