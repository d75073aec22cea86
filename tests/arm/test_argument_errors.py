"""A bad argument is an ArgumentError, a bad file or key a ConfigError (issue 23, item 6).

Both are ArmctlErrors and ValueErrors with exit code 2; an ArgumentError is a ConfigError
too until the first release, so ``except ConfigError`` written before keeps working.
"""

from __future__ import annotations

import pytest

from armctl.clock import Rate, SimClock
from armctl.config import load_config
from armctl.errors import ArgumentError, ArmctlError, ConfigError


@pytest.mark.parametrize("call", [
    lambda arm: arm.move_joints(arm.joints(), speed=2.0),
    lambda arm: arm.move_joints([0.0, 0.0]),
    lambda arm: arm.move_to([0.2, 0.0, 0.1], frame="elbow"),
    lambda arm: arm.move_joints(arm.joints(), duration=-1.0),
    lambda arm: arm.record("unused.jsonl", rate_hz=0.0),
], ids=["speed", "joint-count", "frame", "duration", "rate"])
def test_a_bad_argument_is_an_argument_error_and_writes_nothing(open_sim, call):
    arm, tap = open_sim("so101")
    before = len(tap.writes())
    with pytest.raises(ArgumentError) as err:
        call(arm)
    e = err.value
    assert isinstance(e, ValueError) and isinstance(e, ArmctlError) and e.exit_code == 2
    assert isinstance(e, ConfigError)  # `except ConfigError` written before still catches it
    assert len(tap.writes()) == before  # refused before a byte


def test_a_loop_rate_that_is_no_frequency_is_an_argument_error():
    with pytest.raises(ArgumentError, match="Hz"):
        Rate(0, SimClock())


def test_a_broken_config_file_is_a_config_error_not_an_argument_error(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[arm]\nname = "bad"\n', encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        load_config(bad)
    assert not isinstance(err.value, ArgumentError)


def test_a_bad_command_line_value_is_an_argument_error():
    from armctl.cli import units
    from armctl.cli.plot_cmds import joints_from_args

    cfg = load_config("so101")
    with pytest.raises(ArgumentError, match="--joints"):
        joints_from_args(cfg, ["0", "0"], None, units.Defaults())


@pytest.mark.parametrize("call", [
    lambda arm: arm.run_exit_policy(policy="drop"),
    lambda arm: arm.close(policy="drop"),
    lambda arm: arm.gripper(width=0.02),  # the SO-101's config gives no gripper width
], ids=["exit-policy", "close-policy", "gripper-width"])
def test_a_bad_argument_of_the_arm_s_own_calls_is_an_argument_error(open_sim, call):
    arm, tap = open_sim("so101")
    before = len(tap.writes())
    with pytest.raises(ArgumentError):
        call(arm)
    assert len(tap.writes()) == before  # (a close refused still closes the bus: finally)


def test_an_unknown_exit_policy_passed_to_open_is_an_argument_error(open_sim):
    with pytest.raises(ArgumentError, match="on_exit"):
        open_sim("so101", on_exit="drop")


def test_a_box_between_the_jaws_of_an_arm_without_a_gripper_is_an_argument_error():
    import numpy as np

    from armctl.motion.sim_factory import box_between_jaws

    cfg = load_config("ur5")  # no gripper: refused before the world is looked at
    with pytest.raises(ArgumentError, match="no gripper"):
        box_between_jaws(cfg, None, np.zeros(cfg.dof), 0.025, 0.05, 0.05)
