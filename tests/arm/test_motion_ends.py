"""Every motion ends (issue 27): a goal held short of its end never loops forever.

One test per way a goal can be held short - a blocked joint, a soft limit, the table, the
keep-out in its "may only move away" mode, the step limiter, the gripper on an object -
each on the stepped clock, each ending within its bound (``duration + settle_timeout``)
and saying which rule held which joint.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from armctl.config import load_config
from armctl.errors import HeldShortError


def _config(tmp_path: Path, name: str, safety: str) -> str:
    """A bundled config with extra ``[safety]`` lines."""
    text = load_config(name).path.read_text().replace("[safety]\n", f"[safety]\n{safety}\n")
    path = tmp_path / f"{name}_custom.toml"
    path.write_text(text)
    return str(path)


@pytest.fixture
def open_sim(open_sim):
    """The arm fixture with a hang guard: a motion still running after 30 s of simulated
    time fails the test instead of looping on."""

    def _open(*args, **kw):
        arm, tap = open_sim(*args, **kw)
        t0 = arm.clock.now()

        def guard(_res) -> None:
            if arm.clock.now() - t0 > 30.0:
                raise AssertionError("a motion still running after 30 s (simulated)")

        arm.executor.on_tick = guard
        return arm, tap

    return _open


def _ticks_of(arm, joint: str, q: float) -> float:
    return float(arm.driver.cal[joint].calibration.ticks_unclamped(q))


def _block_at(arm, joint: str, q_block: float, q_from: float) -> None:
    """Something in the way of ``joint`` at ``q_block`` (rad), coming from ``q_from``."""
    servo = arm.sim.bus.servo(arm.driver.cal[joint].servo_id)
    at, start = _ticks_of(arm, joint, q_block), _ticks_of(arm, joint, q_from)
    if at > start:
        servo.block(hi=at)
    else:
        servo.block(lo=at)


def _raises_held(arm, run) -> tuple[HeldShortError, float]:
    t0 = arm.clock.now()
    with pytest.raises(HeldShortError) as e:
        run()
    return e.value, arm.clock.now() - t0


def _holds_where_it_is(arm) -> None:
    np.testing.assert_allclose(arm.motion.goal(), arm.joints(), atol=2e-3)


def test_a_blocked_joint_ends_at_the_bound_unsettled_and_named(open_sim, tmp_path):
    # settle_timeout 0.5 s: the bound comes before the servo's 1 s overload latch
    arm, _ = open_sim(_config(tmp_path, "koch", "settle_timeout = 0.5"))
    i = arm.names.index("wrist_flex")
    start = arm.joints()
    q = start.copy()
    q[i] += 0.4
    _block_at(arm, "wrist_flex", q[i] - 0.06, start[i])  # 3.4 deg short: no following error
    plan = arm.plan_move_joints(q, speed=1.0)
    t0 = arm.clock.now()
    stats = arm.execute(plan)
    took = arm.clock.now() - t0
    assert stats.bound == pytest.approx(plan.duration + 0.5)
    assert took <= stats.bound + 2 * arm.motion.dt
    assert not stats.settled and stats.held == {"wrist_flex": "blocked"}
    assert stats.final_errors["wrist_flex"] == pytest.approx(0.06, abs=0.01)
    assert max(v for k, v in stats.final_errors.items() if k != "wrist_flex") < 0.004
    assert any("wrist_flex" in w and "blocked" in w for w in stats.warnings)
    # the goal stays where the plan ended it (goal = present would lower a sagging arm by
    # its sag at every move); once the obstacle is gone the joint arrives
    assert arm.motion.goal() == pytest.approx(q, abs=1e-6)
    arm.sim.bus.servo(arm.driver.cal["wrist_flex"].servo_id).unblock()
    arm.clock.advance(0.3)
    assert arm.joints() == pytest.approx(q, abs=0.004)


def _near_the_pan_limit(open_sim):
    cfg = load_config("so101")
    start = np.asarray(cfg.poses["home"], dtype=float).copy()
    start[0] = cfg.joints[0].soft_limits[1] - 0.1
    return open_sim("so101", sim_start=start)


def test_a_soft_limit_holding_the_goal_is_a_stop_naming_joint_and_rule(open_sim):
    arm, _ = _near_the_pan_limit(open_sim)
    q = arm.joints()
    q[0] = arm.soft_upper[0] + 0.3  # an unchecked trajectory past the soft limit
    traj = arm.motion.plan_joints(q, speed=1.0)
    err, took = _raises_held(arm, lambda: arm.motion.run(traj))
    assert (err.joint, err.rule) == ("shoulder_pan", "soft_limit")
    assert "shoulder_pan" in str(err) and "soft limit" in str(err)
    assert "settle_timeout" in str(err)
    assert took <= err.stats.bound + 2 * arm.motion.dt
    assert err.stats.held["shoulder_pan"] == "soft_limit" and not err.stats.settled
    assert arm.joints()[0] <= arm.soft_upper[0] + 1e-3
    _holds_where_it_is(arm)


def test_an_end_a_hair_past_the_soft_limit_ends_at_the_bound_naming_it(open_sim):
    arm, _ = _near_the_pan_limit(open_sim)
    q = arm.joints()
    q[0] = arm.soft_upper[0] + 0.01  # less than a control step: never "held" mid-move
    traj = arm.motion.plan_joints(q, speed=1.0)
    err, took = _raises_held(arm, lambda: arm.motion.run(traj))
    assert err.rule == "soft_limit" and err.joint == "shoulder_pan"
    assert traj.duration + 1.0 - 0.05 <= took <= err.stats.bound + 2 * arm.motion.dt
    assert err.stats.final_errors["shoulder_pan"] == pytest.approx(0.01, abs=0.004)


def test_the_table_holding_the_goal_is_a_stop_naming_it(open_sim):
    arm, _ = open_sim("koch")  # table_z = 0
    q = np.asarray(arm.cfg.poses["home"], dtype=float).copy()
    q[1] += 1.0  # the tool 3 cm under the table: planned here without the workspace check
    assert arm.motion.base_pose_of(q)[2, 3] < -0.02
    traj = arm.motion.plan_joints(q, speed=1.0)
    err, took = _raises_held(arm, lambda: arm.motion.run(traj))
    # the gripper's shapes meet the table before its TCP does: the same rule, named the same
    assert err.rule == "table" and "table plane" in str(err)
    assert took <= err.stats.bound + 2 * arm.motion.dt
    assert arm.motion.base_pose_of(arm.joints())[2, 3] > -1e-3  # stopped on the table
    assert arm.scene.guard.table_distance(arm.joints())[0] > -1e-3  # with no shape of the arm in it
    _holds_where_it_is(arm)


def test_the_keepout_may_only_be_left_a_path_deeper_in_is_a_stop(open_sim):
    inside = [0.0, 0.0, -1.0, 0.0, 0.0]  # switched on with the tool in the base keep-out
    arm, _ = open_sim("koch", sim_start=inside)
    deeper = np.array([0.0, 0.5, -0.6, 0.0, 0.0])
    ws = arm.executor.workspace
    assert ws.excess(arm.motion.base_pose_of(deeper)[:3, 3])[7] > \
        ws.excess(arm.motion.base_pose_of(np.array(inside))[:3, 3])[7]
    traj = arm.motion.plan_joints(deeper, speed=1.0)
    err, took = _raises_held(arm, lambda: arm.motion.run(traj))
    assert err.rule == "base_keepout" and "keep-out" in str(err)
    assert took <= err.stats.bound + 2 * arm.motion.dt
    _holds_where_it_is(arm)


def test_a_step_limiter_slower_than_the_plan_is_a_stop_naming_it(open_sim, tmp_path):
    # 0.0035 rad (0.2 deg) a tick at 50 Hz is 10 deg/s: far slower than max_velocity
    arm, _ = open_sim(_config(tmp_path, "so101", "max_step_per_tick = 0.0035"))
    q = arm.joints()
    q[0] += 0.8
    plan = arm.plan_move_joints(q, speed=1.0)
    err, took = _raises_held(arm, lambda: arm.execute(plan))
    assert (err.joint, err.rule) == ("shoulder_pan", "step_limit")
    assert "max_step_per_tick" in str(err)
    assert took <= err.stats.bound + 2 * arm.motion.dt


def test_the_gripper_on_an_object_ends_with_its_plan_and_says_so(open_sim):
    arm, _ = open_sim("so101")
    g = arm.cfg.gripper
    arm.gripper(1.0)
    here = arm.driver.read_gripper()
    name = arm.driver.gripper_entry.name if hasattr(arm.driver.gripper_entry, "name") else g.name
    sid = arm.driver.gripper_entry.servo_id
    cal = arm.driver.gripper_entry.calibration
    obj = here + 0.4 * (g.closed - here)  # an object 40 % of the way closed
    at, start = cal.ticks_unclamped(obj), cal.ticks_unclamped(here)
    servo = arm.sim.bus.servo(sid)
    servo.block(hi=at) if at > start else servo.block(lo=at)
    traj = arm.motion.gripper.traj(arm.motion.gripper.step(0.0))
    t0 = arm.clock.now()
    result = arm.gripper(0.0)
    took = arm.clock.now() - t0
    servo.unblock()
    assert took <= traj.duration + arm.executor.settle_timeout + 2 * arm.motion.dt
    assert isinstance(result, float) and result.held == "object" and not result.settled
    assert result.final_error == pytest.approx(abs(g.closed - obj), abs=0.02)
    # the goal squeezes no more than following_error past the fingers
    assert abs(float(result) - obj) <= arm.cfg.safety.following_error + 0.02
    assert name


def test_a_free_gripper_reaches_its_target_and_says_settled(open_sim):
    arm, _ = open_sim("so101")
    result = arm.gripper(0.5)
    assert result.settled and result.held == "" and result.final_error < math.radians(3)


def test_a_follower_held_at_the_table_names_the_rule(open_sim):
    from armctl.clock import SimClock

    clock = SimClock()
    follower, _ = open_sim("koch", clock=clock)
    leader, _ = open_sim("koch", clock=clock, torque=False)
    e = leader.driver.cal["shoulder_lift"]
    home = float(leader.cfg.poses["home"][1])
    ticks = {"n": 0}

    def hand(_res):  # the leader's hand pushes it under the table plane
        ticks["n"] += 1
        q = home + min(1.0, ticks["n"] / 50.0)
        leader.sim.bus.move_by_hand(e.servo_id, e.calibration.ticks_unclamped(q))

    follower.executor.on_tick = hand
    status = follower.follow(leader, duration=2.0)
    follower.executor.on_tick = None
    assert status.held == {"shoulder_lift": "table"}
    assert follower.motion.base_pose_of(follower.joints())[2, 3] > -1e-3
    assert follower.scene.guard.table_distance(follower.joints())[0] > -1e-3



@pytest.mark.parametrize("busy_periods", [0, 3, 8])
def test_a_busy_host_slows_a_move_down_and_never_cuts_it_short(open_sim, busy_periods):
    # Each control cycle costs the host ``busy_periods`` periods (load, a slow bus): the
    # servos move on in that time (the stepped clock advances in the cycle), fewer cycles
    # come a second. The move still settles where asked, each goal on its planned path.
    arm, _ = open_sim("so101")
    guard = arm.executor.on_tick
    goals: list[np.ndarray] = []

    def busy(res) -> None:
        guard(res)
        goals.append(res.goal)
        arm.clock.advance(busy_periods * arm.motion.dt)

    arm.executor.on_tick = busy
    q = arm.joints() + np.array([1.2, 0.3, -0.3, 0.2, 0.0])
    plan = arm.plan_move_joints(q, speed=1.0)
    traj = plan.steps[0].traj
    stats = arm.execute(plan)
    assert stats.settled and not stats.held and stats.reason == "", stats.reason
    np.testing.assert_allclose(arm.joints(), q, atol=0.004)
    # cycle k commanded the plan at k periods: a late cycle skips no stretch of it
    on_plan = [traj.sample(min(k * arm.motion.dt, traj.duration)) for k in range(len(goals))]
    np.testing.assert_allclose(np.array(goals), np.array(on_plan), atol=1e-6)
    assert stats.bound == pytest.approx(traj.duration + arm.executor.settle_timeout)
