"""The armctl LeRobot teleoperators' logic, without LeRobot: a hand-moved leader, armctl's
jog keys through IK, and both feeding the `armctl` robot."""

from __future__ import annotations

import math

import numpy as np
import pytest
from lerobot_robot_armctl.follower import ArmctlFollower
from lerobot_teleoperator_armctl.keyboard import ArmctlKeyboardJog
from lerobot_teleoperator_armctl.keys import decode_keys
from lerobot_teleoperator_armctl.leader import ArmctlLeaderArm

from armctl.errors import CommError, ConfigError
from armctl.sim import SimClock


@pytest.fixture
def follower():
    f = ArmctlFollower("so101", "sim", open_kwargs={"clock": SimClock()})
    f.connect(start_loop=False)
    yield f
    f.disconnect()


def test_leader_is_read_with_torque_off_and_the_follower_follows(follower):
    clock = follower.arm.clock
    leader = ArmctlLeaderArm("so101", "sim", open_kwargs={"clock": clock})
    leader.connect()
    try:
        assert not leader.arm.torque_enabled
        assert not any(s.torque for s in leader.arm.sim.bus.all_servos())
        assert list(leader.action_features()) == list(follower.action_features())
        pan = leader.arm.sim.servo("shoulder_pan")
        elbow = leader.arm.sim.servo("elbow_flex")
        start_elbow = elbow.position
        dt = follower.streamer.dt
        for k in range(150):  # a hand sweeps the leader for 3 s, LeRobot reads it at 30 fps
            t = k * dt
            pan.move_by_hand(2048 + 400 * math.sin(t))
            elbow.move_by_hand(start_elbow - 150 * t)
            if k % 2 == 0:
                follower.send_action(leader.get_action())
            follower.streamer.step()
            clock.advance(dt)
        want = leader.get_action()
        follower.send_action(want)
        for _ in range(100):  # the hand lets go; the follower settles
            follower.streamer.step()
            clock.advance(dt)
        got = follower.get_observation()
        for key in want:
            tol = 1.0 if key != "gripper.pos" else 0.5
            assert got[key] == pytest.approx(want[key], abs=tol), key
        assert want["shoulder_pan.pos"] == pytest.approx(math.degrees(400 * math.sin(2.98) *
                                                                      2 * math.pi / 4096),
                                                         abs=0.2)
    finally:
        leader.disconnect()


def test_keyboard_jogs_the_tool_in_x_through_ik(follower):
    jog = ArmctlKeyboardJog("so101", read_terminal=False)
    jog.connect()
    clock = follower.arm.clock
    try:
        before = jog.get_action()  # attaches to the live follower, starts at its pose
        assert before == pytest.approx(follower.send_action(before))
        start = follower.arm.fk(follower.arm.joints())[:3, 3]
        step, _angular = jog.jog.steps  # one tap of the armctl.KeyJog underneath (m)
        for _ in range(5):  # five taps of q: +X, one step each
            assert jog.press("q")
            for _ in range(20):
                jog.jog.tick()
                follower.send_action(jog.get_action())
                follower.streamer.step()
                clock.advance(follower.streamer.dt)
        for _ in range(50):
            follower.streamer.step()
            clock.advance(follower.streamer.dt)
        end = follower.arm.fk(follower.arm.joints())[:3, 3]
        assert end[0] - start[0] == pytest.approx(5 * step, abs=0.3e-3)
        assert np.abs(end[1:] - start[1:]).max() < 0.5e-3
        assert not jog.press("ctrl+c") and not jog.press("F13")
        assert jog.press("z")  # the gripper (open at the start) closes one step of 10 %
        jog.jog.tick()
        # the jog's opening is LeRobot's 0..100 over 100: one step is 10 LeRobot %
        assert jog.get_action()["gripper.pos"] == pytest.approx(before["gripper.pos"] - 10.0,
                                                                abs=0.1)
    finally:
        jog.disconnect()


def test_keyboard_without_an_armctl_robot_says_what_to_do():
    jog = ArmctlKeyboardJog("koch", read_terminal=False)
    jog.connect()
    with pytest.raises(ConfigError, match=r"--robot\.type=armctl --robot\.arm=koch"):
        jog.get_action()
    jog.disconnect()


def test_terminal_bytes_become_jog_key_names():
    assert decode_keys(b"qA \x1b[A\x1b[1;2B\x1b[5~+[!") == [
        "q", "A", "space", "up", "shift+down", "pageup", "plus", "left_square_bracket",
        "exclamation_mark"]


def test_a_lost_leader_reading_repeats_the_last_one_then_stops():
    leader = ArmctlLeaderArm("so101", "sim", open_kwargs={"clock": SimClock()})
    leader.connect()
    try:
        first = leader.get_action()
        gripper = leader.arm.sim.servo("gripper")
        gripper.faults.drop("read", count=3)  # one reading: the bus's retries are used up
        assert leader.get_action() == first and leader._failures == 1
        assert leader.get_action() == first and leader._failures == 0  # it answers again
        limit = leader.cfg.safety.max_consecutive_failures
        gripper.faults.drop("read", count=3 * limit)
        for _ in range(limit - 1):
            leader.get_action()
        with pytest.raises(CommError, match="gripper"):
            leader.get_action()
    finally:
        leader.disconnect()
