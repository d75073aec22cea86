"""The gripper's opening 0..1 spans its calibrated range (issue 20, item 5): on a LeRobot
calibration armctl's opening times 100 is LeRobot's 0..100, whatever the config's guess of the
jaw's travel; without a calibration the config's ``closed`` .. ``open``."""

from __future__ import annotations

import math

import pytest
from lerobot_robot_armctl.space import MotorSpace
from lerobot_sim import SO101_MIDDLE, SO101_SWEEPS, lerobot_calibrate

from armctl import Arm
from armctl.config import load_config
from armctl.motion.sim_factory import build_sim_arm
from armctl.servos.calibration import Calibration
from armctl.servos.calibration_file import CalibrationFile, JointRecord
from armctl.servos.lerobot_calibration import lerobot_percent, load_lerobot_calibration
from armctl.sim import SimClock

WIDE = 1487  # ticks of the gripper's recorded travel: 130.7 deg, past the config's 100 deg


@pytest.fixture
def wide_gripper(tmp_path):
    """A simulated SO-101 that LeRobot calibrated with a 130.7 deg gripper sweep."""
    import json

    cfg = load_config("so101")
    clock = SimClock()
    sim = build_sim_arm(cfg, Calibration.from_config(cfg), clock)
    sweeps = dict(SO101_SWEEPS)
    sweeps[6] = (3700, 3700 + WIDE)
    try:
        data = lerobot_calibrate(sim, cfg, SO101_MIDDLE, sweeps, full_turn=(5,))
        path = tmp_path / "follower.json"
        path.write_text(json.dumps(data))
        yield cfg, clock, sim, path
    finally:
        sim.close()


def test_lerobot_gripper_percent_is_armctl_opening_times_100(wide_gripper):
    cfg, clock, sim, path = wide_gripper
    m = load_lerobot_calibration(path)["gripper"]
    assert math.degrees((m.range_max - m.range_min) * 2 * math.pi / 4096) == pytest.approx(
        130.7, abs=0.05)
    space = MotorSpace(cfg, path)
    with Arm.open(cfg, port=sim.url, calibration=path, clock=clock) as arm:
        for opening in (1.0, 0.5, 0.0):
            goal = arm.gripper(opening)
            present = sim.bus.servo(6).get("present_position")
            # what LeRobot shows for where the fingers went, and what its plugin says
            assert lerobot_percent(present, m, apply_drive_mode=True) == pytest.approx(
                100 * opening, abs=1.0)
            assert space.gripper_percent(goal) == pytest.approx(100 * opening, abs=1e-9)
            assert arm.motion.gripper.fraction() == pytest.approx(opening, abs=0.01)
        space_q = space.gripper_q(100.0)  # LeRobot's 100 % is armctl's open, not a clamp
        assert arm.motion.gripper.q_at(1.0) == pytest.approx(space_q)


def test_without_a_calibration_the_config_closed_and_open_span_it():
    cfg = load_config("so101")
    assert Calibration.from_config(cfg).gripper_span(cfg.gripper) == (cfg.gripper.closed,
                                                                       cfg.gripper.open)
    with Arm.open(cfg) as arm:
        assert arm.gripper(1.0) == pytest.approx(cfg.gripper.open)


def test_an_armctl_calibration_gives_the_recorded_gripper_range():
    cfg = load_config("so101")
    rec = JointRecord(servo_id=6, model="STS3215", zero_ticks=2000, range_ticks=(2000, 3400),
                      pose_q=cfg.gripper.closed)
    cal = Calibration.from_config(cfg, CalibrationFile(cfg.name, "left", {"gripper": rec}))
    closed, opened = cal.gripper_span(cfg.gripper)
    jc = cal["gripper"].calibration
    assert (closed, opened) == pytest.approx((jc.to_q(2000), jc.to_q(3400)))
    assert jc.limits == pytest.approx((closed, opened))  # its travel, past the config's 100 deg
    assert math.degrees(opened - closed) == pytest.approx(1400 * 360 / 4096)
