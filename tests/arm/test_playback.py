"""Playing hand-made recordings: fitted, slowed only as much as the limits need (and said),
refused only for what cannot be followed, always before anything moves."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armctl.errors import JointLimitError, MotionRefusedError
from armctl.motion.playback import plan_playback
from armctl.teach_files import RecordingWriter

from .hand_recordings import A_MAX, TICK, V_MAX, hand_recording, wave

NAMES = ["a", "b", "c"]
LO, HI = np.full(3, -2.0), np.full(3, 2.0)


def test_slow_hand_recording_plays_as_recorded():
    t, q = hand_recording()
    plan = plan_playback(t, q, NAMES, V_MAX, A_MAX, LO, HI)
    assert plan.slowdown == 1.0
    assert plan.trajectory.duration == pytest.approx(t[-1])


def test_too_fast_is_slowed_just_enough_and_says_so():
    t, q = hand_recording()
    plan = plan_playback(t, q, NAMES, V_MAX, A_MAX, LO, HI, speed=6.0)
    assert plan.slowdown > 1.5 and f"{plan.slowdown:.2f}x slower" in plan.message
    ts = np.linspace(0.0, plan.trajectory.duration, 2000)
    assert np.max(np.abs(plan.trajectory.velocity(ts)) / V_MAX) <= 1.0
    assert np.max(np.abs(plan.trajectory.acceleration(ts)) / A_MAX) <= 1.0
    # Not slower than needed: without the 1 % margin some limit would be reached.
    worst = max(np.max(np.abs(plan.trajectory.velocity(ts)) / V_MAX),
                math.sqrt(np.max(np.abs(plan.trajectory.acceleration(ts)) / A_MAX)))
    assert worst > 0.97


def test_discontinuity_is_refused_naming_time_and_joint():
    t, q = hand_recording()
    q = q.copy()
    q[70, 2] += 0.5  # one glitched sample
    pattern = (rf"^recording sample 70 of {len(t)} \(t = {t[70]:.3f} s\) refused before moving: "
               r"joint c jumps \+2[89]\.\d deg")
    with pytest.raises(MotionRefusedError, match=pattern):
        plan_playback(t, q, NAMES, V_MAX, A_MAX, LO, HI)


def test_path_outside_the_soft_limits_is_refused_with_the_joint():
    t, q = hand_recording()
    with pytest.raises(JointLimitError, match="joint a goes outside its soft limits") as e:
        plan_playback(t, q, NAMES, V_MAX, A_MAX, LO, np.array([0.3, 2.0, 2.0]))
    assert e.value.joint == "a"


@pytest.mark.parametrize("speed", [0.0, -1.0, math.nan, math.inf])
def test_bad_speed_is_refused(speed):
    t, q = hand_recording()
    with pytest.raises(MotionRefusedError, match="speed"):
        plan_playback(t, q, NAMES, V_MAX, A_MAX, LO, HI, speed=speed)


def _hand_file(arm, path, seed=0):
    """A recording of the arm's first three joints waving around home, as a loaded computer
    writes it (jitter, tick grid, lost samples); the other joints stay at home."""
    t, q3 = hand_recording(seed)
    home = np.asarray(arm.cfg.poses["home"], dtype=float)
    q = np.tile(home, (t.size, 1))
    q[:, :3] += q3
    with RecordingWriter(path, arm=arm.cfg.name, joints=arm.names, joint_types=arm.types,
                         rate_hz=50) as w:
        for ti, qi in zip(t, q):
            w.add(float(ti), qi)
    return t, q


def test_arm_plays_a_jittery_quantised_gappy_recording(open_sim, tmp_path):
    arm, _tap = open_sim("so101")
    _t, _q = _hand_file(arm, tmp_path / "hand.jsonl")
    seen = []
    arm.executor.on_tick = lambda res: seen.append(res.present.copy())
    stats = arm.play(tmp_path / "hand.jsonl")
    arm.executor.on_tick = None
    assert not stats.warnings  # slow motion: played as recorded, not slowed
    played = np.array(seen)
    home = np.asarray(arm.cfg.poses["home"], dtype=float)
    # Every point of the true motion was passed close by.
    ts = np.linspace(0.0, 3.0, 61)
    truth = home[:3] + wave(ts)
    d = [np.min(np.max(np.abs(played[:, :3] - p), axis=1)) for p in truth]
    assert max(d) < math.radians(1.5)
    np.testing.assert_allclose(arm.joints()[:3], home[:3] + wave(np.array(3.0)), atol=3 * TICK)


def test_arm_refuses_a_glitched_recording_before_moving(open_sim, tmp_path):
    arm, tap = open_sim("so101")
    path = tmp_path / "glitch.jsonl"
    _hand_file(arm, path)
    lines = path.read_text().splitlines()
    row = json.loads(lines[50])
    row["q"][1] += 0.8
    lines[50] = json.dumps(row)
    path.write_text("\n".join(lines) + "\n")
    n = len(tap.goal_joints(arm))
    with pytest.raises(MotionRefusedError, match=f"joint {arm.names[1]} jumps"):
        arm.play(path)
    assert len(tap.goal_joints(arm)) == n  # nothing was written
