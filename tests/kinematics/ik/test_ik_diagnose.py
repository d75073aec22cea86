"""When the IK says no it says why: each reason is found, with its numbers, and reaches the
result, the exception, the ik / move / run commands."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from ik_helpers import shipped, two_link

from armctl.cli.main import main
from armctl.errors import UnreachableError
from armctl.kinematics.chain import Chain, DHRow
from armctl.kinematics.ik import IKTarget, diagnose, solve_ik
from armctl.kinematics.reach import arm_reach


def test_out_of_reach_says_by_how_much():
    chain = shipped("so101")
    res = solve_ik(chain, [1.0, 0.0, 0.1])
    d = res.diagnosis
    assert d.reason == "out_of_reach"
    # measured from the shoulder circle, against the one reach figure every command prints
    assert 0.5 < d.distance < 0.7
    assert f"{d.distance * 1000:.1f} mm beyond" in res.message
    assert f"{arm_reach(chain) * 1000:.0f} mm" in res.message


def test_dead_zone_says_how_close_is_too_close():
    # yaw, then an upper arm of 0.3 m and a forearm of 0.1 m: nothing within 0.2 m of the
    # shoulder (at 0.1 m height on the yaw axis)
    chain = Chain.from_dh([DHRow(0.0, math.pi / 2, 0.1, 0.0), DHRow(0.3, 0.0, 0.0, 0.0),
                           DHRow(0.1, 0.0, 0.0, 0.0)], limits=[(-math.pi, math.pi)] * 3)
    d = diagnose(chain, [0.05, 0.0, 0.1])
    assert d.reason == "dead_zone" and d.distance == pytest.approx(0.15, abs=1e-6)
    assert "150.0 mm inside the dead zone" in d.message


def test_a_joint_limit_in_the_way_is_named_with_the_value_it_would_need():
    chain = two_link(limits=[(-math.pi, math.pi), (0.0, 0.5)])  # the elbow bends 0..0.5 rad
    q = np.array([0.2, 1.5])
    d = diagnose(chain, chain.fk(q)[:3, 3])
    assert d.reason == "joint_limit" and d.joint == chain.joint_names[1]
    assert abs(d.joint_value) == pytest.approx(1.5, abs=1e-4)
    assert d.joint_limits == (0.0, 0.5)
    assert chain.joint_names[1] in d.message and "would need" in d.message


def test_a_pitch_the_position_does_not_allow_lists_the_pitches_that_work():
    chain = shipped("so101")
    p = [0.2, 0.0, 0.1]
    res = solve_ik(chain, IKTarget(p, pitch=-math.pi / 2))  # from below: not on a desk arm
    d = res.diagnosis
    assert d.reason == "pitch" and d.pitch == pytest.approx(-math.pi / 2)
    assert d.pitches and not any(a <= -math.pi / 2 <= b for a, b in d.pitches)
    assert "can be reached, but not at approach pitch -90°" in res.message
    # what it names is true: the middle of each range solves, the asked pitch does not
    for a, b in d.pitches:
        assert solve_ik(chain, IKTarget(p, pitch=(a + b) / 2)).success
        assert f"{math.degrees(a):.0f}°" in res.message


def _tilted_pose(chain, angle):
    T = chain.fk(chain.mid() + 0.1)
    c, s = math.cos(angle), math.sin(angle)
    bad = T.copy()
    bad[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ T[:3, :3]
    return bad


def test_a_five_dof_pose_at_a_reachable_position_blames_the_orientation_not_the_position():
    chain = shipped("so101")
    res = solve_ik(chain, _tilted_pose(chain, 0.4))
    d = res.diagnosis
    assert d.reason == "orientation" and d.part == "sideways"
    assert d.serves == "position+pitch"
    assert 0.2 < d.angle < 0.5
    assert "out of reach" not in res.message
    assert "sideways" in res.message and "position+pitch" in res.message


def test_a_five_dof_pose_whose_pitch_is_impossible_there_names_the_pitch():
    chain = shipped("so101")
    T = np.eye(4)
    T[:3, 3] = [0.2, 0.0, 0.1]
    T[:3, :3] = [[0, 0, 1], [0, 1, 0], [-1, 0, 0]]  # tool z straight up: pitch -90°
    T[:3, :3] = T[:3, :3] @ np.diag([1.0, 1.0, 1.0])
    res = solve_ik(chain, T)
    d = res.diagnosis
    assert not res.success and d.reason in ("pitch", "orientation")
    assert "out of reach" not in res.message
    assert d.serves in ("position", "position+pitch")


def test_the_exception_carries_the_diagnosis_fields():
    res = solve_ik(shipped("so101"), IKTarget([0.2, 0.0, 0.1], pitch=-math.pi / 2))
    exc = UnreachableError(res.message, result=res)
    assert exc.reason == "pitch" and exc.pitches == res.diagnosis.pitches
    assert exc.diagnosis is res.diagnosis and exc.result is res
    far = UnreachableError("x", result=solve_ik(shipped("koch"), [3.0, 0.0, 0.0]))
    assert far.reason == "out_of_reach" and far.distance > 2.0


def test_a_solved_target_has_no_diagnosis_and_explain_off_keeps_the_solver_words():
    chain = shipped("so101")
    assert solve_ik(chain, [0.25, 0.0, 0.1]).diagnosis is None
    quiet = solve_ik(chain, IKTarget([0.2, 0.0, 0.1], pitch=-math.pi / 2), explain=False)
    assert quiet.diagnosis is None and not quiet.success
    assert diagnose(chain, [0.25, 0.0, 0.1]) is None


def test_ik_command_prints_the_diagnosis_in_text_and_json(capsys):
    args = ["ik", "so101", "--position", "0.2", "0", "0.1", "--pitch", "-90", "--deg"]
    assert main([*args, "--json"]) == 3
    cap = capsys.readouterr()
    d = json.loads(cap.out)["diagnosis"]
    assert d["reason"] == "pitch" and d["pitches"] and d["pitch"] == pytest.approx(-math.pi / 2)
    assert "not at approach pitch -90°" in cap.err
    assert main(args) == 3
    assert "the approach pitch can be" in capsys.readouterr().err


@pytest.fixture
def _locks(tmp_path, monkeypatch):
    monkeypatch.setenv("ARMCTL_LOCK_DIR", str(tmp_path / "locks"))


def test_move_and_run_say_why_and_run_names_the_keyframe(tmp_path, capsys, _locks):
    fast = ["--sim-speed", "max"]
    assert main(["move", "so101", "--xyz", "200mm", "0mm", "100mm", "--pitch", "-90deg",
                 *fast]) == 3
    assert "the approach pitch can be" in capsys.readouterr().err
    seq = tmp_path / "seq.toml"
    seq.write_text('[[keyframe]]\npose = "home"\n'
                   '[[keyframe]]\nxyz = [200, 0, 100]\npitch = -90\n')
    assert main(["run", "so101", str(seq), *fast]) == 3
    err = capsys.readouterr().err
    assert "keyframe" in err and "2" in err and "the approach pitch can be" in err


def test_workspace_target_gives_the_same_diagnosis(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out_png = tmp_path / "ws.png"
    assert main(["workspace", "so101", "--samples", "2000", "--pitch", "-90", "--deg",
                 "--target", "200", "0", "100", "--mm", "-o", str(out_png),
                 "--size", "320x200"]) == 0
    out = capsys.readouterr().out
    ik = solve_ik(shipped("so101"), IKTarget([0.2, 0.0, 0.1], pitch=-math.pi / 2))
    assert f"IK: {ik.diagnosis.message}" in out


def test_the_diagnosis_travels_over_the_remote_link_codec():
    from armctl.remote import codec

    res = solve_ik(shipped("so101"), IKTarget([0.2, 0.0, 0.1], pitch=-math.pi / 2))
    back = codec.loads(codec.dumps(res))
    assert back.diagnosis == res.diagnosis and back.message == res.message
