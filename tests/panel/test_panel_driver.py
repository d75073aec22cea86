"""The panel's driver without a browser: what pages send, checked, leased and passed to the
jog (so101 on the simulator, stepped clock: the loop ticks when the test says)."""

from __future__ import annotations

import json
import sys
import time

import numpy as np
import pytest

from armctl.cli.sim_cmds import control_joints
from armctl.clock import SimClock
from armctl.errors import MotionRefusedError, PageInputError
from armctl.jog.loop import JogLoop
from armctl.jog.session import open_session
from armctl.panel.driver import PanelDriver
from armctl.panel.recording import HandRecording, Playback
from armctl.sim.control import SimControl


@pytest.fixture
def rig():
    s = open_session("so101", port="sim", clock=SimClock())
    d = PanelDriver(s)
    s.loop = JogLoop(d, clock=s.arm.clock)
    s.loop.run_for(0.1)
    yield s, d
    d.request_exit()
    s.loop.run_for(1.0)
    s.close()


def _handle_pose(d, dz=0.0):
    """The world pose (position, wxyz) of the tool, raised by ``dz`` (m)."""
    from armctl.viz.live import _wxyz

    T = np.asarray(d.arm.chain.fk(d.controller.snapshot.q), dtype=float)
    return T[:3, 3] + [0.0, 0.0, dz], _wxyz(T[:3, :3])


@pytest.mark.parametrize("position, wxyz, why", [
    ([np.nan, 0.0, 0.1], None, "finite"),
    ([0.1, 0.0], None, "expected 3 numbers"),
    (["a", 0.0, 0.1], None, "numbers"),
    ([5.0, 0.0, 0.1], None, "reach"),
    (None, [2.0, 0.0, 0.0, 0.0], "norm"),
    (None, [np.inf, 0.0, 0.0, 1.0], "finite"),
])
def test_a_malformed_drag_is_dropped_counted_and_never_sent(rig, position, wxyz, why):
    s, d = rig
    p0, q0 = _handle_pose(d)
    sent = d.controller.goals_sent
    with pytest.raises(PageInputError, match=why):
        d.drag("page 1", p0 if position is None else position, q0 if wxyz is None else wxyz)
    s.loop.run_for(0.5)
    assert d.dropped.total == 1 and d.dropped.by_kind["drag"] == 1
    assert d.controller.goals_sent == sent and d.lease.owner is None


@pytest.mark.parametrize("call, why", [
    (lambda d: d.joints("page 1", [0.0] * 4), "expected 5 numbers"),
    (lambda d: d.joints("page 1", [10.0, 0, 0, 0, 0]), "outside its limits"),
    (lambda d: d.joints("page 1", [np.nan, 0, 0, 0, 0]), "finite"),
    (lambda d: d.speed("page 1", 1.5), "fraction"),
    (lambda d: d.gripper("page 1", float("nan")), "finite"),
    (lambda d: d.go("page 1", "dance"), "no button"),
])
def test_malformed_page_messages_are_dropped_and_counted(rig, call, why):
    s, d = rig
    sent = d.controller.goals_sent
    with pytest.raises(PageInputError, match=why):
        call(d)
    s.loop.run_for(0.5)
    assert d.dropped.total == 1 and d.controller.goals_sent == sent


def test_one_page_drives_a_second_is_told_who_and_stop_is_anyones(rig):
    s, d = rig
    p, w = _handle_pose(d, dz=0.01)
    d.drag("page 1", p, w)
    s.loop.run_for(0.1)
    with pytest.raises(MotionRefusedError, match=r"another client \(page 1\) drives"):
        d.drag("page 2", p, w)
    with pytest.raises(MotionRefusedError, match="page 1"):
        d.go("page 2", "park")
    d.stop("page 2")  # any page may stop
    s.loop.run_for(0.04)
    assert d.controller.stopped and d.lease.owner == "page 1"
    d.disconnected("page 1")  # the driver left: the next page may drive at once
    assert d.lease.owner is None
    d.resume("page 2")
    s.loop.run_for(0.04)
    assert not d.controller.stopped and d.lease.owner == "page 2"


def test_torque_off_is_refused_while_the_arm_is_raised(rig):
    s, d = rig
    assert d.arm.is_raised()  # so101 starts at home, above its park pose
    d.torque("page 1", False)
    s.loop.run_for(0.04)
    assert d.controller.torque_on and "raised" in d.notice
    d.torque("page 1", False, supported=True)  # "I am holding the arm"
    s.loop.run_for(0.04)
    assert not d.controller.torque_on and not d.arm.torque_enabled


def test_record_by_hand_then_play_back_planned_as_teach_play(rig, tmp_path):
    s, d = rig
    hand = SimControl(d.arm.sim.bus, control_joints(s.cfg, d.arm.sim))
    path = tmp_path / "hand.jsonl"
    rec = HandRecording(d.arm, path)
    page_sample = rec._sample

    def sample(k, t, q):  # the hand turns the arm while it records; then "stop recording"
        page_sample(k, t, q)
        assert not d.controller.torque_on  # torque went off through the jog first
        hand.execute(f"hand shoulder_pan {min(t, 1.0) * 20:.3f}deg")
        if t >= 1.5:
            rec.stop()

    rec._sample = sample
    d.start("page 1", lambda: rec, torque_off=True, supported=True)  # "I am holding the arm"
    s.loop.run_for(0.02)  # the recording runs (on the stepped clock) until stopped
    assert d.activity is None and "recorded" in d.activity_done, d.activity_done
    act = rec
    lines = path.read_text(encoding="utf-8").splitlines()
    assert len(lines) > 50 and json.loads(lines[-1])
    assert len(act.t) == len(act.q) > 50  # what the page plots
    assert abs(np.degrees(act.q[-1][0]) - 20.0) < 0.5
    # play it back: refused with torque off (nothing moves), then planned and run
    d.start("page 1", lambda: Playback(d.arm, path))
    s.loop.run_for(0.04)
    assert d.activity is None and "torque is off" in d.notice
    d.torque("page 1", True)
    s.loop.run_for(0.04)
    assert d.controller.torque_on and d.arm.torque_enabled, (d.controller.status,
                                                             d.controller.status_message)
    d.start("page 1", lambda: Playback(d.arm, path))
    s.loop.run_for(0.04)
    assert isinstance(d.activity, Playback)
    hand.execute("hand shoulder_pan 0deg")
    end = time.monotonic() + 30.0  # hang guard: the Arm's move thread runs the playback
    while d.activity is not None and time.monotonic() < end:
        s.loop.run_for(0.02)
        time.sleep(0.005)
    assert "finished" in d.activity_done, (d.activity_done, d.notice)


