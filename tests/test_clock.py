"""The clock of compiled code (:mod:`dynstack._clock`) is ``time.perf_counter``'s."""

import time

from numba import njit

from dynstack._clock import monotonic_seconds


@njit(cache=False)
def _timed_sum(n):
    start = monotonic_seconds()
    total = 0.0
    for i in range(n):
        total += i ** 0.5
    return monotonic_seconds() - start, total


def test_compiled_readings_fall_between_perf_counter_readings():
    monotonic_seconds()  # compiled or loaded
    for _ in range(100):
        before = time.perf_counter()
        reading = monotonic_seconds()
        after = time.perf_counter()
        assert before <= reading <= after


def test_a_compiled_interval_is_measured_inside_the_call():
    _timed_sum(10)
    before = time.perf_counter()
    inside, _ = _timed_sum(2_000_000)
    outside = time.perf_counter() - before
    assert 0.0 < inside <= outside
