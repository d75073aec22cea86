"""The motion core's jobs have parts of their own (issue 23, item 5): the gripper
(``arm.motion.gripper``) and the checks of every plan (``arm.motion.checks``). The Arm's
gripper calls go through the first, and a gripper call that cannot fit the arm (no gripper,
a width the config does not give) is the caller's ArgumentError."""

from __future__ import annotations

import pytest

from armctl.errors import ArgumentError, MotionRefusedError
from armctl.motion.core import MotionCore
from armctl.motion.gripper_motion import GripperMotion
from armctl.motion.plan_checks import PlanChecks

GRIPPER_JOBS = ("q_for", "q_at", "step", "traj", "fraction", "run", "move", "cancel", "axis")


def test_the_gripper_jobs_left_the_core_for_its_own_part(open_sim):
    arm, _ = open_sim("so101")
    assert isinstance(arm.motion.gripper, GripperMotion)
    assert all(hasattr(GripperMotion, name) for name in GRIPPER_JOBS)
    public = [n for n in vars(MotionCore) if not n.startswith("_")]
    assert not [n for n in public if "gripper" in n], "gripper methods belong in GripperMotion"
    assert len(public) <= 33  # 52 before the gripper and the checks had parts of their own


def test_the_plan_checks_left_the_core_for_their_own_part(open_sim):
    arm, _ = open_sim("so101")
    assert isinstance(arm.motion.checks, PlanChecks)
    public = [n for n in vars(MotionCore) if not n.startswith("_")]
    assert not [n for n in public if n.startswith("check") or n == "describe_joints"]
    plan = arm.plan_go("home")
    assert plan.checked_against is arm.motion.executor.scene.guard  # passed through checks


def test_the_arm_s_gripper_goes_through_the_part(open_sim):
    arm, _ = open_sim("so101")
    goal = arm.gripper(0.5)
    assert goal == pytest.approx(arm.motion.gripper.q_at(0.5), abs=1e-9)
    assert arm.motion.gripper.fraction() == pytest.approx(0.5, abs=0.05)
    plan = arm.plan_gripper(1.0)
    assert plan.steps[0].gripper == pytest.approx(arm.motion.gripper.q_at(1.0))


@pytest.mark.parametrize("config, call", [
    ("ur5", lambda arm: arm.gripper(0.5)),
    ("ur5", lambda arm: arm.plan_gripper(0.5)),
    ("so101", lambda arm: arm.gripper(width=0.02)),  # the SO-101's config gives no width
], ids=["no-gripper", "plan-no-gripper", "no-width"])
def test_a_gripper_call_that_does_not_fit_the_arm_is_an_argument_error(open_sim, config, call):
    arm, tap = open_sim(config)
    before = len(tap.writes())
    with pytest.raises(ArgumentError):
        call(arm)
    assert len(tap.writes()) == before


def test_a_gripper_move_no_cycle_wrote_is_a_refusal_not_none(open_sim, monkeypatch):
    """wait=True returns the goal it ended at (a float); a move stopped before any control
    cycle wrote a goal has none: a MotionRefusedError saying so, never None."""
    arm, _ = open_sim("so101")
    monkeypatch.setattr(arm.motion.gripper, "run", lambda step, cancel=None: None)
    with pytest.raises(MotionRefusedError, match="did not move"):
        arm.gripper(0.5)


def test_a_step_without_a_trajectory_says_so(open_sim):
    arm, _ = open_sim("so101")
    plan = arm.plan_gripper(0.5)
    with pytest.raises(ValueError, match="'gripper' step has no joint trajectory"):
        plan.steps[0].trajectory  # noqa: B018 - the property raises
    joint = arm.plan_go("home").steps[0]
    assert joint.trajectory is joint.traj
