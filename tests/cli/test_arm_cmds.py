"""`armctl move|home|park|torque|teach|follow|run` on the simulator (stepped clock)."""

from __future__ import annotations

import json

import pytest

from armctl.cli.main import main

FAST = ["--sim-speed", "max"]


@pytest.fixture(autouse=True)
def _locks(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))


def _tool_xyz(out: str) -> list[float]:
    line = [ln for ln in out.splitlines() if ln.startswith("tool:")][-1]
    w = line.split()
    return [float(w[w.index(k) + 1]) for k in ("X", "Y", "Z")]


def test_move_xyz_prints_the_reached_pose(capsys):
    assert main(["move", "so101", "--xyz", "200mm", "30mm", "100mm", *FAST]) == 0
    out = capsys.readouterr().out
    x, y, z = _tool_xyz(out)
    assert abs(x - 200) < 1 and abs(y - 30) < 1 and abs(z - 100) < 1
    assert "exit policy: hold" in out


def test_move_joints_in_degrees(capsys):
    assert main(["move", "so101", "--joints", "10", "-40", "50", "30", "0", "--deg", *FAST]) == 0
    out = capsys.readouterr().out
    assert "shoulder_pan 10.0 deg" in out and "elbow_flex 50.0 deg" in out


def test_unreachable_line_exits_3_saying_where(capsys):
    assert main(["move", "so101", "--xyz", "600", "0", "100", "--mm", "--line", *FAST]) == 3
    err = capsys.readouterr().err
    # what was typed first, then the line's target, then where on it
    assert err.startswith("armctl: error: --xyz 600 0 100 (mm): straight line to (600.0, 0.0, "
                          "100.0) mm refused before moving") and "% along the line" in err


def test_bad_arguments_exit_2(capsys):
    assert main(["move", "so101", *FAST]) == 2
    assert "exactly one of --joints or --xyz" in capsys.readouterr().err
    assert main(["move", "so101", "--joints", "1", "2", *FAST]) == 2
    assert "has 5 joints" in capsys.readouterr().err
    assert main(["home", "so101", "--sim-speed", "fast"]) == 2


def test_home_park_and_torque(capsys):
    assert main(["park", "so101", *FAST]) == 0
    assert "at park" in capsys.readouterr().out
    assert main(["torque", "so101", "off", *FAST]) == 3  # the sim starts at home: raised
    assert "--force" in capsys.readouterr().err
    assert main(["torque", "so101", "off", "--force", *FAST]) == 0
    assert main(["torque", "so101", "on", *FAST]) == 0
    assert "nothing moved" in capsys.readouterr().out


def test_exit_policy_override(capsys):
    assert main(["home", "so101", "--on-exit", "release", *FAST]) == 0
    assert "release: torque off" in capsys.readouterr().out


def test_teach_record_then_play(tmp_path, capsys):
    out = tmp_path / "demo.jsonl"
    assert main(["teach", "record", "so101", "--out", str(out), "--duration", "0.5",
                 "--yes", *FAST]) == 0
    assert "recorded 26 samples" in capsys.readouterr().out
    header = json.loads(out.read_text().splitlines()[0])
    assert header["format"] == "armctl-recording" and header["arm"] == "so101"
    assert main(["teach", "play", "so101", str(out), *FAST]) == 0
    assert "played 26 samples" in capsys.readouterr().out


def test_follow_runs_for_a_duration(capsys):
    assert main(["follow", "so101", "so101", "--duration", "0.5", *FAST]) == 0
    captured = capsys.readouterr()
    assert "followed for 0.5 s at" in captured.out and "rate" in captured.err


def test_run_sequence(tmp_path, capsys):
    seq = tmp_path / "seq.toml"
    seq.write_text('[[keyframe]]\njoints = [10, -50, 60, 30, 0]\ntime = 1.0\n'
                   '[[keyframe]]\npose = "home"\ntime = 1.0\n[[keyframe]]\ngripper = 0.5\n')
    assert main(["run", "so101", str(seq), *FAST]) == 0
    out = capsys.readouterr().out
    assert "spline through 2 keyframes" in out and "gripper 0.50" in out
    bad = tmp_path / "bad.toml"
    bad.write_text('[[keyframe]]\npose = "nowhere"\n')
    assert main(["run", "so101", str(bad), *FAST]) == 2
    assert "no pose named 'nowhere'" in capsys.readouterr().err


def test_trace_file_of_a_move_keeps_every_goal_within_limits(tmp_path, capsys):
    from armctl.arm import Arm
    from armctl.clock import SimClock
    from tests.arm.simtap import WireTap, assert_goals_safe

    trace = tmp_path / "move.jsonl"
    assert main(["move", "so101", "--joints", "60", "-80", "80", "60", "100", "--deg",
                 "--speed", "1", "--trace", str(trace), *FAST]) == 0
    tap = WireTap.from_trace(trace)
    ref = Arm.open("so101", port="sim", clock=SimClock(), torque=False)  # its calibration
    try:
        goals = tap.goal_joints(ref)
        assert len(goals) > 20  # the whole move is in the trace
        assert_goals_safe(ref, tap)
        assert abs(goals[-1][4] - 1.745) < 0.01  # ended at wrist_roll 100 deg
        assert tap.writes()[0].name == "sync_write"  # nothing written during the handshake
        assert {p.name for _, p in tap.packets[:12]} <= {"ping", "read"}
    finally:
        ref.close()
