"""The jog controller as pure logic: deterministic time, an ideal in-memory target, real IK."""

from __future__ import annotations

import math

import numpy as np
import pytest
from jog_helpers import RecordingTarget, params_for, six_dof_chain

from armctl.clock import SimClock
from armctl.config_types import SafetyConfig
from armctl.errors import CommError
from armctl.jog.controller import JogController
from armctl.jog.keymap import KeyAction, action_for
from armctl.kinematics.chain import Chain
from armctl.kinematics.spatial import matrix_to_axis_angle

DT = 0.02  # 50 Hz
Q0 = np.array([0.0, 0.5, 0.3, 0.0, 0.6, 0.0])


def make(chain: Chain | None = None, q0=Q0, **kw) -> tuple[JogController, RecordingTarget]:
    chain = chain or six_dof_chain()
    target = RecordingTarget(q0)
    clock = _Clock()
    c = JogController(chain, target, params_for(chain, **kw), clock=clock)
    c._test_clock = clock  # type: ignore[attr-defined]
    return c, target


class _Clock(SimClock):
    """A stepped clock starting at 100 s, read and moved as ``t``."""

    def __init__(self) -> None:
        super().__init__(100.0)

    @property
    def t(self) -> float:
        return self.now()

    @t.setter
    def t(self, value: float) -> None:
        self.advance_to(value)


def run(c: JogController, seconds: float, keys: dict[int, str] | None = None) -> None:
    """Tick for ``seconds``; ``keys`` maps tick index → key name pressed just before that tick."""
    clock = c._test_clock  # type: ignore[attr-defined]
    for i in range(round(seconds / DT)):
        clock.t += DT
        if keys and i in keys:
            c.press(action_for(keys[i]), clock.t - 1e-4)
        c.tick(clock.t)


def hold(key: str, seconds: float, every: int = 2) -> dict[int, str]:
    """Autorepeat: the key every ``every`` ticks (40 ms at 50 Hz) for ``seconds``."""
    return {i: key for i in range(0, round(seconds / DT), every)}


def tcp(c: JogController, q=None) -> np.ndarray:
    return c._fk_base(c.q_goal if q is None else q)


def assert_rate_limited(c: JogController, target: RecordingTarget, q0) -> None:
    prev = np.asarray(q0, dtype=float)
    lim = np.minimum(c.p.max_velocity * c.p.period, c.p.safety.max_step_per_tick) + 1e-9
    for g in target.goals:
        assert np.all(np.abs(g - prev) <= lim), (g - prev, lim)
        prev = g


def test_hold_q_moves_along_plus_x_only_in_base_frame():
    c, target = make()
    T0 = tcp(c)
    run(c, 1.0, hold("q", 0.6))
    T1 = tcp(c)
    d = T1[:3, 3] - T0[:3, 3]
    # glide at 25 % of 80 mm/s for ~0.6 s (ramp in, 150 ms deadman out): 10..16 mm along +X
    assert 0.010 < d[0] < 0.016
    assert abs(d[1]) < 1e-4 and abs(d[2]) < 1e-4
    assert np.linalg.norm(matrix_to_axis_angle(T1[:3, :3] @ T0[:3, :3].T)) < 1e-3
    assert_rate_limited(c, target, Q0)


def test_deadman_stops_within_the_command_timeout():
    c, target = make()
    run(c, 0.6, hold("q", 0.4))  # last key at tick 18 (0.36 s)
    n = len(target.goals)
    last_key_t = 100.0 + 19 * DT
    # goals were sent while gliding; none later than command_timeout + one tick after the last key
    assert n > 10
    assert c._motion is None
    before = len(target.goals)
    run(c, 0.5)
    assert len(target.goals) == before
    assert c.clock.now() - last_key_t > c.p.safety.command_timeout


def test_tap_is_exactly_one_step():
    c, _target = make()
    T0 = tcp(c)
    run(c, 0.6, {0: "q"})
    d = tcp(c)[:3, 3] - T0[:3, 3]
    assert d[0] == pytest.approx(c.p.jog.linear_steps[c.step_index], abs=2e-5)
    assert abs(d[1]) < 1e-5 and abs(d[2]) < 1e-5


def test_step_mode_holding_gives_whole_steps_only():
    c, _target = make()
    c.press(action_for("c"))
    T0 = tcp(c)
    run(c, 1.0, hold("q", 0.5, every=1))
    dx = tcp(c)[0, 3] - T0[0, 3]
    step = c.p.jog.linear_steps[c.step_index]
    assert dx >= step - 1e-5
    assert dx / step == pytest.approx(round(dx / step), abs=0.02)


