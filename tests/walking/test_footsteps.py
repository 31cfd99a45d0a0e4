"""The footstep plan against closed forms: straight, turning in place, sideways."""

import math

import numpy as np
import pytest

from dynstack.walking.footsteps import plan_footsteps

LEFT, RIGHT = (0.0, 0.085, 0.0), (0.0, -0.085, 0.0)
WIDTH = 0.17


def test_straight_walk_lands_each_foot_one_stride_ahead_of_the_other():
    plan = plan_footsteps(LEFT, RIGHT, 4, stride=0.2, single_support=0.8, double_support=0.2,
                          start=1.0, settle=0.5)
    sides = [s.side for s in plan.steps]
    assert sides == ["right", "left", "right", "left", "right"]
    np.testing.assert_allclose([s.x for s in plan.steps], [0.2, 0.4, 0.6, 0.8, 0.8])
    np.testing.assert_allclose([s.y for s in plan.steps],
                               [-WIDTH / 2, WIDTH / 2, -WIDTH / 2, WIDTH / 2, -WIDTH / 2])
    np.testing.assert_allclose([s.yaw for s in plan.steps], 0.0)
    np.testing.assert_allclose([s.lift for s in plan.steps], [1.0, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose([s.touchdown for s in plan.steps], [1.8, 2.8, 3.8, 4.8, 5.8])
    assert plan.end == pytest.approx(5.8 + 0.2 + 0.5)


def test_turning_in_place_turns_the_feet_about_their_midpoint():
    turn = math.radians(90)
    plan = plan_footsteps(LEFT, RIGHT, 10, stride=0.0, turn=turn)
    assert plan.steps[0].side == "left"  # the inner foot first
    final = plan.final_poses()
    for side, sign in (("left", 1.0), ("right", -1.0)):
        expected = [-sign * WIDTH / 2 * math.sin(turn), sign * WIDTH / 2 * math.cos(turn), turn]
        np.testing.assert_allclose(final[side], expected, atol=1e-12)
    # each step turns the centreline by turn / 10; the swing foot lands that much ahead
    yaws = [s.yaw for s in plan.steps[:-1]]
    np.testing.assert_allclose(np.diff(yaws), turn / 10, atol=1e-12)


def test_walking_on_an_arc_follows_its_chords():
    turn, stride, steps = math.radians(90), 0.2, 10
    plan = plan_footsteps(LEFT, RIGHT, steps, stride=stride, turn=turn)
    final = plan.final_poses()
    middle = (final["left"][:2] + final["right"][:2]) / 2
    # N chords of length `stride` on a circle, each turning by turn / N
    delta = turn / steps
    radius = stride / (2 * math.sin(delta / 2))
    np.testing.assert_allclose(middle, [radius * math.sin(turn), radius * (1 - math.cos(turn))],
                               atol=1e-12)


def test_sideways_the_feet_never_come_closer_than_the_width():
    lateral = 0.05
    plan = plan_footsteps(LEFT, RIGHT, 5, stride=0.0, lateral=lateral)
    assert plan.steps[0].side == "left"
    poses = {"left": np.array(LEFT), "right": np.array(RIGHT)}
    for step in plan.steps:
        poses[step.side] = step.pose
        assert poses["left"][1] - poses["right"][1] >= WIDTH - 1e-12
        np.testing.assert_allclose([poses["left"][0], poses["right"][0]], 0.0)
    assert poses["left"][1] - poses["right"][1] == pytest.approx(WIDTH)
    assert poses["right"][1] > 3 * lateral


def test_zmp_reference_through_the_stance_soles():
    plan = plan_footsteps(LEFT, RIGHT, 2, stride=0.2, single_support=0.8, double_support=0.2,
                          start=1.0, settle=0.5)
    centres = {"left": (-0.005, 0.0), "right": (-0.005, 0.0)}
    start_point = (0.01, 0.0)
    t = np.array([0.2, 1.4, 1.9, 2.4, 3.4, plan.end])
    zmp = plan.zmp_reference(t, centres, start_point)
    zmp[np.abs(zmp) < 1e-12] = 0.0
    np.testing.assert_allclose(zmp[0], start_point)
    np.testing.assert_allclose(zmp[1], [-0.005, 0.085])  # right swings: on the left sole
    np.testing.assert_allclose(zmp[2], [(-0.005 + 0.195) / 2, 0.0])  # halfway to the right
    np.testing.assert_allclose(zmp[3], [0.195, -0.085])  # left swings: on the right sole
    np.testing.assert_allclose(zmp[4], [0.395, 0.085])  # closing step: on the left sole
    np.testing.assert_allclose(zmp[5], [0.41, 0.0])  # between the feet, start offset kept


@pytest.mark.parametrize("kwargs, culprit", [
    ({"steps": 0}, "steps"), ({"steps": 2.5}, "steps"), ({"stride": float("nan")}, "stride"),
    ({"single_support": 0.0}, "single_support"), ({"settle": -1.0}, "settle"),
    ({"first": "middle"}, "first"),
])
def test_bad_input_names_the_culprit(kwargs, culprit):
    options = {"steps": 2}
    options.update(kwargs)
    with pytest.raises(ValueError, match=culprit):
        plan_footsteps(LEFT, RIGHT, **options)


def test_bad_poses():
    with pytest.raises(ValueError, match="left"):
        plan_footsteps((0.0, 0.0), RIGHT, 2)
    with pytest.raises(ValueError, match="same place"):
        plan_footsteps(RIGHT, RIGHT, 2)
