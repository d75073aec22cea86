"""A link that stops is a stop: the served arm holds when its driving client goes silent
(killed, or frozen), says so in its state, and another client can take over."""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
import pytest

from armctl import Arm, MotionRefusedError
from armctl.remote.watchdog import Lease, default_timeout
from tests.remote.conftest import ROOT, Served, env

HOME = np.array([0.0, -1.0, 1.0, 0.8, 0.0])
FAR = np.array([1.5, -1.0, 1.0, 0.8, 0.0])  # 1.5 rad away: many seconds at speed 0.1
WAIT = 30.0  # s: generous bound for anything to happen on a loaded machine

STREAMER = """
import sys, time, numpy as np
from armctl import Arm
arm = Arm.remote(sys.argv[1], arm="so101", timeout=30.0)  # a hang guard: a loaded host
print("streaming", arm.client_id, flush=True)
while True:
    arm.stream_goal(np.array([1.5, -1.0, 1.0, 0.8, 0.0]), speed=0.1)
    time.sleep(0.02)
"""

MOVER = """
import sys, numpy as np
from armctl import Arm
arm = Arm.remote(sys.argv[1], arm="so101", timeout=30.0)  # a hang guard: a loaded host
print("moving", arm.client_id, flush=True)
try:
    arm.move_joints(np.array([1.5, -1.0, 1.0, 0.8, 0.0]), speed=0.05)
    print("finished", flush=True)
except Exception as exc:
    print("raised", type(exc).__name__, exc, flush=True)
"""


def _until(what: Callable[[], bool], message: str) -> None:
    deadline = time.monotonic() + WAIT
    while not what():
        assert time.monotonic() < deadline, message
        time.sleep(0.02)


def _client(script: str, endpoint: str) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([sys.executable, "-c", script, endpoint], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, env=env(), cwd=ROOT)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    if len(line.split()) != 2:
        proc.kill()
        raise AssertionError(f"client did not start:\n{line}{proc.stdout.read()}")
    first = line.split()
    return proc, first[1]


def _assert_holds(watcher) -> np.ndarray:
    """The arm stands still at goal = present, well short of the far target."""
    st = watcher.last_state()
    time.sleep(0.5)
    later = watcher.last_state()
    np.testing.assert_allclose(later.goal, st.goal, atol=1e-9)  # no old velocity continues
    np.testing.assert_allclose(later.joints, later.goal, atol=0.01)
    assert later.joints[0] < FAR[0] - 0.3
    return later.joints


def test_a_killed_streaming_client_leaves_the_arm_holding_and_free(watched: Served) -> None:
    with Arm.remote(watched.endpoint, arm="so101") as watcher:
        s = watched
        proc, client = _client(STREAMER, s.endpoint)
        try:
            _until(lambda: watcher.last_state().driver == client
                   and watcher.last_state().joints[0] > 0.02, "the streaming client never drove")
            with pytest.raises(MotionRefusedError, match="another client"):
                watcher.move_joints(HOME)
        finally:
            proc.kill()
            proc.wait(30)
        _until(lambda: watcher.last_state().held is not None, "the watchdog never held the arm")
        st = watcher.last_state()
        assert "watchdog" in st.held and client in st.held and "0.30 s" in st.held
        assert st.driver is None and not st.streaming
        _assert_holds(watcher)
        assert watcher.move_joints(HOME, speed=1.0).settled  # a new client takes over
        assert watcher.last_state().held is None


def test_a_frozen_client_s_move_is_held_and_it_learns_why_when_it_wakes(watched: Served) -> None:
    s = watched
    with Arm.remote(s.endpoint, arm="so101") as homing:
        homing.move_joints(HOME, speed=1.0)  # from home, whatever ran before
    with Arm.remote(s.endpoint, arm="so101") as watcher:
        proc, client = _client(MOVER, s.endpoint)
        try:
            _until(lambda: watcher.last_state().moving and watcher.last_state().driver == client,
                   "the client's move never started")
            proc.send_signal(signal.SIGSTOP)  # the program freezes: no word from it any more
            _until(lambda: watcher.last_state().held is not None, "the watchdog never held")
            assert not watcher.last_state().moving
            _assert_holds(watcher)
            proc.send_signal(signal.SIGCONT)
            out, _ = proc.communicate(timeout=WAIT)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(30)
        assert "raised SafetyError" in out and "watchdog" in out, out


# --------------------------------------------------------------------------- the lease logic
class FakeTime:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_lease_one_driver_until_it_is_silent_longer_than_the_watchdog() -> None:
    now = FakeTime()
    lease = Lease(0.1, now=now)
    lease.claim("a")
    with pytest.raises(MotionRefusedError, match="another client"):
        lease.claim("b")
    now.t += 0.09
    lease.seen("a")
    now.t += 0.09
    assert lease.expired() is None  # a heartbeat within the watchdog time keeps it
    with pytest.raises(MotionRefusedError):
        lease.claim("b")
    now.t += 0.02  # 0.11 s since a's last word
    assert lease.expired() == "a" and "client a silent for more than 0.10 s" in lease.tripped
    assert lease.owner is None and lease.expired() is None
    lease.claim("b")  # a new client takes over; the note is cleared
    assert lease.owner == "b" and lease.tripped is None
    assert lease.release("a") is False and lease.release("b") is True


def test_default_watchdog_is_a_few_control_periods() -> None:
    assert default_timeout(50.0) == pytest.approx(0.1)
    assert default_timeout(100.0) == pytest.approx(0.05)
    with pytest.raises(ValueError):
        Lease(0.0)
