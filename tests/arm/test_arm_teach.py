"""Teach and replay on the sim: record -> play reproduces it; follow; keyframes; jog hooks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.clock import SimClock
from armctl.errors import MotionRefusedError
from armctl.teach_files import load_recording


def _hand_path(t):
    """A hand-guided motion (rad offsets from home) over 2 s (the elbow folds to 1.3 rad: a
    deeper fold brings the upper arm's and the wrist's capsules together)."""
    s = min(t / 2.0, 1.0)
    w = 0.5 - 0.5 * math.cos(math.pi * s)
    return np.array([0.6 * w, -0.3 * w, 0.3 * w, 0.2 * math.sin(math.pi * s), 0.5 * w])


def _record_demo(arm, path, duration=2.5):
    home = np.asarray(arm.cfg.poses["home"], dtype=float)
    entries = [arm.driver.cal[n] for n in arm.names]

    def move_hand(k, t, q):
        target = home + _hand_path(t + 1.0 / 50)
        for e, v in zip(entries, target):
            arm.sim.bus.move_by_hand(e.servo_id, e.calibration.ticks_unclamped(float(v)))

    # force: the simulated hand holds the raised arm as torque goes off
    return arm.record(path, rate_hz=50, duration=duration, on_sample=move_hand, force=True)


def test_record_writes_samples_with_pose_and_torque_off(open_sim, tmp_path):
    arm, _ = open_sim("so101")
    rec = _record_demo(arm, tmp_path / "demo.jsonl")
    assert not arm.torque_enabled
    assert all(not s.torque for s in arm.sim.bus.all_servos())
    assert 120 <= len(rec) <= 130  # 2.5 s at 50 Hz
    home = np.asarray(arm.cfg.poses["home"])
    np.testing.assert_allclose(rec.q[-1], home + _hand_path(2.0), atol=2e-3)
    np.testing.assert_allclose(rec.xyz[-1], arm.fk(rec.q[-1])[:3, 3], atol=1e-6)
    assert rec.gripper is not None
    assert load_recording(tmp_path / "demo.jsonl").header["arm"] == "so101"


def test_record_then_play_reproduces_the_path(open_sim, tmp_path):
    arm, _ = open_sim("so101")
    rec = _record_demo(arm, tmp_path / "demo.jsonl")
    arm.torque(True)
    # Start somewhere else, so play must first approach the first sample slowly.
    arm.move_joints(np.asarray(arm.cfg.poses["home"]) + np.array([0.3, 0.2, 0, 0, 0]), speed=1.0)
    seen = []
    arm.executor.on_tick = lambda res: seen.append(res.present.copy())
    stats = arm.play(rec, speed=1.0)
    arm.executor.on_tick = None
    assert stats.settled
    np.testing.assert_allclose(arm.joints(), rec.q[-1], atol=3e-3)
    # The played tool path stays close to the recorded one (same samples, same timing).
    played = np.array([arm.fk(q)[:3, 3] for q in seen[-len(rec):]])
    recorded = rec.xyz
    d = np.array([np.min(np.linalg.norm(recorded - p, axis=1)) for p in played])
    assert d.max() < 0.004


def test_too_fast_recording_is_slowed_or_refused(open_sim, tmp_path):
    arm, tap = open_sim("so101")
    rec = _record_demo(arm, tmp_path / "demo.jsonl")
    arm.torque(True)
    n = len(tap.goal_joints(arm))
    with pytest.raises(MotionRefusedError, match="slower than speed 6"):
        arm.play(rec, speed=6.0, on_limit="refuse")
    assert len(tap.goal_joints(arm)) == n  # refused before moving
    stats = arm.play(rec, speed=6.0)  # the default: slowed just enough, and said
    assert any("slower" in w for w in stats.warnings)
    np.testing.assert_allclose(arm.joints(), rec.q[-1], atol=3e-3)


def test_follow_mirrors_the_leader(open_sim):
    clock = SimClock()
    follower, _ = open_sim("so101", clock=clock)
    home = np.asarray(follower.cfg.poses["home"]) + np.array([0.4, 0, 0, 0, 0])
    leader, _ = open_sim("so101", clock=clock, torque=False, sim_start=home)
    entries = [leader.driver.cal[n] for n in leader.names]
    t0 = {"t": None}

    def hand(res):
        t0["t"] = clock.now() if t0["t"] is None else t0["t"]
        t = clock.now() - t0["t"]
        target = home + 0.5 * _hand_path(t)
        for e, v in zip(entries, target):
            leader.sim.bus.move_by_hand(e.servo_id, e.calibration.ticks_unclamped(float(v)))

    statuses = []
    follower.executor.on_tick = hand
    status = follower.follow(leader, duration=3.0, on_status=statuses.append)
    follower.executor.on_tick = None
    np.testing.assert_allclose(follower.joints(), leader.joints(), atol=0.01)
    assert 45 <= status.rate_hz <= 55
    assert statuses and statuses[-1].lag_rad < 0.05


def test_keyframe_sequence_runs_smoothly_through_keyframes(open_sim, tmp_path):
    arm, tap = open_sim("so101")
    seq = tmp_path / "seq.toml"
    seq.write_text("""
