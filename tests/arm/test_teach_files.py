"""Recording and keyframe-sequence files: incremental writes, crash tolerance, clear errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armctl.errors import ConfigError
from armctl.teach_files import (
    RecordingWriter,
    group_keyframes,
    load_recording,
    load_sequence,
)

NAMES = ["a", "b"]


def _write(tmp_path, n=50, rate=50.0, amp=0.5):
    path = tmp_path / "demo.jsonl"
    with RecordingWriter(path, arm="test", joints=NAMES, rate_hz=rate) as w:
        for k in range(n):
            t = k / rate
            w.add(t, [amp * math.sin(t), -amp * t], xyz=[0.1, 0.0, t], rpy=[0, 0, 0], gripper=0.5)
    return path


def test_round_trip(tmp_path):
    path = _write(tmp_path)
    rec = load_recording(path)
    assert rec.joint_names == ("a", "b")
    assert len(rec) == 50 and not rec.truncated
    assert rec.q[10, 0] == pytest.approx(0.5 * math.sin(0.2))
    assert rec.xyz.shape == (50, 3) and rec.gripper[3] == 0.5
    assert rec.header["rate_hz"] == 50.0
    assert rec.arm == "test" and rec.joint_types == ("revolute", "revolute")
    assert not rec.planned


def test_samples_are_on_disk_before_close(tmp_path):
    path = tmp_path / "live.jsonl"
    w = RecordingWriter(path, arm="test", joints=NAMES)
    w.add(0.0, [0.0, 0.0])
    w.add(0.02, [0.01, 0.0])
    # Another reader sees both samples while the writer is still open (as after a crash).
    lines = path.read_text().splitlines()
    assert len(lines) == 3 and json.loads(lines[2])["q"] == [0.01, 0.0]
    w.close()


def test_cut_off_last_line_is_ignored(tmp_path):
    path = _write(tmp_path, n=5)
    path.write_text(path.read_text() + '{"t": 0.12, "q": [0.1,')
    rec = load_recording(path)
    assert len(rec) == 5 and rec.truncated


@pytest.mark.parametrize(
    "content, match",
    [
        ("", "empty"),
        ('{"format": "other"}\n', "not an armctl recording"),
        ('{"format": "armctl-recording", "version": 9, "joints": ["a"]}\n', "version 9"),
        ('{"format": "armctl-recording", "version": 1, "joints": ["a"]}\n{"t": 0, "q": [1, 2]}\n',
         "line 2.*1 values"),
        ('{"format": "armctl-recording", "version": 1, "joints": ["a"]}\n'
         '{"t": 1, "q": [1]}\n{"t": 0.5, "q": [1]}\n', "line 3.*backwards"),
        # joint names that are no strings were let through (joint_names then held numbers)
        ('{"format": "armctl-recording", "version": 1, "joints": ["a", 2]}\n'
         '{"t": 0, "q": [1, 2]}\n', "joints.*must be joint names"),
    ],
)
def test_bad_recordings_name_file_and_line(tmp_path, content, match):
    path = tmp_path / "bad.jsonl"
    path.write_text(content)
    with pytest.raises(ConfigError, match=match) as e:
        load_recording(path)
    assert "bad.jsonl" in str(e.value)


SEQ = """
units = { length = "mm", angle = "deg" }
repeat = 2

[[keyframe]]
pose = "home"
time = 2.0

[[keyframe]]
joints = [10, -20]
time = 1.0

[[keyframe]]
xyz = [200, 0, 100]
pitch = 90
time = 1.0

[[keyframe]]
xyz = [200, 50, 100]
path = "line"
speed = 0.5

[[keyframe]]
gripper = 1.0

[[keyframe]]
wait = 0.5
"""


def test_sequence_parses_to_si_and_groups_blendable_runs(tmp_path):
    path = tmp_path / "seq.toml"
    path.write_text(SEQ)
    seq = load_sequence(path, dof=2)
    assert seq.repeat == 2
    kf = seq.keyframes
    assert [k.kind for k in kf] == ["pose", "joints", "cartesian", "cartesian", "gripper", "wait"]
    np.testing.assert_allclose(kf[1].joints, np.radians([10, -20]))
    np.testing.assert_allclose(kf[2].xyz, [0.2, 0.0, 0.1])
    assert kf[2].pitch == pytest.approx(math.pi / 2)
    assert kf[3].path == "line" and kf[3].speed == 0.5
    runs = group_keyframes(seq)
    assert [len(r) for r in runs] == [3, 1, 1, 1]


@pytest.mark.parametrize(
    "body, key",
    [
        ('[[keyframe]]\npose = "home"\njoints = [1, 2]\n', "keyframe[0]"),
        ('[[keyframe]]\njoints = [1, 2, 3]\n', "keyframe[0].joints"),
        ('[[keyframe]]\ngripper = 2.0\n', "keyframe[0].gripper"),
        ('[[keyframe]]\nwait = 1\n[[keyframe]]\npose = "home"\ntime = -1\n', "keyframe[1].time"),
        ('units = { length = "inch" }\n[[keyframe]]\nwait = 1\n', "units.length"),
        ('[[keyframe]]\nxyz = [1, 2, 3]\npath = "arc"\n', "keyframe[0].path"),
        ('[[keyframe]]\nwiat = 1\n', "keyframe[0].wiat"),
        ('repeat = 0\n[[keyframe]]\nwait = 1\n', "repeat"),
    ],
)
def test_bad_sequences_name_the_key(tmp_path, body, key):
    path = tmp_path / "bad.toml"
    path.write_text(body)
    with pytest.raises(ConfigError) as e:
        load_sequence(path, dof=2)
    assert f"bad.toml: {key}:" in str(e.value)
