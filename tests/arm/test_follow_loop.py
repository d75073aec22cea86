"""The one follow loop (teach_ops.follow_loop): "send one goal" at a fixed rate on any clock,
local or remote; a stepped clock makes it deterministic."""

from __future__ import annotations

import logging
from types import SimpleNamespace

import numpy as np
import pytest

from armctl.clock import SimClock
from armctl.motion.teach_ops import follow_loop


def _follower(clock):
    sent = []

    def send(goal):
        sent.append((clock.now(), goal.copy()))
        return SimpleNamespace(present=goal - 0.01, clamps=[])

    return sent, send


def test_one_goal_per_period_on_the_followers_clock_then_it_holds():
    clock = SimClock()
    sent, send = _follower(clock)
    holds = []
    statuses = []
    status = follow_loop(lambda: np.array([clock.now(), 0.0]), send, lambda: holds.append(1),
                         rate_hz=50, clock=clock, duration=1.0, on_status=statuses.append)
    times = np.array([t for t, _ in sent])
    np.testing.assert_allclose(np.diff(times), 0.02, atol=1e-9)
    assert len(sent) == 50 and holds == [1]
    assert status.rate_hz == pytest.approx(50, rel=1e-6)
    assert statuses and statuses[-1].lag_rad == pytest.approx(0.01)


def test_a_hold_that_fails_is_logged_and_the_status_still_returned(caplog):
    clock = SimClock()
    _sent, send = _follower(clock)

    def hold():
        raise OSError("link gone")

    with caplog.at_level(logging.WARNING):
        status = follow_loop(lambda: np.zeros(2), send, hold, rate_hz=10, clock=clock,
                             duration=0.5)
    assert status.ticks == 5
    assert "holding the follower failed (OSError: link gone)" in caplog.text
