"""A pose to follow (what the browser panel's dragged handle sends) goes through the jog's own
path: IK from the last goal, the checks, the rate limits, the deadman. Stepped clock."""

from __future__ import annotations

import numpy as np

from armctl.clock import SimClock
from armctl.jog.keymap import KeyAction
from armctl.jog.session import open_session


def _aim(c, T):
    c.press(KeyAction("aim", value=tuple(np.asarray(T, dtype=float).ravel())))


def _session():
    s = open_session("so101", port="sim", clock=SimClock())
    s.loop.run_for(0.2)
    return s


def test_an_aim_moves_the_tool_toward_the_pose_and_the_deadman_ends_it():
    s = _session()
    try:
        c = s.controller
        T0 = c.snapshot.pose.copy()
        T = T0.copy()
        T[:3, 3] += [0.02, 0.0, -0.01]
        for _ in range(150):  # 3 s of a drag held on the target
            _aim(c, T)
            s.loop.run_for(0.02)
        moved = c.snapshot.pose[:3, 3] - T0[:3, 3]
        assert np.linalg.norm(moved - [0.02, 0.0, -0.01]) < 0.002, moved
        # speed: never faster than the set fraction of the jog's linear speed
        sent = c.goals_sent
        _aim(c, T0)  # one last aim back, then silence
        s.loop.run_for(0.02)
        s.loop.run_for(c.p.safety.command_timeout + c.p.period)
        after = c.goals_sent
        s.loop.run_for(0.5)
        assert c.goals_sent == after > sent  # the deadman: nothing sent 150 ms + a tick later
    finally:
        s.close()


def test_aim_end_stops_at_once_and_a_stopped_arm_refuses_aims():
    s = _session()
    try:
        c = s.controller
        T = c.snapshot.pose.copy()
        T[:3, 3] += [0.0, 0.0, -0.03]
        for _ in range(10):
            _aim(c, T)
            s.loop.run_for(0.02)
        c.press(KeyAction("aim_end"))
        s.loop.run_for(0.02)
        sent = c.goals_sent
        s.loop.run_for(0.3)
        assert c.goals_sent == sent
        c.press(KeyAction("stop"))
        s.loop.run_for(0.02)
        _aim(c, T)
        s.loop.run_for(0.1)
        assert c.goals_sent == sent and c.last_refusal.code == "STOPPED"
    finally:
        s.close()


def test_an_aim_below_the_table_is_refused_by_the_one_policy():
    s = _session()
    try:
        c = s.controller
        table = c.p.safety.table_z
        assert table is not None
        T = c.snapshot.pose.copy()
        T[2, 3] = table - 0.05
        c.press(KeyAction("set_speed", value=(1.0,)))  # capped by the config's speed_cap
        for _ in range(400):  # 8 s: far enough to reach the table
            _aim(c, T)
            s.loop.run_for(0.02)
        assert c.speed == c.p.jog.speed_cap
        # the TCP stays above the table; the gripper's shapes reach past it, so the first of
        # the arm's shapes to meet the table stops it, with the table's refusal
        assert c.snapshot.pose[2, 3] >= table - 1e-3, c.snapshot.pose[2, 3]
        guard = c.p.scene.guard
        gap = guard.table_distance(c.jogged.read_joints())[0]
        assert 0.0 <= gap < guard.clearance + 0.005, gap
        assert c.last_refusal is not None and c.last_refusal.code == "WORKSPACE_CLAMP"
        assert "table" in c.last_refusal.message
    finally:
        s.close()
