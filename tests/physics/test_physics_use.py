"""What armctl's own ways of ending and of moving do on a physics arm: the exit policy that
lowers the arm before torque goes off (and why: a raised release drops it), leader-follower
with physics on both arms, the jog driven into an obstacle. Stepped clock throughout."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl import Arm
from armctl.clock import SimClock

DESK_ARMS = ["so101", "koch", "wx250s", "px100", "omx"]


def _fall(arm: Arm, seconds: float = 0.5) -> float:
    """How far (m) the tool of a closed physics arm drops in the next ``seconds``."""
    w, clock = arm.sim.world, arm.sim.clock
    z = w.tool_pose()[2, 3]
    clock.advance(seconds)
    w.advance_to(clock.now())
    return float(z - w.tool_pose()[2, 3])


@pytest.mark.parametrize("name", DESK_ARMS)
def test_park_then_release_lowers_the_arm_first_a_raised_release_drops_it(name):
    drops = {}
    for policy in ("release", "park_then_release"):
        arm = Arm.open(name, clock=SimClock(), physics=True, on_exit=policy)
        arm.sim.clock.advance(0.2)
        assert arm.is_raised()  # at home, holding itself up against gravity
        said = arm.close()
        assert said.startswith(policy), said  # sagging short of park still releases
        assert not any(s.torque for s in arm.sim.bus.all_servos())
        drops[policy] = _fall(arm)
    assert drops["release"] > 0.03  # m: torque off while raised lets it fall
    assert drops["park_then_release"] < 0.5 * drops["release"], drops


def _wave(t: float, n: int) -> np.ndarray:
    """A hand's motion over 1 s (rad offsets from home per joint), then still."""
    s = min(t, 1.0)
    w = 0.5 - 0.5 * math.cos(math.pi * s)
    return w * np.array([0.3, -0.15, 0.2, 0.1, 0.2, 0.1][:n])


@pytest.mark.parametrize("name", DESK_ARMS)
def test_leader_follower_with_physics_on_both_arms(name):
    clock = SimClock()
    follower = Arm.open(name, clock=clock, physics=True)
    home = np.asarray(follower.cfg.poses["home"], dtype=float)
    leader = Arm.open(name, clock=clock, physics=True, torque=False, sim_start=home)
    try:
        entries = [leader.driver.cal[n] for n in leader.names]
        t0 = clock.now()

        def hand(_res):  # the leader is limp: a hand carries it against gravity every tick
            for e, v in zip(entries, home + _wave(clock.now() - t0, len(entries))):
                leader.sim.bus.move_by_hand(e.servo_id, e.calibration.ticks_unclamped(float(v)))

        follower.executor.on_tick = hand
        status = follower.follow(leader, duration=1.6)
        follower.executor.on_tick = None
        # the follower asks for the leader's pose: the base exactly (gravity spares it), the
        # rest within what the limp leader drops under gravity between the hand's touches
        goal = follower.motion.goal()
        assert abs(goal[0] - home[0] - 0.3) < 0.01  # rad
        assert np.abs(goal - home - _wave(1.0, len(goal))).max() < math.radians(8)
        assert status.lag_rad < math.radians(6)  # the same drop, as the follower sees it
        # ... and its servos hold that pose up, sagging by their gain (< 3 deg)
        assert np.abs(follower.joints() - goal).max() < math.radians(3)
    finally:
        follower.close(policy="hold")
        leader.close()
