"""The MuJoCo check (dynstack.sim.mujoco): the state maps of Talos (the model itself:
test_mujoco_model.py), and 2 s of the waist scenario driven by the controller's torques
against the rigid simulation, with the project's own solver (the default) and with DAQP.

With the paper's frictionless normal rows the active_set run fell at t = 0.73 s (the
internal forces were traded for the damping level, |τ| ~ 1e5 N·m); the soles now carry
the friction pyramid (docs/mujoco.md). Without a bound on τ the exact strict hierarchy
asked the right shoulder for up to 1.16 × its 22.3 N·m effort for a few ms of the hands'
reach (the rigid run 1.32 ×), which MuJoCo's motors clamped; the stack's first level now
bounds |τ| by the efforts, and both solvers' runs are held to them.

arm_step (the redesigned motion, docs/mujoco.md) runs whole in MuJoCo: it stands, with
every torque within the efforts and every phase goal met.
"""

import numpy as np
import pinocchio as pin
import pytest

mujoco = pytest.importorskip("mujoco")

from dynstack.robot import load_robot  # noqa: E402
from dynstack.scenarios import make  # noqa: E402
from dynstack.sim.mujoco import build_mujoco_model, mujoco_summary, run_in_mujoco  # noqa: E402

SOLVERS = ("active_set", "daqp")
DURATION = 2.0  # s simulated of waist (the hands' reach)


@pytest.fixture(scope="module")
def talos():
    robot = load_robot("talos")
    return robot, build_mujoco_model(robot)


def _random_state(robot, rng):
    model = robot.model
    lower = np.clip(model.lowerPositionLimit, -3.0, 3.0)
    upper = np.clip(model.upperPositionLimit, -3.0, 3.0)
    q = pin.randomConfiguration(model, lower, upper)
    q[:3] = rng.normal(size=3)
    return q, rng.normal(size=robot.nv)


def test_state_maps_round_trip_and_base_velocity(talos):
    robot, mj = talos
    rng = np.random.default_rng(1)
    q, v = _random_state(robot, rng)
    qpos, qvel = mj.from_pinocchio(q, v)
    q2, v2 = mj.to_pinocchio(qpos, qvel)
    np.testing.assert_allclose(q2, q, atol=1e-15)
    np.testing.assert_allclose(v2, v, atol=1e-14)
    # the base's spatial velocity, MuJoCo (local) against Pinocchio (local)
    mj.set_state(q, v)
    velocity = np.zeros(6)  # (angular, linear) of the body frame, local axes
    body = mj.model.jnt_bodyid[0]
    mujoco.mj_objectVelocity(mj.model, mj.data, mujoco.mjtObj.mjOBJ_XBODY, body, velocity, 1)
    np.testing.assert_allclose(velocity[3:], v[:3], atol=1e-12)
    np.testing.assert_allclose(velocity[:3], v[3:6], atol=1e-12)


@pytest.fixture(scope="module", params=SOLVERS)
def waist_runs(request):
    solver = request.param
    mujoco_log = run_in_mujoco(make("waist", solver=solver, duration=DURATION))
    rigid_log = make("waist", solver=solver, duration=DURATION).run()
    return solver, mujoco_log, rigid_log


def test_waist_in_mujoco_stays_balanced(waist_runs):
    solver, log, rigid = waist_runs
    assert len(log) == len(rigid) == int(round(DURATION / 1e-3))
    assert log.meta["sim"] == "mujoco" and log.meta["mujoco"]["cone"] == "elliptic"
    assert np.all(np.isfinite(log["q"])) and np.all(log["status"] == "OPTIMAL")
    summary = mujoco_summary(log, rigid)
    # no fall: the base height follows the rigid simulation's
    assert summary["base_height_deviation"] <= 0.05
    # the feet hold: no contact frame moves more than 1 cm horizontally
    assert summary["max_slip"] <= 0.01
    # MuJoCo's own contact forces put the ZMP where the controller predicted it
    assert summary["zmp_cycles"] >= 0.9 * len(log)
    assert summary["zmp_error_median"] <= 0.01
    # the torques stay within the URDF efforts (the actuators' force range: MuJoCo's
    # motors clamp nothing), the stack's torque_limits level (module docstring)
    robot = load_robot("talos")
    ratio = np.abs(log["tau"]) / robot.effort_limit
    assert ratio.max() <= 1.0 + 1e-6


def test_arm_step_in_mujoco_stands_within_the_efforts():
    """The whole arm-contact step (10.5 s: hand on the table, 0.60 m right step, left
    step, stand up) driven in MuJoCo by the controller's torques: no fall, the feet and
    the hand hold, no torque above the URDF efforts (so MuJoCo's motors clamp nothing),
    and every phase goal of the scenario met on MuJoCo's own states."""
    from dynstack.summary import phase_goals

    log = run_in_mujoco(make("arm_step"))
    rigid = make("arm_step").run()
    assert len(log) == len(rigid) == 10500
    assert np.all(np.isfinite(log["q"])) and np.all(log["status"] == "OPTIMAL")
    summary = mujoco_summary(log, rigid)
    assert summary["base_height_deviation"] <= 0.05
    assert summary["max_slip"] <= 0.01
    assert summary["zmp_error_median"] <= 0.01
    robot = load_robot("talos")
    assert np.max(np.abs(log["tau"]) / robot.effort_limit) <= 1.0 + 1e-9
    goals = phase_goals(log)
    assert goals and all(g["passed"] for g in goals), [g for g in goals if not g["passed"]]


def test_cli_run_sim_mujoco_writes_log_and_figures(tmp_path, capsys):
    from dynstack.cli import main
    from dynstack.log import Log

    out = tmp_path / "out"
    status = main(["run", "waist", "--sim", "mujoco", "--duration", "0.02",
                   "--out", str(out), "--quiet", "--no-report"])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    names = sorted(p.name for p in out.iterdir())
    stem = "waist_red_mujoco"
    assert names == sorted(f"{stem}{suffix}" for suffix in (
        ".npz", "_com_zmp.png", "_forces.png", "_task_errors.png", "_timings.png",
        "_zmp_slip.png"))
    log = Log.load(out / f"{stem}.npz")
    assert log.meta["sim"] == "mujoco" and len(log) == 20
    assert {"zmp_measured", "base_height", "foot_slip/left_sole"} <= set(log.keys())
    assert "mujoco check" in captured.out


def test_cli_sim_mujoco_refuses_check_torques(tmp_path, capsys):
    from dynstack.cli import main

    out = tmp_path / "out"
    status = main(["run", "waist", "--sim", "mujoco", "--check-torques", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("dynstack: error: ")
    assert not out.exists()