def test_tool_frame_moves_along_the_tool_x_axis():
    c, _ = make()
    c.press(action_for("t"))
    c.press(action_for("t"))  # base -> arm -> tool
    T0 = tcp(c)
    run(c, 0.6, hold("q", 0.3))
    d = tcp(c)[:3, 3] - T0[:3, 3]
    along = T0[:3, 0] @ d
    assert c.frame == "tool"
    assert along > 0.004
    assert np.linalg.norm(d - along * T0[:3, 0]) < 1e-4


def test_space_stops_within_one_tick_and_latches_until_r():
    c, target = make()
    run(c, 0.3, hold("q", 0.3))
    n = len(target.goals)
    assert n > 0
    c.press(action_for("space"))
    run(c, 0.3, hold("q", 0.3))  # keys keep coming: refused
    assert len(target.goals) == n  # not one goal after the stop tick
    assert "stop" in target.calls
    assert c.stopped and c.status == "STOPPED"
    c.press(action_for("r"))
    run(c, 0.3, hold("q", 0.3))
    assert len(target.goals) > n


def test_joint_limit_refused_with_status_and_no_goal_crosses_it():
    # base yaw soft limit at +0.1 rad; +Y in the base frame swings the base joint into it
    chain = six_dof_chain()
    lim = np.array(chain.limits) * 0.95
    lim[0] = (-0.1, 0.1)
    c, target = make(chain, soft_limits=lim)
    run(c, 3.0, hold("w", 3.0))
    assert c.last_refusal is not None and c.last_refusal.code == "JOINT_BOUND"
    assert "joint1" in c.last_refusal.message
    assert max(g[0] for g in target.goals) <= 0.1 + 1e-12
    assert c.q_goal[0] > 0.09  # it did get close
    # motion away from the limit is still allowed
    n = len(target.goals)
    run(c, 0.4, hold("s", 0.3))
    assert len(target.goals) > n and c.q_goal[0] < 0.09


def test_joint_mode_stops_exactly_at_the_soft_limit():
    c, target = make()
    c.press(action_for("tab"))
    c.press(action_for("1"))
    c.press(action_for("shift+right"))
    run(c, 0.1)
    hi = c.p.soft_limits[0, 1]
    run(c, 8.0, hold("shift+right", 8.0))
    assert c.q_goal[0] == pytest.approx(hi)
    assert all(g[0] <= hi + 1e-12 for g in target.goals)
    assert c.status == "JOINT_BOUND" or c.last_refusal.code == "JOINT_BOUND"
    assert_rate_limited(c, target, Q0)


def test_table_plane_refuses_going_down_but_allows_up():
    c, _target = make()
    z0 = tcp(c)[2, 3]
    c2, target2 = make(safety=SafetyConfig(table_z=z0 - 0.002))
    run(c2, 1.0, hold("d", 1.0))
    assert c2.last_refusal.code == "WORKSPACE_CLAMP"
    assert tcp(c2)[2, 3] >= z0 - 0.002 - 1e-4  # within the IK position tolerance
    n = len(target2.goals)
    run(c2, 0.3, hold("e", 0.3))
    assert len(target2.goals) > n


def test_speed_starts_at_initial_and_is_capped():
    c, _ = make()
    assert c.speed == pytest.approx(0.25)
    for _ in range(10):
        c.press(action_for("plus"))
    run(c, 0.05)
    assert c.speed == pytest.approx(c.p.jog.speed_cap)
    assert "cap" in c.status_message


def test_home_needs_confirmation_and_arrives():
    c, target = make()
    c.press(action_for("h"))
    c.press(action_for("a"))  # not y: cancelled, and the a key does nothing else
    run(c, 0.2)
    assert not target.goals and "cancelled" in c.status_message
    c.press(action_for("h"))
    c.press(action_for("y"))
    run(c, 5.0)
    assert np.allclose(c.q_goal, 0.0)
    assert_rate_limited(c, target, Q0)


def test_torque_off_needs_confirmation_then_blocks_motion():
    c, target = make()
    c.press(action_for("exclamation_mark"))
    c.press(action_for("y"))
    run(c, 0.3, hold("q", 0.3))
    assert "torque False" in target.calls and not target.goals
    assert c.last_refusal.code == "TORQUE_OFF"
    c.press(action_for("exclamation_mark"))  # back on: no confirmation needed
    run(c, 0.3, hold("q", 0.3))
    assert "torque True" in target.calls and target.goals


def test_exit_runs_the_policy_once():
    c, target = make()
    run(c, 0.1, hold("q", 0.1))
    c.request_exit()
    run(c, 0.1)
    assert c.finished and target.exit_policy_runs == 1


