"""armctl.clock.Rate: the one fixed-rate loop pacing (schedule, overrun policy, clock)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.clock import Rate, SimClock
from armctl.errors import ConfigError


def test_rate_ticks_on_the_schedule_of_a_stepped_clock():
    clock = SimClock(10.0)
    rate = Rate(50, clock)
    times = []
    for _ in range(5):
        clock.advance(0.004)  # the cycle's work takes 4 ms
        rate.sleep()
        times.append(clock.now())
    np.testing.assert_allclose(times, 10.0 + 0.02 * np.arange(1, 6), atol=1e-12)
    assert rate.overruns == 0 and rate.skipped == 0


def test_a_little_late_is_made_up_and_a_stall_never_bursts():
    clock = SimClock()
    rate = Rate(100, clock)
    clock.advance(0.015)  # 5 ms late: the next tick starts at once, the schedule stays
    rate.sleep()
    assert clock.now() == pytest.approx(0.015)
    rate.sleep()
    assert clock.now() == pytest.approx(0.02)
    clock.advance(1.0)  # a stall of a second: 99 ticks dropped, none run back to back
    rate.sleep()
    stalled = clock.now()
    rate.sleep()
    assert clock.now() - stalled == pytest.approx(0.01)
    assert rate.overruns == 2 and rate.skipped >= 98


def test_a_wait_woken_early_re_anchors_the_schedule():
    from armctl.clock import WallClock

    rate = Rate(10, WallClock())
    asked = []
    assert rate.sleep(lambda s: asked.append(s) or True)
    assert 0 < asked[0] <= 0.1
    assert rate.next_tick() - rate.start == pytest.approx(0.1)


@pytest.mark.parametrize("hz", [0, -5, float("nan"), float("inf")])
def test_a_rate_that_is_no_frequency_is_refused(hz):
    with pytest.raises(ConfigError, match="Hz"):
        Rate(hz, SimClock())
