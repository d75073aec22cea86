"""The gripper streams with the joints, through the Arm's own loop (issue 23, item 8):
``stream_goal(q, gripper=...)`` moves it in the same cycle at no more than its max
velocity, inside its limits, and reports where it is."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.errors import ArgumentError


def test_the_gripper_streams_with_the_joints_at_its_max_velocity(open_sim):
    arm, _ = open_sim("so101", torque=True)
    q = np.asarray(arm.joints())
    g = arm.cfg.gripper
    start = arm.read_gripper()
    step = g.max_velocity / arm.cfg.safety.control_rate_hz
    seen = [start]
    for _ in range(int(0.5 * arm.cfg.safety.control_rate_hz)):
        res = arm.stream_goal(q, gripper=g.limits[0] - 1.0)  # past its closed end: clipped
        seen.append(res.gripper)
        arm.clock.advance(1.0 / arm.cfg.safety.control_rate_hz)  # one control period
    present = np.array([s for s in seen if s is not None])
    moves = np.abs(np.diff(present))
    assert np.median(moves) <= step + 2e-3  # the goal moves at max_velocity, no faster
    assert moves.max() <= 1.25 * step  # (the servo catching up its first lag, no more)
    assert seen[-1] < start - 0.1  # and it did close
    assert arm.read_gripper() >= g.limits[0] - 1e-3


def test_an_arm_without_a_gripper_refuses_a_gripper_goal(open_sim):
    arm, tap = open_sim("ur5", torque=True)
    before = len(tap.writes())
    with pytest.raises(ArgumentError, match="no gripper"):
        arm.stream_goal(arm.joints(), gripper=0.5)
    assert len(tap.writes()) == before
