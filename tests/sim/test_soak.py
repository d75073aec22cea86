"""The chaos run (tools/soak.py), bounded: random commands and faults on both desk arms find no
goal past a soft limit, no jump past the step limit, no non-armctl exception and no hang."""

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
    report = soak.run_soak(arm, seed, commands=40, hang_s=60.0)
    assert report.ok, report.text()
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


def test_a_command_that_never_returns_is_a_hang(soak):
    run = soak.Soak("so101", 1, hang_s=0.5)
    run.open()
    run.execute("sleeps", lambda: run._abandon.wait(30.0))  # returns once given up on
    assert len(run.report.hangs) == 1 and "sleeps" in run.report.hangs[0]
    assert run.report.reopens == 1 and not run.arm.closed  # a fresh arm to go on with
    run.execute("state", run.arm.state)
    assert np.all(np.isfinite(run.arm.joints()))
    run.arm.close(policy="hold")