def five_dof_chain() -> Chain:
    """A yaw-plus-planar 5-DOF desktop arm (SO-101-like proportions)."""
    rows = [(0.0, math.pi / 2, 0.1, 0.0), (0.12, 0.0, 0.0, math.pi / 2), (0.13, 0.0, 0.0, 0.0),
            (0.0, math.pi / 2, 0.0, math.pi / 2), (0.0, 0.0, 0.1, 0.0)]
    return Chain.from_dh(rows, "dh-standard", limits=[(-2.0, 2.0)] * 5, name="five")


def test_five_dof_yaw_key_is_disabled_with_a_hint():
    chain = five_dof_chain()
    c, target = make(chain, q0=np.array([0.0, -0.3, 0.6, 0.3, 0.0]))
    run(c, 0.3, hold("o", 0.3))
    assert not target.goals
    assert c.last_refusal.code == "DISABLED" and "yaw" in c.last_refusal.message
    assert c.snapshot.served == (True, True, True, True, True, False)


def test_a_bus_fault_latches_a_stop_that_r_clears():
    c, target = make()

    def broken(q):
        raise CommError("no status packet from servo 3", servo_id=3)

    good = target.send_goal
    target.send_goal = broken
    run(c, 0.2, hold("q", 0.2))
    assert c.stopped and c.status == "COMM_FAULT" and "servo 3" in c.status_message
    target.send_goal = good
    run(c, 0.2, hold("q", 0.2))
    assert not target.goals  # still latched
    c.press(action_for("r"))
    run(c, 0.3, hold("q", 0.3))
    assert target.goals and not c.stopped


def test_gripper_keys_step_the_opening_within_0_and_1():
    c, target = make(has_gripper=True)
    run(c, 0.3, {i: "z" for i in range(12)})
    assert target.gripper == pytest.approx(0.0)
    run(c, 0.1, {0: "X"})
    assert target.gripper == pytest.approx(0.25)


def so101() -> tuple[JogController, RecordingTarget]:
    from armctl.config import load_config
    from armctl.jog.params import JogParams

    cfg = load_config("so101")
    target = RecordingTarget(np.array([0.2, -0.5, 0.6, 0.6, 0.1]))
    clock = _Clock()
    c = JogController(cfg.chain, target, JogParams.from_config(cfg), clock=clock)
    c._test_clock = clock  # type: ignore[attr-defined]
    return c, target


def test_so101_reach_edge_stops_with_a_reason_and_allows_moving_back():
    c, target = so101()
    for _ in range(3):
        c.press(action_for("plus"))  # faster, to reach the edge sooner
    run(c, 12.0, hold("Q", 12.0))  # coarse +X: reach out until the arm cannot
    assert c.last_refusal is not None
    assert c.last_refusal.code in ("UNREACHABLE", "HALT_SINGULARITY", "JOINT_BOUND")
    assert "+X" in c.last_refusal.message
    lo, hi = c.p.soft_limits[:, 0], c.p.soft_limits[:, 1]
    assert all(np.all(g >= lo - 1e-9) and np.all(g <= hi + 1e-9) for g in target.goals)
    x_edge = tcp(c)[0, 3]
    n = len(target.goals)
    run(c, 0.5, hold("a", 0.4))  # back in: allowed
    assert len(target.goals) > n and tcp(c)[0, 3] < x_edge - 0.002


def test_so101_arm_frame_swing_keeps_radius_height_and_pitch():
    c, _ = so101()
    c.press(action_for("t"))  # base -> arm
    T0 = tcp(c)
    pitch0 = c.solver.pitch_of(T0)
    run(c, 0.8, hold("w", 0.5))
    T1 = tcp(c)
    r0, r1 = np.hypot(*T0[:2, 3]), np.hypot(*T1[:2, 3])
    assert c.frame == "arm"
    assert math.atan2(T1[1, 3], T1[0, 3]) > math.atan2(T0[1, 3], T0[0, 3]) + 0.01  # swung left
    assert abs(r1 - r0) < 2e-4 and abs(T1[2, 3] - T0[2, 3]) < 2e-4
    assert abs(c.solver.pitch_of(T1) - pitch0) < 2e-3


def test_so101_pitch_and_roll_keys_move_only_the_approach_pitch_and_the_wrist_roll():
    c, _ = so101()
    T0 = tcp(c)
    pitch0, roll0 = c.solver.pitch_of(T0), c.q_goal[4]
    run(c, 0.4, {0: "i"})  # one tap: +1° approach pitch
    T1 = tcp(c)
    assert c.solver.pitch_of(T1) - pitch0 == pytest.approx(math.radians(1.0), abs=2e-3)
    assert np.linalg.norm(T1[:3, 3] - T0[:3, 3]) < 2e-4
    run(c, 0.4, {0: "u"})  # one tap: +1° wrist roll
    assert c.q_goal[4] - roll0 == pytest.approx(math.radians(1.0), abs=1e-6)
    assert np.linalg.norm(tcp(c)[:3, 3] - T0[:3, 3]) < 2e-4


