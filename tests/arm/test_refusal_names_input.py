"""A refusal names what the user asked first - the target typed, the keyframe, the sample of
the recording - then where on the path it breaks (issue 20, item 3)."""

from __future__ import annotations

import numpy as np
import pytest

from armctl.cli.main import main
from armctl.errors import SafetyError
from armctl.teach_files import Recording, parse_sequence

FAST = ["--sim-speed", "max"]
CROSSES = np.array([-0.43, 1.22, 0.83, 1.25, -1.3])  # so101: above the table, the way there not


def test_a_target_below_the_table_is_named_not_a_path_sample(open_sim):
    arm, tap = open_sim("so101")
    n = len(tap.goal_joints(arm))
    with pytest.raises(SafetyError) as e:
        arm.move_to((0.2, 0.0, -0.0578))
    assert str(e.value) == ("target (200.0, 0.0, -57.8) mm refused: tool at z = -57.8 mm is below "
                            "the table plane z = 0.0 mm")
    with pytest.raises(SafetyError, match=r"^target \(200.0, 0.0, -57.8\) mm refused"):
        arm.move_to((0.2, 0.0, -0.0578), path="line")
    assert len(tap.goal_joints(arm)) == n


def test_a_path_that_crosses_the_table_names_the_target_then_where(open_sim):
    arm, _ = open_sim("so101")
    assert arm.fk(CROSSES)[2, 3] > 0.02  # the target itself is 20 mm above the table
    with pytest.raises(SafetyError) as e:
        arm.move_joints(CROSSES)
    assert str(e.value).startswith("joint move to move_joints target (-24.6 deg, 69.9 deg, "
                                   "47.6 deg, 71.6 deg, -74.5 deg): refused at ")
    assert "% of the way (t = " in str(e.value) and "below the table plane" in str(e.value)


def test_the_cli_names_the_target_as_typed_first(capsys):
    assert main(["move", "so101", "--xyz", "0.2", "0", "-0.0578", *FAST]) == 3
    assert capsys.readouterr().err.startswith(
        "armctl: error: --xyz 0.2 0 -0.0578 (m): target (200.0, 0.0, -57.8) mm refused: tool at "
        "z = -57.8 mm")


def test_a_keyframe_below_the_table_is_named_with_what_it_asks(open_sim):
    arm, _ = open_sim("so101")
    for path in ("joint", "line"):
        seq = parse_sequence({"keyframe": [{"pose": "home"},
                                           {"xyz": [200, 0, -57.8], "path": path}]}, dof=5)
        with pytest.raises(SafetyError) as e:
            arm.plan_sequence(seq)
        assert str(e.value).startswith("keyframe[1] (xyz (200.0, 0.0, -57.8) mm)")
        assert "z = -57.8 mm is below the table plane" in str(e.value)


def test_timed_keyframes_name_the_keyframe_then_where_the_spline_breaks(open_sim):
    arm, _ = open_sim("so101")
    start = np.degrees(arm.motion.start())
    seq = parse_sequence({"units": {"angle": "deg"}, "keyframe": [
        {"joints": np.degrees(CROSSES).tolist(), "time": 3.0},
        {"joints": start.tolist(), "time": 3.0}]}, dof=5)
    with pytest.raises(SafetyError) as e:
        arm.plan_sequence(seq)
    assert str(e.value).startswith("keyframes 0..1: refused at t = ")
    assert "between the start and keyframe[0]" in str(e.value)


def test_a_recording_below_the_table_names_its_sample(open_sim):
    arm, _ = open_sim("so101")
    start = arm.motion.start()
    t = np.linspace(0.0, 4.0, 201)
    s = 0.5 - 0.5 * np.cos(np.pi * t / 4.0)
    q = start + np.multiply.outer(s, CROSSES - start)  # the hand went through the table
    rec = Recording({"arm": "so101", "joints": list(arm.names)}, t, q)
    z = np.array([arm.motion.base_pose_of(v)[2, 3] for v in q])
    first = int(np.flatnonzero(z < 0)[0])
    with pytest.raises(SafetyError) as e:
        arm.plan_play(rec)
    assert str(e.value).startswith(f"recording: refused at sample {first} of 201 "
                                   f"(t = {t[first]:.2f} s): tool at z = ")
