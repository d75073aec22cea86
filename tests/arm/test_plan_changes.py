"""A planned move tells every change the planner made to what was asked (issue 20, item 4):
on the Plan, the MoveHandle and the MotionStats as PlanChange data, naming the limit and the
joint; the CLI prints it before moving and adds it to --json."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from armctl.motion.plan import PlanChange
from armctl.teach_files import Recording, parse_sequence

ROLL = np.array([0.0, 0.0, 0.0, 0.0, 1.0])  # so101: only the wrist rolls, the tool stays
PAN = np.array([1.0, 0.0, 0.0, 0.0, 0.0])  # the whole arm turns: the tool moves fastest


def test_a_too_short_duration_is_lengthened_and_the_joint_limit_named(open_sim):
    arm, _ = open_sim("so101")
    start = arm.motion.start()
    plan = arm.plan_move_joints(start + 1.5 * ROLL, duration=0.1)
    (change,) = plan.changes
    j = arm.names.index("wrist_roll")
    assert (change.kind, change.limit, change.joint) == ("duration_lengthened", "velocity",
                                                         "wrist_roll")
    assert change.asked == 0.1 and change.planned == pytest.approx(plan.duration)
    # minimum jerk: 1.875 x distance / (speed 0.5 x max velocity)
    assert plan.duration == pytest.approx(1.875 * 1.5 / (0.5 * arm.motion.v_max[j]))
    assert change.limit_value == pytest.approx(0.5 * arm.motion.v_max[j])
    assert (change.limit_unit, change.speed) == ("rad/s", 0.5)
    assert "wrist_roll's velocity limit" in str(change) and "0.10 s asked" in str(change)
    # a duration the limits allow changes nothing
    assert arm.plan_move_joints(start + 1.5 * ROLL, duration=2 * plan.duration).changes == ()
    short = arm.plan_move_joints(start + 0.1 * ROLL, duration=0.01, speed=1.0)
    handle = arm.execute(short, wait=False)
    assert handle.changes == short.changes and len(short.changes) == 1
    assert handle.wait(30).changes == short.changes


def test_a_short_trapezoid_is_bound_by_the_acceleration(open_sim):
    arm, _ = open_sim("so101")
    (change,) = arm.plan_move_joints(arm.motion.start() + 0.03 * ROLL, duration=0.01, speed=1.0,
                                     profile="trapezoid").changes
    assert (change.limit, change.joint, change.limit_unit) == ("acceleration", "wrist_roll",
                                                               "rad/s^2")


def test_the_tool_speed_limit_is_told_when_it_lengthens_a_move(open_sim):
    arm, _ = open_sim("so101")
    (change,) = arm.plan_move_joints(arm.motion.start() + PAN, duration=0.05, speed=1.0).changes
    assert (change.limit, change.joint) == ("tool speed", None)
    assert change.limit_value == pytest.approx(arm.cfg.safety.max_tool_speed)


def test_timed_keyframes_too_fast_are_slowed_and_told(open_sim):
    arm, _ = open_sim("so101")
    q = np.degrees(arm.motion.start())
    seq = parse_sequence({"units": {"angle": "deg"}, "keyframe": [
        {"joints": (q + 60 * ROLL).tolist(), "time": 0.2},
        {"joints": q.tolist(), "time": 0.2}]}, dof=5)
    plan = arm.plan_sequence(seq, speed=1.0)
    (change,) = plan.changes
    assert (change.kind, change.joint, change.what) == ("keyframes_slowed", "wrist_roll",
                                                        "keyframes 0..1")
    assert change.asked == pytest.approx(0.4)
    assert change.planned == pytest.approx(plan.duration) and change.planned > 0.4


def test_a_recording_too_fast_is_slowed_and_told(open_sim):
    arm, _ = open_sim("so101")
    t = np.linspace(0.0, 1.0, 51)
    q = np.zeros((51, 5))
    q[:, 4] = 1.2 * (0.5 - 0.5 * np.cos(math.pi * t))  # 1.2 rad of wrist roll in 1 s
    rec = Recording({"arm": "so101", "joints": list(arm.names)}, t, q)
    plan = arm.plan_play(rec, speed=4.0)
    (change,) = plan.changes
    assert (change.kind, change.joint, change.speed) == ("recording_slowed", "wrist_roll", 1.0)
    assert change.asked == pytest.approx(0.25, rel=0.05)  # 1 s at speed 4
    assert change.planned == pytest.approx(plan.steps[1].traj.duration)
    assert plan.warnings and "slower than speed 4" in plan.warnings[0]  # kept as before


def test_plan_changes_cross_the_remote_link():
    from armctl.motion.executor import MotionStats
    from armctl.remote.codec import dumps, loads

    change = PlanChange("duration_lengthened", "joint move", 0.1, 2.2, "velocity", "elbow_flex",
                        1.0, "rad/s", 0.5)
    back = loads(dumps(MotionStats(ticks=3, changes=(change,))))
    assert back.changes == (change,)


def test_the_cli_tells_a_lengthened_move_and_puts_it_in_json(capsys):
    from armctl.cli.main import main
    from armctl.config import load_config
    from armctl.motion.sim_factory import start_q

    start = start_q(load_config("so101"))  # where the simulator starts
    target = [f"{v:.6f}" for v in start + 1.5 * ROLL]
    argv = ["move", "so101", "--joints", *target, "--duration", "0.01", "--sim-speed", "max",
            "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)  # stdout is the JSON alone; the text went to stderr
    err = captured.err
    assert "planned: joint move" in err and "0.01 s asked" in err
    assert "wrist_roll's velocity limit" in err and "deg/s" in err
    assert err.index("planned:") < err.index("joints:")  # told before it moves
    (change,) = result["changes"]
    assert (change["asked"], change["limit"], change["joint"]) == (0.01, "velocity",
                                                                   "wrist_roll")
    assert change["planned"] == pytest.approx(result["planned_duration"])
    assert len(result["joints"]) == 5 and len(result["position"]) == 3
