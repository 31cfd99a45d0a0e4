"""The survival verdict on logs made to break one condition at a known cycle."""

import numpy as np
import pinocchio as pin
import pytest

from dynstack.log import Log
from dynstack.robot import load_robot
from dynstack.sweep.survival import GRACE_TIME, HEIGHT_FRACTION, TILT_LIMIT, verdict

DT = 1e-3
ROWS = 600
SOLES = ("left_sole", "right_sole")


@pytest.fixture(scope="module")
def talos():
    return load_robot("talos")


def _log(robot, change=None):
    """A still robot at q_ref (COM from Pinocchio), both soles planned and touching;
    ``change(i, row)`` edits row i."""
    log = Log({})
    model, data = robot.model, robot.model.createData()
    for i in range(ROWS):
        row = {"t": i * DT, "q": robot.q_ref.copy(),
               **{f"touch/{s}": 1.0 for s in SOLES}, **{f"planned/{s}": 1.0 for s in SOLES}}
        if change is not None:
            change(i, row)
        row["com"] = pin.centerOfMass(model, data, row["q"])
        log.append(**row)
    return log.finish()


def _judge(robot, change=None):
    frames = {robot.surfaces[s].frame for s in SOLES}
    return verdict(_log(robot, change), robot, frames)


def test_still_robot_survives(talos):
    assert _judge(talos) == {"survived": True, "reason": "", "time": pytest.approx(np.nan,
                                                                                   nan_ok=True)}


def test_base_drop_and_tilt_fail_at_their_cycle(talos):
    z0 = talos.q_ref[2]

    def drop(i, row):
        row["q"][2] = z0 * (HEIGHT_FRACTION - 0.01) if i >= 300 else z0
    result = _judge(talos, drop)
    assert not result["survived"] and "base below" in result["reason"]
    assert result["time"] == pytest.approx(0.3)

    def tilt(i, row):
        if i >= 200:
            angle = np.radians(TILT_LIMIT + 1.0) if i >= 250 else np.radians(TILT_LIMIT - 1.0)
            rotation = pin.utils.rpyToMatrix(angle, 0.0, 0.0) @ pin.Quaternion(
                *row["q"][[6, 3, 4, 5]]).toRotationMatrix()
            quaternion = pin.Quaternion(rotation)
            row["q"][3:7] = [quaternion.x, quaternion.y, quaternion.z, quaternion.w]
    result = _judge(talos, tilt)
    assert "tilted" in result["reason"] and result["time"] == pytest.approx(0.25)


@pytest.mark.parametrize("late, survives", [(0.5, True), (1.5, False)])
def test_a_released_sole_may_touch_within_the_grace_time(talos, late, survives):
    release = 200
    touch_until = release + int(round(late * GRACE_TIME / DT))

    def lift(i, row):
        row["planned/right_sole"] = float(i < release)
        row["touch/right_sole"] = float(i < touch_until)
    result = _judge(talos, lift)
    assert result["survived"] is survives
    if not survives:
        assert "no active contact touched" in result["reason"]
        assert result["time"] == pytest.approx((release + GRACE_TIME / DT + 1) * DT, abs=2 * DT)


def test_still_moving_at_the_end_fails(talos):
    def drift(i, row):  # the base moves forward at 1 m/s in the last 10 cycles (ξ 30 cm ahead)
        if i >= ROWS - 10:
            row["q"][0] += 1.0 * (i - (ROWS - 10)) * DT
    result = _judge(talos, drift)
    assert not result["survived"] and "capture point" in result["reason"]
