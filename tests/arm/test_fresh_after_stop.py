"""After every stop of every kind, motion starts from where the arm is (issue 16.1).

Each stop kind (following error, servo fault, lost link, user stop) is followed by each
way of moving again (stream_goal, move_joints, a straight line). The executor's goal,
filters and following-error counter must be rebuilt from the present read back: the
first goal on the wire is within one per-tick step of where the servos are, and no
tick of the new motion needs the step limiter to hold back a jump toward an old goal.
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from armctl.errors import CommError, SafetyError, ServoFaultError

from .simtap import at_tick, home_plus

STOPS = ("following_error", "servo_fault", "lost_link", "user_stop")
MOVES = ("stream_goal", "move_joints", "line")


_home = home_plus
_on_tick = at_tick


def _stop(arm, kind):
    """Stop the arm mid-move the way ``kind`` says, then make it ready to move again."""
    target = _home(arm, [1.2, 0.3, -0.4, 0, 0])
    if kind == "following_error":
        servo = arm.sim.bus.servo(1)
        stuck = servo.get("present_position")
        arm.executor.on_tick = lambda res: servo.set("present_position", stuck)
        with pytest.raises(SafetyError, match="not following"):
            arm.move_joints(target, speed=1.0)
    elif kind == "servo_fault":  # on the Koch arm (Dynamixel 2.0: a reboot clears it)
        target = _home(arm, [0.4, 0.2, 0, 0, 0])
        _on_tick(arm, 6, lambda: arm.sim.bus.servo(2).faults.hardware_error("overheating"))
        with pytest.raises(ServoFaultError):
            arm.move_joints(target, speed=1.0)
        arm.executor.on_tick = None
        arm.recover()
    elif kind == "lost_link":
        _on_tick(arm, 8, lambda: arm.sim.bus.servo(4).faults.unplug())
        with pytest.raises(CommError):
            arm.move_joints(target, speed=1.0)
        arm.sim.bus.servo(4).faults.plug()
    else:
        reached = threading.Event()
        box = {}

        def hold_until_stopped():
            # The motion thread runs the stepped clock as fast as it can: it waits here, at
            # tick 12, until the user's stop is under way, so a loaded machine cannot let
            # the move end before the stop (the test would then prove nothing).
            reached.set()
            deadline = time.monotonic() + 30
            while not (box.get("h") is not None and box["h"].cancelled):
                assert time.monotonic() < deadline, "the stop never came"
                time.sleep(0.001)

        _on_tick(arm, 12, hold_until_stopped)
        box["h"] = handle = arm.move_joints(target, speed=1.0, wait=False)
        assert reached.wait(30)
        arm.stop()
        assert handle.wait(30).cancelled
    arm.executor.on_tick = None
    # Let the servos come to rest wherever the stop left them.
    arm.clock.sleep(0.5)


def _move_again(arm, how, ticks):
    arm.executor.on_tick = ticks.append
    if how == "stream_goal":
        goal = arm.joints() + np.array([0.3, 0, 0, 0, 0])
        for _ in range(10):
            arm.stream_goal(goal)
            arm.clock.sleep(arm.executor.dt)
    elif how == "move_joints":
        arm.move_joints(arm.joints() + np.array([-0.3, 0, 0, 0, 0]), speed=1.0)
    else:
        arm.move_relative(dxyz=(0.0, 0.0, 0.02), path="line")
    arm.executor.on_tick = None


@pytest.mark.parametrize("how", MOVES)
@pytest.mark.parametrize("kind", STOPS)
def test_after_every_stop_motion_starts_where_the_arm_is(open_sim, kind, how):
    arm, tap = open_sim("koch" if kind == "servo_fault" else "so101")
    _stop(arm, kind)
    n = len(tap.goal_joints(arm))
    ticks: list = []
    _move_again(arm, how, ticks)
    goals, present = tap.goal_joints(arm, with_present=True)
    assert len(goals) > n
    tick = max(arm.driver.cal[j].calibration.radians_per_tick for j in arm.names)
    first_step = np.abs(goals[n] - present[n])
    assert np.all(first_step <= arm.executor.step_limit + tick), (
        f"first goal after the stop is {np.degrees(first_step.max()):.1f} deg from present")
    # Nothing had to be held back by the step limiter: the motion began at the present.
    assert not [c for r in ticks[:5] for c in r.clamps if c.rule == "step"]