units = { length = "mm", angle = "deg" }
[[keyframe]]
joints = [20, -50, 50, 40, 0]
time = 1.0
[[keyframe]]
joints = [-20, -40, 60, 30, 30]
time = 1.0
[[keyframe]]
xyz = [200, 0, 100]
time = 1.5
[[keyframe]]
gripper = 0.2
[[keyframe]]
wait = 0.3
[[keyframe]]
xyz = [200, 50, 100]
path = "line"
[[keyframe]]
pose = "home"
""")
    log = arm.run_sequence(seq, speed=1.0)
    assert len(log) == 5 and log[0].startswith("keyframes 0..2: spline through 3")
    np.testing.assert_allclose(arm.joints(), arm.cfg.poses["home"], atol=3e-3)
    # The spline passed close to the middle keyframe without stopping there.
    goals = tap.goal_joints(arm)
    mid = np.radians([-20, -40, 60, 30, 30])
    assert np.min(np.linalg.norm(goals - mid, axis=1)) < 0.02


def test_stream_goal_limits_and_reports(open_sim):
    arm, _ = open_sim("so101")
    target = np.asarray(arm.cfg.poses["home"], dtype=float).copy()
    target[0] = 3.0  # beyond the soft limit
    results = [arm.stream_goal(target) for _ in range(5)]
    rules = {c.rule for r in results for c in r.clamps}
    assert "soft_limit" in rules and "rate" in rules
    assert results[-1].goal[0] < arm.soft_upper[0]
    for _ in range(200):
        arm.clock.sleep(arm.executor.dt)
        res = arm.stream_goal(target)
    assert res.goal[0] == pytest.approx(arm.soft_upper[0])
    st = arm.state()
    assert set(st.temperatures) >= set(arm.names) and st.torque
    assert st.pose.shape == (4, 4) and st.gripper is not None


def test_gripper_moves_no_faster_than_its_limit(open_sim):
    arm, tap = open_sim("so101")
    g = arm.cfg.gripper
    arm.gripper(0.0)
    n = len(tap.register_writes("goal_position", "STS3215"))
    handle = arm.gripper(1.0, wait=False)
    assert handle.wait(timeout=30) == pytest.approx(g.open)
    writes = [v[6] for _, v in tap.register_writes("goal_position", "STS3215")[n:] if 6 in v]
    cal = arm.driver.cal[g.name].calibration
    q = np.array([cal.to_q(w) for w in writes])
    dt = arm.executor.dt
    assert len(q) > 10 and abs(q[-1] - g.open) < 2e-3
    assert np.max(np.abs(np.diff(q))) / dt <= g.max_velocity * 1.02 + cal.radians_per_tick / dt


def test_follow_refuses_a_leader_with_torque_on(open_sim):
    clock = SimClock()
    follower, _ = open_sim("so101", clock=clock)
    leader, _ = open_sim("so101", clock=clock)
    with pytest.raises(MotionRefusedError, match="torque=False"):
        follower.follow(leader, duration=0.1)


def test_follow_a_different_arm_through_its_pose(open_sim):
    clock = SimClock()
    follower, _ = open_sim("so101", clock=clock)
    leader, _ = open_sim("px100", clock=clock, torque=False)  # 4 DOF, other kinematics
    status = follower.follow(leader, duration=1.0)
    assert status.rate_hz > 45
    np.testing.assert_allclose(follower.pose()[:3, 3], leader.pose()[:3, 3], atol=2e-3)


def test_same_design_maps_joint_to_joint(open_sim):
    from armctl.motion.teach_ops import joint_map, same_kinematics

    a, _ = open_sim("so101", torque=False)
    b, _ = open_sim("koch", torque=False)
    assert same_kinematics(a, a) and not same_kinematics(a, b)
    q = a.joints()
    np.testing.assert_allclose(joint_map(a, a)(q), q)
    with pytest.raises(Exception, match="same number of joints"):
        joint_map(open_sim("px100", torque=False)[0], a, "joints")


def test_play_replays_the_gripper_too(open_sim, tmp_path):
    from armctl.teach_files import RecordingWriter

    arm, tap = open_sim("so101")
    home = np.asarray(arm.cfg.poses["home"], dtype=float)
    path = tmp_path / "grip.jsonl"
    with RecordingWriter(path, arm="so101", joints=arm.names) as w:
        for k in range(101):  # 2 s: joints still, gripper opens from 0 to 1
            w.add(k * 0.02, home, gripper=min(k / 50.0, 1.0))
    n = len(tap.register_writes("goal_position", "STS3215"))
    arm.play(path)
    g = arm.cfg.gripper
    cal = arm.driver.cal[g.name].calibration
    grip = [cal.to_q(v[6]) for _, v in tap.register_writes("goal_position", "STS3215")[n:]
            if 6 in v]
    assert abs(grip[-1] - g.open) < 2e-3
    dt = arm.executor.dt
    assert np.max(np.abs(np.diff(grip))) <= g.max_velocity * dt + cal.radians_per_tick


def test_random_streams_never_put_an_unsafe_goal_on_the_wire(open_sim):
    """Fuzz: wild targets (far outside the limits too), random speeds and pauses; the
    fixture then checks every goal on the wire against soft and step limits."""
    arm, tap = open_sim("so101")
    rng = np.random.default_rng(42)
    n0 = len(tap.goal_joints(arm))
    span = arm.soft_upper - arm.soft_lower
    for _ in range(60):
        target = arm.soft_lower - 0.5 * span + rng.random(arm.dof) * 2.0 * span
        speed = float(rng.uniform(0.05, 1.0))
        for _ in range(int(rng.integers(1, 15))):
            arm.stream_goal(target, speed=speed)
            arm.clock.sleep(arm.executor.dt * float(rng.choice([1.0, 1.0, 3.0, 10.0])))
    goals = tap.goal_joints(arm)[n0:]
    assert len(goals) > 200
    dt = arm.executor.dt
    tick = 2 * np.pi / 4096
    v = np.abs(np.diff(goals, axis=0)) / dt
    assert np.all(v <= arm.v_max + 1.01 * tick / dt)  # never faster than max velocity


def test_a_recording_after_a_stall_has_no_burst_of_samples(open_sim, tmp_path):
    """A stall (a slow read, a suspended process) drops samples; the loop does not catch up
    with samples a few microseconds apart that a replay would read as a jump."""
    arm, _ = open_sim("so101")

    def stall_once(k, t, q):
        if k == 10:
            arm.clock.advance(0.5)  # half a second in which no sample could be taken

    rec = arm.record(tmp_path / "stall.jsonl", rate_hz=50, duration=1.0, on_sample=stall_once,
                     force=True)
    gaps = np.diff(rec.t)
    assert gaps.min() >= 0.02 - 1e-9  # never closer than the rate's period
    assert gaps.max() == pytest.approx(0.5, abs=1e-6)  # the stall shows as one gap


@pytest.mark.parametrize("kind", ["pose", "joints", "cartesian"])
def test_a_hand_built_keyframe_without_its_part_is_refused_naming_it(open_sim, kind):
    from armctl.errors import ConfigError
    from armctl.teach_files import Keyframe, KeyframeSequence

    arm, tap = open_sim("so101")
    before = len(tap.writes())
    part = {"pose": "pose", "joints": "joints", "cartesian": "xyz"}[kind]
    with pytest.raises(ConfigError, match=rf"keyframe\[0\]\.{part}: this keyframe needs"):
        arm.plan_sequence(KeyframeSequence((Keyframe(kind, 0),)))
    assert len(tap.writes()) == before
