"""The Arm on the simulated bus: accurate moves, limits on the wire, refusals before moving."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from armctl.errors import (
    ConfigError,
    JointLimitError,
    MotionRefusedError,
    SafetyError,
    UnreachableError,
)


def _home(arm, delta):
    """The home pose plus ``delta`` (rad)."""
    return np.asarray(arm.cfg.poses["home"], dtype=float) + np.asarray(delta, dtype=float)


def test_open_holds_where_it_is_and_reports_simulated(open_sim):
    arm, tap = open_sim("so101")
    assert arm.simulated and arm.torque_enabled
    np.testing.assert_allclose(arm.joints(), arm.cfg.poses["home"], atol=2e-3)
    # Torque came on after goal = present, so the first goals equal the start pose.
    first = tap.goal_joints(arm)[0]
    np.testing.assert_allclose(first, arm.cfg.poses["home"], atol=2e-3)


def test_move_joints_arrives_and_respects_velocity(open_sim):
    arm, tap = open_sim("so101")
    q = _home(arm, [0.6, 0.3, -0.4, 0.2, 1.0])
    stats = arm.move_joints(q, speed=1.0)
    assert stats.settled
    np.testing.assert_allclose(arm.joints(), q, atol=3e-3)
    # Goal velocity on the wire never exceeds any joint's max velocity.
    goals = tap.goal_joints(arm)
    dt = 1.0 / arm.cfg.safety.control_rate_hz
    v = np.abs(np.diff(goals, axis=0)) / dt
    tick = 2 * math.pi / 4096
    assert np.all(v <= arm.v_max + 1.01 * tick / dt)
    # And it is not lazy: the slowest joint reaches at least 60 % of its limit.
    assert np.max(v / arm.v_max) > 0.6


def test_speed_fraction_scales_the_move(open_sim):
    arm, _ = open_sim("so101")
    q = _home(arm, [0.8, 0, 0, 0, 0])
    fast = arm.move_joints(q, speed=1.0).duration
    slow = arm.move_joints(arm.cfg.poses["home"], speed=0.25).duration
    assert slow > 2.5 * fast


def test_duration_is_honoured_when_safe(open_sim):
    arm, _ = open_sim("so101")
    q = _home(arm, [0.3, 0, 0, 0, 0])
    stats = arm.move_joints(q, duration=2.0)
    assert 2.0 <= stats.duration <= 2.3


def test_target_outside_soft_limits_is_refused_with_no_motion(open_sim):
    arm, tap = open_sim("so101")
    n = len(tap.goal_joints(arm))
    q = np.array(arm.cfg.poses["home"])
    q[1] = arm.cfg.joints[1].limits[1]  # on the hard limit, outside the soft one
    with pytest.raises(JointLimitError, match="shoulder_lift"):
        arm.move_joints(q)
    assert len(tap.goal_joints(arm)) == n


def test_implausible_tool_speed_is_flagged(open_sim):
    import dataclasses

    from armctl.config import load_config

    cfg = load_config("so101")
    cfg = dataclasses.replace(cfg, safety=dataclasses.replace(cfg.safety, max_tool_speed=0.0005))
    arm, _ = open_sim(cfg)
    assert any("0.50 mm/s" in w and "unit" in w for w in arm.warnings)


def test_bad_input_is_a_clear_error(open_sim):
    arm, _ = open_sim("so101")
    with pytest.raises(ConfigError, match="expected 5 joint values"):
        arm.move_joints([0, 0, 0])
    with pytest.raises(ConfigError, match="speed"):
        arm.move_joints(arm.cfg.poses["home"], speed=2.0)
    with pytest.raises(ConfigError, match="no pose named 'dance'"):
        arm.go("dance")


@pytest.mark.parametrize("xyz, pitch", [((0.20, 0.05, 0.10), None), ((0.22, -0.08, 0.06), 1.2),
                                        ((0.15, 0.10, 0.15), None)])
def test_move_to_ends_within_1mm(open_sim, xyz, pitch):
    arm, _ = open_sim("so101")
    arm.move_to(xyz, pitch=pitch, speed=1.0)
    p = arm.pose()[:3, 3]
    assert np.linalg.norm(p - np.array(xyz)) < 1e-3


def test_move_to_line_stays_on_the_line_and_under_tool_speed(open_sim):
    arm, tap = open_sim("so101")
    arm.move_to((0.20, -0.05, 0.10), speed=1.0)
    start = arm.pose()[:3, 3]
    end = np.array([0.20, 0.08, 0.10])
    n0 = len(tap.goal_joints(arm))
    arm.move_to(end, path="line", speed=1.0)
    assert np.linalg.norm(arm.pose()[:3, 3] - end) < 1e-3
    goals = tap.goal_joints(arm)[n0:]
    pts = np.array([arm.fk(g)[:3, 3] for g in goals])
    d = end - start
    s = np.clip((pts - start) @ d / (d @ d), 0, 1)
    off_line = np.linalg.norm(pts - (start + np.outer(s, d)), axis=1)
    assert off_line.max() < 2e-3
    dt = 1.0 / arm.cfg.safety.control_rate_hz
    speed = np.linalg.norm(np.diff(pts, axis=0), axis=1) / dt
    assert speed.max() <= arm.cfg.safety.max_tool_speed * 1.1


def test_unreachable_line_fails_before_moving_and_says_where(open_sim):
    arm, tap = open_sim("so101")
    n = len(tap.goal_joints(arm))
    with pytest.raises(UnreachableError, match=r"point \d+ of \d+ at .* mm .*% along the line"):
        arm.move_to((0.6, 0.0, 0.1), path="line")
    assert len(tap.goal_joints(arm)) == n
    with pytest.raises(UnreachableError):
        arm.move_to((0.6, 0.0, 0.1))


def test_an_unreachable_target_says_how_close_once_in_the_units_it_has(open_sim):
    arm, _ = open_sim("so101")
    with pytest.raises(UnreachableError) as out:
        arm.move_to((0.5, 0.3, 0.05))
    msg = str(out.value)
    assert msg.count("closest") == 1 and "mm" in msg, msg
    assert "deg" not in msg  # a position target has no orientation to miss


@pytest.mark.parametrize("axis", [(0.0, 0.0, -1.0), (1.0, 0.0, -1.0)])
def test_move_to_with_an_axis_points_the_tool_z_that_way(open_sim, axis):
    arm, _ = open_sim("so101")
    arm.move_to((0.22, 0.0, 0.08), axis=axis)
    T = arm.pose()
    np.testing.assert_allclose(T[:3, 3], (0.22, 0.0, 0.08), atol=2e-3)
    want = np.asarray(axis) / np.linalg.norm(axis)
    assert float(T[:3, 2] @ want) > math.cos(math.radians(1.0))


def test_move_relative(open_sim):
    arm, _ = open_sim("so101")
    p0 = arm.pose()[:3, 3]
    arm.move_relative(dxyz=(0, 0, 0.03), speed=1.0)
    np.testing.assert_allclose(arm.pose()[:3, 3], p0 + np.array([0, 0, 0.03]), atol=1e-3)


def test_non_blocking_move_handle(open_sim):
    arm, _ = open_sim("so101")
    q = _home(arm, [0.5, 0, 0, 0, 0])
    refused = threading.Event()
    # The motion thread runs the stepped clock as fast as it can: it waits on its first tick
    # until the second move was tried, or the move could end before it.
    arm.executor.on_tick = lambda res: refused.wait(30)
    handle = arm.move_joints(q, wait=False)
    with pytest.raises(MotionRefusedError, match="still running"):
        arm.move_joints(arm.cfg.poses["home"])
    refused.set()
    stats = handle.wait(timeout=30)
    arm.executor.on_tick = None
    assert handle.done and stats.settled
    np.testing.assert_allclose(arm.joints(), q, atol=3e-3)


def test_cancel_holds_mid_way(open_sim):
    arm, _ = open_sim("so101")
    home = np.array(arm.cfg.poses["home"])
    hit = {}
    box: dict = {}
    returned = threading.Event()

    def watch(res):
        if abs(res.goal[0] - home[0]) > 0.3 and "q" not in hit:
            hit["q"] = res.goal.copy()
            # The motion thread may get here before move_joints has returned the handle.
            assert returned.wait(30), "move_joints never returned"
            box["h"].cancel()

    arm.executor.on_tick = watch
    box["h"] = handle = arm.move_joints(_home(arm, [1.2, 0, 0, 0, 0]), wait=False)
    returned.set()
    stats = handle.wait(timeout=30)
    arm.executor.on_tick = None
    assert stats.cancelled and handle.cancelled
    q = arm.joints()
    assert 0.3 < q[0] - home[0] < 0.8  # stopped near where it was cancelled, not at the end


def test_stop_holds(open_sim):
    arm, tap = open_sim("so101")
    handle = arm.move_joints(_home(arm, [1.0, 0, 0, 0, 0]), wait=False)
    arm.stop()
    assert handle.done
    q = arm.joints()
    last_goal = tap.goal_joints(arm)[-1]
    np.testing.assert_allclose(last_goal, q, atol=2e-3)  # the final packet: goal = present


def _with_table(text: str, z: str) -> str:
    """A config's text with its table plane at ``z`` (file units)."""
    import re

    out, n = re.subn(r"(?m)^table_z = \S+", f"table_z = {z}", text)
    assert n == 1
    return out


