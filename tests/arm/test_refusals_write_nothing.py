"""Plan fully, then act (issue 11.1, 16.3): every class of refusal writes nothing.

Each Arm call below is refused; the wire tap must see no WRITE / REG_WRITE / SYNC_WRITE
/ BULK_WRITE packet (torque included) from the refused call, and the error must be an
ArmctlError that says what is wrong.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from armctl.errors import ArmctlError, ConfigError, MotionRefusedError, SafetyError

from .simtap import guarded_config, home_plus

H = math.inf


def _bad_sequence(tmp_path, body):
    path = tmp_path / "seq.toml"
    path.write_text(body)
    return path


REFUSALS = {
    # bad numbers
    "nan joint": lambda arm, tmp: arm.move_joints(home_plus(arm, [math.nan, 0, 0, 0, 0])),
    "inf joint": lambda arm, tmp: arm.move_joints(home_plus(arm, [H, 0, 0, 0, 0])),
    "nan duration": lambda arm, tmp: arm.move_joints(home_plus(arm, [0.1, 0, 0, 0, 0]),
                                                     duration=math.nan),
    "negative duration": lambda arm, tmp: arm.move_joints(home_plus(arm, [0.1, 0, 0, 0, 0]),
                                                          duration=-1.0),
    "speed out of range": lambda arm, tmp: arm.move_joints(home_plus(arm, [0.1, 0, 0, 0, 0]),
                                                           speed=2.0),
    "nan speed": lambda arm, tmp: arm.home(speed=math.nan),
    "nan line target": lambda arm, tmp: arm.move_to((0.2, math.nan, 0.1), path="line"),
    "inf relative": lambda arm, tmp: arm.move_relative(dxyz=(0.0, H, 0.0)),
    "nan pitch": lambda arm, tmp: arm.move_to((0.2, 0.0, 0.1), pitch=math.nan),
    "gripper opening 2": lambda arm, tmp: arm.gripper(2.0),
    "nan gripper": lambda arm, tmp: arm.gripper(math.nan),
    # out of reach, beyond a limit
    "unreachable joint move": lambda arm, tmp: arm.move_to((0.6, 0.0, 0.1)),
    "unreachable line": lambda arm, tmp: arm.move_to((0.6, 0.0, 0.1), path="line"),
    "a line of 1e9 m": lambda arm, tmp: arm.move_to((1e9, 0.0, 0.0), path="line"),
    "relative 1e9 m": lambda arm, tmp: arm.move_relative(dxyz=(1e9, 0.0, 0.0)),
    "joint limit": lambda arm, tmp: arm.move_joints(home_plus(arm, [4.0, 0, 0, 0, 0])),
    # files
    "missing sequence": lambda arm, tmp: arm.run_sequence(tmp / "nope.toml"),
    "broken sequence": lambda arm, tmp: arm.run_sequence(_bad_sequence(tmp, "[[keyframe]\n")),
    "unreachable keyframe": lambda arm, tmp: arm.run_sequence(_bad_sequence(
        tmp, '[[keyframe]]\npose = "home"\n[[keyframe]]\nxyz = [700, 0, 100]\n')),
    "missing recording": lambda arm, tmp: arm.play(tmp / "nope.jsonl"),
    "record into a missing folder": lambda arm, tmp: arm.record(tmp / "no" / "take.jsonl",
                                                                duration=0.1),
    "record under a file": lambda arm, tmp: arm.record(_bad_sequence(tmp, "x") / "take.jsonl",
                                                       duration=0.1),
    # torque would go off under the raised arm (so101 opens at home): it would fall
    "record a raised arm": lambda arm, tmp: arm.record(tmp / "take.jsonl", duration=0.1),
}

GUARDED = {
    "below the table": lambda arm: arm.move_to((0.2, 0.0, -0.03)),
    "a line below the table": lambda arm: arm.move_to((0.2, 0.0, -0.03), path="line"),
    "out of the workspace": lambda arm: arm.move_to((0.30, 0.0, 0.1)),
    "a line out of the workspace": lambda arm: arm.move_to((0.30, 0.0, 0.1), path="line"),
}


def _writes(tap):
    return len(tap.writes())


@pytest.mark.parametrize("name", list(REFUSALS))
def test_a_refused_call_writes_nothing(open_sim, tmp_path, name):
    arm, tap = open_sim("so101")
    before = _writes(tap)
    with pytest.raises(ArmctlError) as e:
        REFUSALS[name](arm, tmp_path)
    assert str(e.value)
    assert _writes(tap) == before, f"{name}: refused after writing"
    assert arm.torque_enabled  # a refused record never switched torque off


@pytest.mark.parametrize("name", list(GUARDED))
def test_table_and_workspace_refusals_write_nothing(open_sim, tmp_path, name):
    arm, tap = open_sim(guarded_config(tmp_path))
    before = _writes(tap)
    with pytest.raises((SafetyError, MotionRefusedError)) as e:
        GUARDED[name](arm)
    assert "table" in str(e.value) or "workspace" in str(e.value) or "reach" in str(e.value)
    assert _writes(tap) == before


def test_a_sequence_is_refused_whole_naming_the_keyframe(open_sim, tmp_path):
    arm, tap = open_sim("so101")
    seq = _bad_sequence(tmp_path, '[[keyframe]]\npose = "home"\n'
                        '[[keyframe]]\njoints = [0, 0, 0, 0, 0]\n'
                        '[[keyframe]]\nxyz = [700, 0, 100]\npath = "line"\n')
    before = _writes(tap)
    with pytest.raises(MotionRefusedError, match=r"keyframe\[2\]"):
        arm.run_sequence(seq)
    assert _writes(tap) == before  # the first keyframes did not run either


def test_the_door_says_what_is_wrong(open_sim):
    arm, _ = open_sim("so101")
    with pytest.raises(ConfigError, match="finite"):
        arm.move_to((0.2, math.nan, 0.1), path="line")
    with pytest.raises(ConfigError, match="duration"):
        arm.move_joints(home_plus(arm, [0.1, 0, 0, 0, 0]), duration=-1)
    with pytest.raises(MotionRefusedError, match="before moving"):
        arm.move_to((1e9, 0.0, 0.0), path="line")


def test_a_plan_is_built_with_torque_off_and_run_after(open_sim):
    arm, tap = open_sim("so101", torque=False)
    plan = arm.plan_move_to((0.2, 0.05, 0.12), path="line")
    assert _writes(tap) == 0  # the whole line was planned with reads only
    arm.torque(True)
    stats = arm.execute(plan)
    assert stats.settled
    np.testing.assert_allclose(arm.pose()[:3, 3], [0.2, 0.05, 0.12], atol=3e-3)


def test_a_stale_plan_is_refused(open_sim):
    arm, tap = open_sim("so101")
    plan = arm.plan_move_joints(home_plus(arm, [0.3, 0, 0, 0, 0]))
    arm.move_joints(home_plus(arm, [-0.5, 0, 0, 0, 0]))  # the arm moves elsewhere meanwhile
    before = _writes(tap)
    with pytest.raises(MotionRefusedError, match="plan it again"):
        arm.execute(plan)
    assert _writes(tap) == before
