"""The jog controller's parts on their own: the latch's tripped key, the settings' bounds, the
inbox's urgency, the read schedule and the status counters (stepped times, no arm)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.clock import SimClock
from armctl.config import load_config
from armctl.jog.inbox import Inbox
from armctl.jog.jogged_arm import JointHealth
from armctl.jog.keymap import KeyAction
from armctl.jog.latch import TORQUE_OFF, SafetyLatch
from armctl.jog.params import JogParams
from armctl.jog.reads import HEALTH_MAX_AGE, STATE_READ_HZ, PresentReads
from armctl.jog.settings import SPEED_MIN, JogSettings
from armctl.jog.status import JogStatus

KEY = ("cart", 0, 1, False)


def test_the_latch_ignores_the_tripped_key_while_held_and_forgets_it_on_a_fresh_press():
    latch = SafetyLatch(command_timeout=0.2)
    assert latch.blocked() is None
    latch.trip(KEY, 1.0)
    assert latch.still_held(KEY, 1.15)  # an autorepeat
    assert latch.still_held(KEY, 1.30)  # still held: each event renews it
    assert not latch.still_held(KEY, 1.60)  # released, pressed again: a new motion
    assert not latch.still_held(KEY, 1.65)  # ... and forgotten
    latch.trip(KEY, 2.0)
    assert not latch.still_held(("cart", 1, 1, False), 2.05)  # another key
    assert not latch.still_held(KEY, 2.1)


def test_the_latch_says_why_motion_is_refused():
    latch = SafetyLatch(command_timeout=0.2)
    assert latch.latch("STOPPED", "STOP") == ("STOPPED", "STOP")
    assert latch.blocked() == ("STOPPED", "STOP")
    latch.stopped = False
    latch.torque_on = False
    assert latch.blocked() == TORQUE_OFF


@pytest.fixture(scope="module")
def params():
    return JogParams.from_config(load_config("so101"))


def test_the_speed_stays_within_its_floor_and_the_configs_cap(params):
    s = JogSettings(params)
    cap = params.jog.speed_cap
    for _ in range(40):
        s.nudge_speed(+1)
    assert s.speed == pytest.approx(cap)
    assert "(config cap)" in s.nudge_speed(+1)
    for _ in range(40):
        s.nudge_speed(-1)
    assert s.speed == pytest.approx(SPEED_MIN)
    s.set_speed(-3.0)
    assert s.speed == SPEED_MIN


def test_steps_and_speeds_follow_the_settings(params):
    s = JogSettings(params)
    jog = params.jog
    for _ in range(10):
        s.nudge_step(+1)
    assert s.step_index == len(jog.linear_steps) - 1
    s.nudge_step(-100)
    assert s.step_index == 0
    assert s.step(("cart", 0, 1, False)) == jog.linear_steps[0]
    assert s.step(("cart", 4, 1, False)) == jog.angular_steps[0]
    assert s.step(("cart", 0, 1, True)) == jog.linear_steps[-1]  # coarse: the largest
    s.set_speed(0.2)
    assert s.speed_for(("cart", 0, 1, False)) == pytest.approx(0.2 * jog.linear_speed)
    assert s.speed_for(("cart", 0, 1, True)) == pytest.approx(
        min(0.4, jog.speed_cap) * jog.linear_speed)
    assert s.speed_for(("joint", 1, 1, False)) == pytest.approx(
        0.2 * min(jog.joint_speed, float(params.max_velocity[1])))
    assert s.toggle_mode() == "joint mode" and s.mode == "joint"
    assert s.select(2).endswith(params.joint_names[2]) and s.selected_joint == 2


def test_the_inbox_hands_over_in_order_and_names_a_queued_stop():
    box = Inbox()
    assert box.urgency() is None
    box.put(1.0, KeyAction("arrow", axis=0, sign=1))
    assert box.urgency() is False
    box.put(2.0, KeyAction("stop"))
    assert box.urgency() is True
    assert [t for t, _a in box.take()] == [1.0, 2.0] and box.urgency() is None
    box.request_exit()
    assert box.exit_pending and not box.abort.is_set()
    box.request_exit()  # a second request aborts a park under way
    assert box.abort.is_set()
    box.exit_done = True
    assert not box.exit_pending


class _Reads:
    def __init__(self):
        self.joints = self.health = 0

    def read_joints(self):
        self.joints += 1
        return np.zeros(2)

    def read_health(self):
        self.health += 1
        return [JointHealth(), JointHealth()]


def test_present_reads_keep_their_schedule_and_health_waits_for_a_still_tick():
    arm, reads = _Reads(), PresentReads(np.ones(2), 2)
    reads.hz = 100.0
    period = 0.01
    for k in range(100):  # 1 s moving at 100 Hz: every tick reads
        reads.tick(arm, k * period, moving=True, period=period)
    assert arm.joints == 100
    assert arm.health == 1  # the first tick; then moving defers it ...
    for k in range(100, int(100 * (HEALTH_MAX_AGE + 0.5))):
        reads.tick(arm, k * period, moving=True, period=period)
    assert arm.health == 2  # ... up to HEALTH_MAX_AGE
    arm.joints = 0
    t0 = 10.0
    for k in range(100):  # 1 s still: the screen's rate only
        reads.tick(arm, t0 + k * period, moving=False, period=period)
    assert arm.joints == pytest.approx(STATE_READ_HZ, abs=1)
    assert np.all(reads.read_now(arm) == 0.0)


def test_the_status_counts_goals_and_the_latency_of_the_event_they_serve():
    clock = SimClock()
    st = JogStatus(clock)
    st.awaiting(0.0)
    clock.advance(0.004)
    st.sent()
    st.sent()  # the next goal serves no new event
    assert st.goals_sent == 2 and list(st.latencies) == [pytest.approx(0.004)]
    st.refuse("JOINT_BOUND", "at its limit")
    assert (st.code, st.message) == ("JOINT_BOUND", "at its limit")
    assert st.last_refusal is not None and st.last_refusal.t == pytest.approx(0.004)