def test_workspace_refuses_before_moving(open_sim, tmp_path):
    from armctl.config import load_config

    text = _with_table(load_config("so101").path.read_text(), "0.05")
    cfg_path = tmp_path / "so101_table.toml"
    cfg_path.write_text(text)
    arm, tap = open_sim(str(cfg_path))
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError, match="below the table plane"):
        arm.move_to((0.22, 0.0, 0.02))
    assert len(tap.goal_joints(arm)) == n


@pytest.mark.parametrize("name", ["panda", "wx250s"])
def test_joint_moves_respect_the_tool_speed_limit_too(open_sim, name):
    arm, tap = open_sim(name)
    n0 = len(tap.goal_joints(arm))
    delta = np.full(arm.dof, 0.8)
    delta[2] = -0.8  # elbow the other way: all +0.8 takes the wx250s tool below its table
    q = np.clip(arm.joints() + delta, arm.soft_lower, arm.soft_upper)
    arm.move_joints(q, speed=1.0)
    goals = tap.goal_joints(arm)[n0:]
    pts = np.array([arm.fk(g)[:3, 3] for g in goals])
    dt = 1.0 / arm.cfg.safety.control_rate_hz
    k = 5  # over 5 ticks: goals are whole ticks, a 1-tick difference is quantisation noise
    v = np.linalg.norm(pts[k:] - pts[:-k], axis=1) / (k * dt)
    cap = arm.cfg.safety.max_tool_speed
    assert v.max() <= cap * 1.1
    assert v.max() > cap * 0.6  # the cap, not something slower, set the pace


