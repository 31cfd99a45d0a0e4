"""The ``hip_arms`` stack beats the capture-point bound where the ``hip`` stack does not:
the waist on its full soles, with the pressure margin, pushed to its left past the
bound (docs/robustness.md, "Waist, RED, hip strategy with the arms")."""

from dynstack.sweep import Variation
from dynstack.sweep.run_one import run_variation

#: N for 0.1 s to the left: 1.03 of the bound (46.1 N·s, the rows' ``capture_bound``),
#: between the hip stack's limit (0.91) and the largest push below which every push
#: scanned survives with hip_arms (1.04)
FORCE = 475.0


def _pushed_left(stack: str) -> dict:
    row = run_variation(Variation(support="sole", f_min=5.0, stack=stack, duration=1.5,
                                  push_force=FORCE, push_direction=90.0))
    assert row["error"] is None
    return row


def test_hip_arms_survives_a_push_past_the_capture_bound():
    arms, hip = _pushed_left("hip_arms"), _pushed_left("hip")
    # the bound is the robot's own (COM and soles at the push start)
    assert 1.0 < arms["bound_fraction"] < 1.04
    assert 1.0 < hip["bound_fraction"] < 1.04
    assert arms["survived"], arms["reason"]
    assert not hip["survived"]
