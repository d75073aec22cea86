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


@pytest.mark.slow
@pytest.mark.parametrize("name", DESK_ARMS)
def test_the_jog_driven_into_an_obstacle_stops_before_a_servo_overloads(name):
    from armctl.jog.keymap import KeyAction
    from armctl.jog.session import open_session
    from armctl.sim.physics.mjcf import BoxObject

    s = open_session(name, port="sim", clock=SimClock(), physics=True)
    try:
        c, arm = s.controller, s.arm
        s.loop.run_for(0.3)
        P = c.snapshot.pose
        table = arm.cfg.safety.table_z or 0.0
        top = P[2, 3] - 0.01  # m: a block just under the tool
        # 2 kg: the SO-101's leaning jaw tip (a small face, stiff friction) tipped a 0.5 kg
        # block 6.5 cm tall over and jogged past it to the table's clamp
        arm.sim.world.place("block", BoxObject((0.06, 0.06, top - table), 2.0,
                                               (P[0, 3], P[1, 3], table + (top - table) / 2)))
        c.press(KeyAction("set_speed", value=(1.0,)))

        def press_down(seconds: float, until_stopped: bool = False) -> None:  # -Z held
            for _ in range(round(seconds / 0.02)):
                c.press(KeyAction("move", axis=2, sign=-1))
                s.loop.run_for(0.02)
                if until_stopped and c.stopped:
                    return

        press_down(6.0, until_stopped=True)  # simulated s: far enough to reach the table
        assert c.last_refusal is not None and c.last_refusal.code == "BLOCKED", c.last_refusal
        assert any(j in c.last_refusal.message for j in arm.names)
        assert c.stopped  # latched, holding where it stopped (r resumes)
        sent, z = c.goals_sent, c.snapshot.pose[2, 3]
        press_down(2.2)  # the key still held: no goal further in, and no servo gives up
        assert c.goals_sent == sent and c.last_refusal.code == "BLOCKED"
        assert c.snapshot.pose[2, 3] > top - 0.005  # m: on the block, not through it
        assert not [j for j, i in arm.sim.ids.items() if arm.sim.bus.servo(i).hardware_error]
        # held where it stopped: the goal now held is where the joints were when it stopped,
        # so the arm settles onto the block under its own weight once more (5-10 mm on the
        # SO-101 and WX250s: docs/sim.md, a sagging arm's hold at the end of a move)
        assert abs(c.snapshot.pose[2, 3] - z) < 0.012
    finally:
        s.close()