def test_wx250s_translates_from_home_although_its_wrist_is_straight():
    # at home the WidowX wrist is straight (forearm roll and wrist rotate aligned): the full
    # Jacobian is singular, but translations with the orientation held need no wrist speed
    from armctl.config import load_config
    from armctl.jog.params import JogParams

    cfg = load_config("wx250s")
    target = RecordingTarget(np.asarray(cfg.poses["home"], dtype=float))
    clock = _Clock()
    c = JogController(cfg.chain, target, JogParams.from_config(cfg), clock=clock)
    c._test_clock = clock  # type: ignore[attr-defined]
    assert c.guard.singular(c.q_goal)[0] > 1e3
    # -X and -Z are free; +Y needs the waist, which the straight wrist can only undo slowly
    for key, at_least in (("a", 0.003), ("d", 0.003), ("w", 0.001)):
        T0 = tcp(c)
        n = len(target.goals)
        run(c, 0.5, hold(key, 0.3))
        assert len(target.goals) > n, (key, c.last_refusal)
        moved = np.linalg.norm(tcp(c)[:3, 3] - T0[:3, 3])
        assert moved > at_least, key
        assert np.linalg.norm(matrix_to_axis_angle(tcp(c)[:3, :3] @ T0[:3, :3].T)) < 1e-3


@pytest.mark.parametrize("name", ["so101", "koch", "omx", "px100", "wx250s", "puma560", "ur5",
                                  "panda"])
def test_every_bundled_arm_jogs_z_up_and_back_inside_its_limits(name):
    from armctl.config import load_config
    from armctl.jog.params import JogParams

    cfg = load_config(name)
    # halfway between home and park: a generic pose (some homes are singular, e.g. UR5 upright)
    poses = {k: np.asarray(v, dtype=float) for k, v in cfg.poses.items()}
    q0 = (poses["home"] + poses["park"]) / 2 if {"home", "park"} <= set(poses) else \
        poses.get("home", cfg.chain.mid())
    target = RecordingTarget(q0)
    clock = _Clock()
    c = JogController(cfg.chain, target, JogParams.from_config(cfg), clock=clock)
    c._test_clock = clock  # type: ignore[attr-defined]
    moved = {}
    for key in ("d", "e"):  # -Z then +Z, in the base frame
        z0 = tcp(c)[2, 3]
        run(c, 0.5, hold(key, 0.3))
        moved[key] = tcp(c)[2, 3] - z0
    assert moved["d"] < -0.001 and moved["e"] > 0.001, (c.last_refusal, moved)
    lo, hi = c.p.soft_limits[:, 0], c.p.soft_limits[:, 1]
    assert all(np.all(g >= lo - 1e-9) and np.all(g <= hi + 1e-9) for g in target.goals)
    assert_rate_limited(c, target, q0)


class _CountingTarget(RecordingTarget):
    def __init__(self, q0) -> None:
        super().__init__(q0)
        self.reads = 0

    def read_joints(self) -> np.ndarray:
        self.reads += 1
        return super().read_joints()


@pytest.mark.parametrize(("read_hz", "moving", "per_s"),
                         [(25.0, False, 25), (25.0, True, 25), (50.0, True, 50), (50.0, False, 25)])
def test_present_reads_keep_their_rate_through_tick_jitter(read_hz, moving, per_s):
    # 25 Hz on a 50 Hz loop is every 2nd tick, even when a tick comes a little early (reading
    # one period after the last read made it every 2nd or 3rd tick: ~20 Hz); a faster rate
    # (a panel's) holds while the arm moves, the screen's rate while it stands still
    chain = six_dof_chain()
    target = _CountingTarget(Q0)
    clock = _Clock()
    c = JogController(chain, target, params_for(chain), clock=clock)
    c.state_read_hz = read_hz
    aim = tcp(c).copy()
    rng = np.random.default_rng(3)
    t0 = clock.t
    for i in range(1, 101):
        if i == 51:
            target.reads = 0
        t = t0 + i * DT + float(rng.uniform(-0.2, 0.2)) * DT
        if moving:  # a dragged handle, held a little above the tool
            aim[2, 3] += 1e-4
            c.press(KeyAction("aim", value=tuple(aim.ravel())), t - 1e-4)
        c.tick(t)
    assert (c._motion is not None) == moving
    assert target.reads == per_s
