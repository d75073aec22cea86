"""The chaos run (tools/soak.py), bounded: random commands and faults on both desk arms, with a
mechanical block mid-move on every joint, find no goal past a soft limit, no jump past the step
limit, no non-armctl exception, no motion past its bound and no hang."""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

TOOL = Path(__file__).resolve().parents[2] / "tools" / "soak.py"


@pytest.fixture(scope="module")
def soak():
    spec = importlib.util.spec_from_file_location("armctl_soak_tool", TOOL)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look themselves up there
    spec.loader.exec_module(module)
    return module


@pytest.mark.slow
@pytest.mark.parametrize(("arm", "seed"), [("so101", 11), ("koch", 12)])
def test_bounded_chaos_run(soak, arm, seed):
    report = soak.run_soak(arm, seed, commands=30, hang_s=60.0, block_every=3)
    assert report.ok, report.text()
    # every joint was blocked mid-move, and no motion ran past its bound
    assert set(report.blocks) == _joints(arm), report.text()
    assert report.motions > 5 and report.max_over_bound_s <= soak.OVER_BOUND_S, report.text()
    # it really exercised the arm: goals on the wire, faults flipped, stops recovered
    assert report.goals > 1000 and sum(report.faults.values()) > 5, report.text()
    assert report.fault_stops + report.refusals > 0 and report.recoveries > 0, report.text()


def test_the_checker_reports_a_jump_and_a_goal_past_a_soft_limit(soak):
    run = soak.Soak("so101", 1)
    run.open()
    try:
        arm = run.arm
        q = arm.joints()
        jump = q.copy()
        jump[0] += 10 * arm.executor.step_limit[0]
        run.execute("a goal written past the executor", lambda: arm.driver.write_q(jump))
        kinds = {b.kind for b in run.report.breaches}
        assert kinds == {"step"} and run.report.breaches[0].joint == arm.names[0]
        assert run.report.breaches[0].ratio == pytest.approx(10, rel=0.05)
        check = soak.GoalCheck(run, arm)  # a goal 0.2 rad past the upper soft limit
        cal = arm.driver.cal[arm.names[1]].calibration
        hi = cal.ticks_unclamped(arm.soft_upper[1])
        check.check(arm.driver.joint_ids[1], cal.ticks_unclamped(arm.soft_upper[1] + 0.2), hi)
        soft = [b for b in run.report.breaches if b.kind == "soft_limit"]
        assert len(soft) == 1 and soft[0].joint == arm.names[1]
        assert math.degrees(soft[0].excess) == pytest.approx(11.46, abs=0.2)
    finally:
        arm.close(policy="hold")


def _joints(arm: str) -> set[str]:
    from armctl.config import load_config

    return {j.name for j in load_config(arm).joints}


def test_a_motion_past_its_bound_is_a_hang_reported_with_its_stack(soak):
    run = soak.Soak("so101", 1)
    run.open()
    arm = run.arm

    def ticks_on_past_the_bound() -> None:  # what a loop that never ends looks like
        for _ in range(200):
            arm.executor.deadline = arm.clock.now() - 2.0  # its bound passed 2 s ago
            arm.stream_goal(arm.joints())
            arm.clock.sleep(arm.executor.dt)

    try:
        run.execute("a loop past its bound", ticks_on_past_the_bound)
        assert len(run.report.hangs) == 1 and not run.report.ok
        hang = run.report.hangs[0]
        assert "a loop past its bound" in hang and "past its bound" in hang
        assert "ticks_on_past_the_bound" in hang  # the stack of the motion's thread
        assert run.report.max_over_bound_s == pytest.approx(2.0, abs=0.05)
    finally:
        arm.executor.deadline = None
        arm.close(policy="hold")


def test_a_command_that_never_returns_is_a_hang(soak):
    run = soak.Soak("so101", 1, hang_s=0.5)
    run.open()
    run.execute("sleeps", lambda: run._abandon.wait(30.0))  # returns once given up on
    assert len(run.report.hangs) == 1 and "sleeps" in run.report.hangs[0]
    assert "thread soak-command" in run.report.hangs[0]  # with the stack it hung in
    assert run.report.reopens == 1 and not run.arm.closed  # a fresh arm to go on with
    run.execute("state", run.arm.state)
    assert np.all(np.isfinite(run.arm.joints()))
    run.arm.close(policy="hold")