def test_line_through_an_unreachable_middle_is_refused_saying_where(open_sim):
    arm, tap = open_sim("so101")
    arm.move_to((0.15, -0.15, 0.10), speed=1.0)
    n = len(tap.goal_joints(arm))
    arm.solve(np.array([0.0, 0.0, 0.35]))  # the end itself is reachable (straight up)...
    with pytest.raises(UnreachableError, match=r"point (\d+) of (\d+) at .* mm \((\d+)% along"):
        arm.move_to((0.0, 0.0, 0.35), path="line")  # ...but not the line to it
    assert len(tap.goal_joints(arm)) == n  # nothing moved
    arm.move_to((0.0, 0.0, 0.35))  # a joint move gets there


@pytest.mark.parametrize("mode", ["secondary-id", "mirrored"])
def test_shadow_servos_turn_with_their_joint(open_sim, tmp_path, mode):
    from armctl.config import load_config

    text = load_config("wx250s").path.read_text()
    path = tmp_path / f"wx250s_{mode}.toml"
    path.write_text(text.replace('mode = "secondary-id"', f'mode = "{mode}"'))
    arm, _ = open_sim(str(path))
    shoulder = arm.names.index("shoulder")
    q = arm.joints()
    q[shoulder] += 0.4
    arm.move_joints(q, speed=1.0)
    primary, shadow = arm.sim.bus.servo(2), arm.sim.bus.servo(3)
    p, sh = primary.get("present_position"), shadow.get("present_position")
    if mode == "mirrored":
        # The host writes the shadow itself: reversed, so mirrored about the centre tick.
        assert p - 2048 == pytest.approx(2048 - sh, abs=2)
    else:
        # Secondary ID: the shadow obeys the primary's packets in its reversed Drive Mode,
        # so it reports the same ticks while really turning the other way.
        assert p == pytest.approx(sh, abs=2)
    assert abs(p - 2048) > 200  # it really moved
    assert shadow.torque and abs(arm.joints()[shoulder] - q[shoulder]) < 3e-3