def test_a_playback_outside_the_soft_limits_is_refused_before_anything_moves(rig, tmp_path):
    s, d = rig
    from armctl.teach_files import RecordingWriter

    path = tmp_path / "wild.jsonl"
    w = RecordingWriter(path, arm="so101", joints=d.arm.names, joint_types=d.arm.types,
                        rate_hz=50.0)
    q = np.asarray(d.controller.snapshot.q, dtype=float)
    for k in range(100):
        q2 = q.copy()
        q2[0] = k * 0.05  # 5 rad at the end: beyond shoulder_pan's soft limit
        w.add(k * 0.02, q2)
    w.close()
    sent = d.controller.goals_sent
    d.start("page 1", lambda: Playback(d.arm, path))
    s.loop.run_for(0.5)
    assert d.activity is None and "limit" in d.notice, d.notice
    assert d.controller.goals_sent == sent


def test_calibration_with_the_eeprom_option_writes_the_offsets_and_locks_motion(rig, tmp_path):
    """The page's "write homing offsets (EEPROM)": the servos get the offsets the file
    records, and the panel refuses motion until reopened with the new calibration."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    from armctl.panel.calibration import CalibrationSweep

    s, d = rig
    hand = SimControl(d.arm.sim.bus, control_joints(s.cfg, d.arm.sim))
    names = [j.name for j in s.cfg.joints]
    out = tmp_path / "cal.toml"
    sweep = CalibrationSweep(d.arm, s.cfg, out, eeprom=True)
    d.start("page 1", lambda: sweep, torque_off=True, supported=True)
    s.loop.run_for(0.04)
    for n in names:
        assert hand.execute(f"hand {n} 0deg").startswith("ok")
    sweep.zero_here()
    s.loop.run_for(0.04)
    assert sweep.stage == "sweep"
    grip = s.cfg.gripper
    for k, deg in enumerate((-30, -60, -30, 0, 30, 60, 30, 0)):
        for n in names:
            hand.execute(f"hand {n} {deg}deg")
        hand.execute(f"hand {grip.name} {grip.limits[k % 2]}")
        s.loop.run_for(0.04)
    sweep.finish()
    s.loop.run_for(0.04)
    assert d.activity is None and "calibration written" in d.activity_done, d.activity_done
    joints = tomllib.loads(out.read_text(encoding="utf-8"))["joints"]
    written = {n: j for n, j in joints.items() if j["homing_offset_written"]}
    assert written, joints
    ids = {j.name: j.servo.id for j in s.cfg.joints} | {grip.name: grip.servo.id}
    for n, j in written.items():  # what the file says is what the servo's EEPROM holds
        assert d.arm.sim.bus.servo(ids[n]).get("homing_offset") == j["homing_offset"]
    sent = d.controller.goals_sent
    with pytest.raises(MotionRefusedError, match="restart the panel"):
        d.go("page 1", "home")
    s.loop.run_for(0.2)
    assert d.controller.goals_sent == sent


def _short_recording(d, folder):
    rec = HandRecording(d.arm, folder / "hand.jsonl")
    rec._sample = lambda _k, _t, _q: rec.stop()  # one sample, then "stop recording"
    return rec


def _calibration(d, folder):
    from armctl.panel.calibration import CalibrationSweep

    return CalibrationSweep(d.arm, d.cfg, folder / "cal.toml")


@pytest.mark.parametrize("make", [_short_recording, _calibration],
                         ids=["record by hand", "calibration"])
def test_an_activity_by_hand_is_refused_while_the_arm_is_raised(rig, tmp_path, make):
    """As the torque-off button: a raised arm would fall, so recording or calibrating by
    hand (torque off) is refused, torque stays on and nothing is written, unless the user
    ticked 'I am holding the arm'. At its park pose (it rests there) no tick is needed."""
    s, d = rig
    assert d.arm.is_raised()  # so101's simulator starts raised
    d.start("page 1", lambda: make(d, tmp_path), torque_off=True)
    s.loop.run_for(0.1)
    assert d.activity is None and "raised and would fall" in d.notice, d.notice
    assert "I am holding the arm" in d.notice
    assert d.controller.torque_on and d.arm.torque_enabled
    assert not list(tmp_path.iterdir())  # nothing written
    d.go("page 1", "park")
    s.loop.run_for(8.0)
    assert not d.arm.is_raised(), d.controller.status_message
    d.start("page 1", lambda: make(d, tmp_path), torque_off=True)
    s.loop.run_for(0.04)
    assert not d.controller.torque_on and "refused" not in d.notice, d.notice
    d.stop("page 1")
    s.loop.run_for(0.1)
