"""The pure safety rules: clamps reported, limits never crossed, faults named."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from armctl.errors import JointLimitError, SafetyError, ServoFaultError
from armctl.motion.safety import (
    FollowingErrorMonitor,
    GoalFilter,
    HealthMonitor,
    RateLimiter,
    SoftLimits,
    StepLimiter,
    Workspace,
)

NAMES = ("pan", "lift", "elbow")
LO = np.array([-1.0, -0.5, 0.0])
HI = np.array([1.0, 0.5, 2.0])


def test_soft_limit_clamp_is_reported():
    soft = SoftLimits(NAMES, LO, HI)
    q, clamps = soft.clamp(np.array([1.5, 0.0, -0.1]))
    np.testing.assert_allclose(q, [1.0, 0.0, 0.0])
    assert [(c.joint, c.rule) for c in clamps] == [("pan", "soft_limit"), ("elbow", "soft_limit")]
    assert clamps[0].requested == 1.5 and clamps[0].applied == 1.0


def test_soft_limit_check_names_joint_and_degrees():
    soft = SoftLimits(NAMES, LO, HI)
    with pytest.raises(JointLimitError, match=r"lift = 45.8 deg .*\[-28.6 deg, 28.6 deg\]") as e:
        soft.check(np.array([0.0, 0.8, 1.0]))
    assert e.value.joint == "lift"


def test_step_limiter():
    step = StepLimiter(NAMES, 0.1)
    q, clamps = step.limit(np.zeros(3), np.array([0.05, 0.5, -0.3]))
    np.testing.assert_allclose(q, [0.05, 0.1, -0.1])
    assert {c.joint for c in clamps} == {"lift", "elbow"}


def _run_limiter(lim, target, n):
    out = [lim.position.copy()]
    for _ in range(n):
        q, _ = lim.limit(target)
        out.append(q)
    return np.array(out)


def test_rate_limiter_reaches_far_target_without_overshoot():
    dt = 0.02
    lim = RateLimiter(NAMES, [1.0, 2.0, 0.5], [4.0, 4.0, 1.0], dt)
    lim.reset(np.zeros(3))
    target = np.array([0.9, -0.4, 1.5])
    q = _run_limiter(lim, target, 600)
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.all(np.abs(v) <= np.array([1.0, 2.0, 0.5]) + 1e-9)
    assert np.all(np.abs(a) <= np.array([4.0, 4.0, 1.0]) + 1e-6)
    np.testing.assert_allclose(q[-1], target, atol=1e-12)
    # No overshoot on any joint.
    assert np.all(q[:, 0] <= 0.9 + 1e-12) and np.all(q[:, 1] >= -0.4 - 1e-12)
    assert lim.at_rest


def test_rate_limiter_idempotent_at_rest():
    lim = RateLimiter(NAMES, [1, 1, 1], [1, 1, 1], 0.01)
    lim.reset(np.array([0.1, 0.2, 0.3]))
    q, clamps = lim.limit(np.array([0.1, 0.2, 0.3]))
    np.testing.assert_allclose(q, [0.1, 0.2, 0.3])
    assert clamps == []


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.floats(-3, 3), min_size=3, max_size=3), min_size=1, max_size=40))
def test_goal_filter_property_never_leaves_soft_limits_or_exceeds_step(commands):
    dt = 0.02
    flt = GoalFilter(SoftLimits(NAMES, LO, HI), RateLimiter(NAMES, [2, 2, 2], [20, 20, 20], dt),
                     StepLimiter(NAMES, math.radians(5)))
    flt.reset(np.array([0.0, 0.0, 1.0]))
    prev = np.array([0.0, 0.0, 1.0])
    prev_v = np.zeros(3)
    for cmd in commands:
        for _ in range(3):
            q, _ = flt.filter(np.array(cmd))
            assert np.all(q >= LO - 1e-12) and np.all(q <= HI + 1e-12)
            assert np.all(np.abs(q - prev) <= math.radians(5) + 1e-12)
            v = (q - prev) / dt
            assert np.all(np.abs(v) <= 2 + 1e-9)
            assert np.all(np.abs(v - prev_v) <= 20 * dt + 1e-6)
            prev, prev_v = q, v


def test_goal_filter_recovery_moves_inward_only():
    flt = GoalFilter(SoftLimits(NAMES, LO, HI), RateLimiter(NAMES, [1, 1, 1], [10, 10, 10], 0.02),
                     StepLimiter(NAMES, 0.05))
    start = np.array([1.2, 0.0, 1.0])  # pan starts beyond its soft max
    flt.reset(start)
    q, _ = flt.filter(np.array([1.5, 0.0, 1.0]))  # outward request: not followed
    assert q[0] <= 1.2 + 1e-12
    prev = q
    for _ in range(100):
        q, _ = flt.filter(np.array([0.5, 0.0, 1.0]))
        assert abs(q[0] - prev[0]) <= 0.05 + 1e-12  # no jump to the limit
        prev = q
    assert q[0] == pytest.approx(0.5)


def test_workspace_box_and_table():
    ws = Workspace(box=(np.array([-0.3, -0.3, 0.0]), np.array([0.3, 0.3, 0.4])), table_z=0.01)
    assert ws.violation([0.1, 0.1, 0.1]) is None
    assert "below the table" in ws.violation([0.1, 0.1, 0.005])
    assert "x = 350.0 mm" in ws.violation([0.35, 0.0, 0.1])
    with pytest.raises(SafetyError, match="point 2 of 3"):
        ws.check_points(np.array([[0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.5]]))


def test_following_error_needs_consecutive_ticks():
    mon = FollowingErrorMonitor(NAMES, 0.3, ticks=3)
    goal = np.array([0.0, 1.0, 0.0])
    assert mon.update(goal, np.array([0.0, 0.5, 0.0])) is None
    assert mon.update(goal, np.array([0.0, 0.9, 0.0])) is None  # back within: count resets
    assert mon.update(goal, np.array([0.0, 0.5, 0.0])) is None
    assert mon.update(goal, np.array([0.0, 0.5, 0.0])) is None
    assert mon.update(goal, np.array([0.0, 0.5, 0.0])) == 1
    msg = mon.error_message(1, goal, np.array([0.0, 0.5, 0.0]))
    assert "lift is not following" in msg


def test_health_thresholds():
    hm = HealthMonitor(warn_temperature_c=55, max_temperature_c=65, min_voltage_v=6.0,
                       max_voltage_v=13.0)
    assert hm.check(3, "elbow", temperature_c=40, voltage_v=12).warnings == ()
    assert "warm" in hm.check(3, "elbow", temperature_c=60).warnings[0]
    with pytest.raises(ServoFaultError, match="servo 3 \\(elbow\\) is at 70 C") as e:
        hm.check(3, "elbow", temperature_c=70)
    assert e.value.servo_id == 3 and e.value.flags == ["over_temperature"]
    with pytest.raises(ServoFaultError, match=r"5\.5 V"):
        hm.check(2, "lift", voltage_v=5.5)


def test_one_limit_policy_strict_and_may_only_move_away():
    from armctl.config_types import KeepOut
    from armctl.motion.safety import LimitPolicy

    soft = SoftLimits(NAMES, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0])
    ws = Workspace(table_z=0.0, keepout=KeepOut((0.0, 0.0), 0.05, 0.06))
    policy = LimitPolicy(soft, ws)
    out = np.array([0.0, 1.2, 0.0])
    assert policy.joint_violation(out) == 1  # strict: outside is outside
    assert policy.joint_violation(np.array([0.0, 1.1, 0.0]), start=out) is None  # back in
    assert policy.joint_violation(np.array([0.0, 1.3, 0.0]), start=out) == 1  # further out
    assert policy.clamp(np.array([0.0, 1.5, 0.0]), start=out)[0][1] == pytest.approx(1.2)
    assert policy.clamp(np.array([0.0, 1.5, 0.0]))[0][1] == pytest.approx(1.0)
    below, lower, higher = ([0.2, 0.0, z] for z in (-0.01, -0.02, -0.005))
    assert "below the table" in policy.tool_violation(below)
    assert policy.tool_violation(higher, start=below) is None
    assert "below the table" in policy.tool_violation(lower, start=below)
    inside, deeper = [0.03, 0.0, 0.03], [0.01, 0.0, 0.03]
    assert "keep-out around the base" in policy.tool_violation(inside)
    assert policy.tool_violation(inside, start=deeper) is None  # on the way out
    assert "keep-out" in policy.tool_violation(deeper, start=inside)


def test_the_jog_guard_and_the_arm_judge_with_the_same_policy(open_sim):
    from armctl.jog.checks import Guard
    from armctl.jog.params import JogParams

    arm, _tap = open_sim("so101")
    guard = Guard(arm.chain, JogParams.from_config(arm.cfg))
    arm_policy = arm.executor.policy
    rng = np.random.default_rng(3)
    lo, hi = arm.chain.limits[:, 0], arm.chain.limits[:, 1]
    for _ in range(300):
        q0 = lo + (hi - lo) * rng.random(arm.dof)
        q1 = q0 + rng.normal(0.0, 0.2, arm.dof)
        assert guard.limit_crossing(q0, q1) == arm_policy.joint_violation(q1, start=q0)
        np.testing.assert_array_equal(guard.clip_goal(q0, q1), arm_policy.clamp(q1, q0)[0])
        p0, p1 = (arm.fk(q)[:3, 3] for q in (q0, q1))
        assert guard.workspace_violation(p0, p1) == (arm_policy.tool_violation(p1, p0) or "")
